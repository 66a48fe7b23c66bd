"""A parametric human skeleton with CMU ASF bone names, dofs and human joint limits.

Bones point along the ASF rest pose (y-up, x = the person's left, z = forward, arms out in a
T-pose). Lengths are fractions of standing height (anthropometric proportions, Drillis & Contini),
stored in CMU length units (``0.0254 / 0.45`` m) so written files look like CMU ASF/AMC.
"""

from __future__ import annotations

import numpy as np

from lfdkit.motion.io.asf_amc import AsfBone, AsfSkeleton, breadth_first

__all__ = ["make_skeleton", "CMU_UNIT_M"]

CMU_UNIT_M = 0.0254 / 0.45

# name: (parent, direction (x left, y up, z fwd), length / height, axis deg, dof, limits deg)
_ARM_AXIS_L = (0.0, 0.0, 90.0)
_ARM_AXIS_R = (0.0, 0.0, -90.0)
_BONES: list[tuple] = [
    ("lhipjoint", "root", (0.055, -0.045, 0.0), None, (0, 0, 0), "", []),
    ("lfemur", "lhipjoint", (0, -1, 0), 0.245, (0, 0, 0), "rx ry rz", [(-140, 30), (-60, 60), (-40, 60)]),
    ("ltibia", "lfemur", (0, -1, 0), 0.246, (0, 0, 0), "rx", [(0, 150)]),
    ("lfoot", "ltibia", (0, -0.45, 0.89), 0.085, (0, 0, 0), "rx rz", [(-45, 50), (-30, 30)]),
    ("ltoes", "lfoot", (0, 0, 1), 0.035, (0, 0, 0), "rx", [(-60, 30)]),
    ("rhipjoint", "root", (-0.055, -0.045, 0.0), None, (0, 0, 0), "", []),
    ("rfemur", "rhipjoint", (0, -1, 0), 0.245, (0, 0, 0), "rx ry rz", [(-140, 30), (-60, 60), (-60, 40)]),
    ("rtibia", "rfemur", (0, -1, 0), 0.246, (0, 0, 0), "rx", [(0, 150)]),
    ("rfoot", "rtibia", (0, -0.45, 0.89), 0.085, (0, 0, 0), "rx rz", [(-45, 50), (-30, 30)]),
    ("rtoes", "rfoot", (0, 0, 1), 0.035, (0, 0, 0), "rx", [(-60, 30)]),
    ("lowerback", "root", (0, 1, 0), 0.075, (0, 0, 0), "rx ry rz", [(-30, 60), (-30, 30), (-30, 30)]),
    ("upperback", "lowerback", (0, 1, 0), 0.075, (0, 0, 0), "rx ry rz", [(-30, 60), (-30, 30), (-30, 30)]),
    ("thorax", "upperback", (0, 1, 0), 0.075, (0, 0, 0), "rx ry rz", [(-30, 60), (-30, 30), (-30, 30)]),
    ("lowerneck", "thorax", (0, 1, 0), 0.06, (0, 0, 0), "rx ry rz", [(-40, 60), (-60, 60), (-40, 40)]),
    ("upperneck", "lowerneck", (0, 1, 0), 0.035, (0, 0, 0), "rx ry rz", [(-40, 60), (-60, 60), (-40, 40)]),
    ("head", "upperneck", (0, 1, 0), 0.08, (0, 0, 0), "rx ry rz", [(-40, 60), (-60, 60), (-40, 40)]),
    ("lclavicle", "thorax", (1, 0.09, 0), 0.115, (0, 0, 0), "ry rz", [(-20, 20), (-10, 30)]),
    ("lhumerus", "lclavicle", (1, 0, 0), 0.172, _ARM_AXIS_L, "rx ry rz", [(-180, 180), (-100, 100), (-180, 180)]),
    ("lradius", "lhumerus", (1, 0, 0), 0.148, _ARM_AXIS_L, "rx", [(-160, 0)]),
    ("lwrist", "lradius", (1, 0, 0), 0.02, _ARM_AXIS_L, "ry", [(-80, 80)]),
    ("lhand", "lwrist", (1, 0, 0), 0.05, _ARM_AXIS_L, "rx rz", [(-80, 80), (-30, 30)]),
    ("lfingers", "lhand", (1, 0, 0), 0.04, _ARM_AXIS_L, "rx", [(-90, 10)]),
    ("lthumb", "lwrist", (0.7, 0, 0.7), 0.03, _ARM_AXIS_L, "rx rz", [(-45, 45), (-45, 45)]),
    ("rclavicle", "thorax", (-1, 0.09, 0), 0.115, (0, 0, 0), "ry rz", [(-20, 20), (-30, 10)]),
    ("rhumerus", "rclavicle", (-1, 0, 0), 0.172, _ARM_AXIS_R, "rx ry rz", [(-180, 180), (-100, 100), (-180, 180)]),
    ("rradius", "rhumerus", (-1, 0, 0), 0.148, _ARM_AXIS_R, "rx", [(-160, 0)]),
    ("rwrist", "rradius", (-1, 0, 0), 0.02, _ARM_AXIS_R, "ry", [(-80, 80)]),
    ("rhand", "rwrist", (-1, 0, 0), 0.05, _ARM_AXIS_R, "rx rz", [(-80, 80), (-30, 30)]),
    ("rfingers", "rhand", (-1, 0, 0), 0.04, _ARM_AXIS_R, "rx", [(-90, 10)]),
    ("rthumb", "rwrist", (-0.7, 0, 0.7), 0.03, _ARM_AXIS_R, "rx rz", [(-45, 45), (-45, 45)]),
]


def make_skeleton(
    height: float = 1.75, *, rng: np.random.Generator | None = None, name: str = "lfdkit_synth"
) -> AsfSkeleton:
    """A CMU-named skeleton of standing ``height`` metres; ``rng`` varies limb proportions by +-4 %."""
    bones: dict[str, AsfBone] = {}
    parents: dict[str, str] = {}
    order: list[str] = []
    for nm, par, d, frac, axis, dof, lim in _BONES:
        d = np.asarray(d, dtype=float)
        if frac is None:  # vector given directly as fraction of height
            length = float(np.linalg.norm(d)) * height
            d = d / np.linalg.norm(d)
        else:
            length = frac * height
            d = d / np.linalg.norm(d)
        if rng is not None and frac is not None:
            length *= float(rng.uniform(0.96, 1.04))
        bones[nm] = AsfBone(
            name=nm,
            direction=d,
            length=length / CMU_UNIT_M,
            axis=np.deg2rad(axis),
            axis_order="xyz",
            dof=dof.split(),
            limits=np.deg2rad(np.array(lim, dtype=float)) if lim else None,
        )
        parents[nm] = par
        order.append(nm)
    bfs = breadth_first(order, parents)  # the order parse_asf produces
    return AsfSkeleton(
        path=f"<{name}>",
        bones=bones,
        parents=parents,
        order=bfs,
        root_order=["tx", "ty", "tz", "rx", "ry", "rz"],
        root_axis_order="xyz",
        root_orientation=np.zeros(3),
        root_position=np.zeros(3),
        length_unit_m=CMU_UNIT_M,
        angle_unit="deg",
        name=name,
    )
