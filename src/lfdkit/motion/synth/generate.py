"""Procedural human demonstrations, varied by seed in body size, position, height and speed.

Every generator returns :class:`~lfdkit.motion.Motion` objects on a CMU-named ASF skeleton
(:func:`~lfdkit.motion.synth.body.make_skeleton`) at 120 Hz, the CMU capture rate, with the
generation parameters in ``motion.source["synth"]``. Timing follows minimum-jerk profiles
(Flash & Hogan 1985); arm poses are solved by a small bounded least-squares IK on the human arm, so
every channel stays inside the skeleton's human joint limits.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from lfdkit.errors import InvalidArgument
from lfdkit.motion.io.asf_amc import AsfSkeleton
from lfdkit.motion.motion import Motion
from lfdkit.motion.rotations import Y_UP_TO_Z_UP, euler_to_matrix
from lfdkit.motion.skeleton import forward_kinematics
from lfdkit.motion.synth.body import CMU_UNIT_M, make_skeleton

__all__ = ["synth", "SINGLE_KINDS", "PAIR_KINDS", "ARM_ACTIONS", "min_jerk"]

FPS = 120.0
ARM_ACTIONS = ("push_forward", "reach_side", "reach_top", "wave", "point_side")
SINGLE_KINDS = ("walk",) + ARM_ACTIONS + ("one_leg_balance", "exercise")
PAIR_KINDS = ("handover", "handshake", "high_five")


def min_jerk(s: np.ndarray) -> np.ndarray:
    """Minimum-jerk position profile on [0, 1]: ``10 s^3 - 15 s^4 + 6 s^5`` (clipped)."""
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10.0 - 15.0 * s + 6.0 * s * s)


def _ramp(t: np.ndarray, t0: float, t1: float) -> np.ndarray:
    return min_jerk((t - t0) / max(t1 - t0, 1e-9))


def _levenberg_marquardt(
    fun: Callable[[np.ndarray, int], np.ndarray], q: np.ndarray, lo: np.ndarray, hi: np.ndarray, iters: int = 60
) -> np.ndarray:
    """Independent small least-squares problems solved together: ``q`` (n, k) -> argmin |fun(q)[i]|^2 per row,
    with box bounds by projection and a forward-difference Jacobian.

    ``fun(Q, m)`` evaluates ``m`` stacked copies of the problems at once (Q (m n, k), row ``c n + i`` is
    problem ``i``): the k perturbed points of the Jacobian are one call instead of k. Every row is computed
    on its own, so the result is the same as k separate calls, bit for bit."""
    q = np.clip(q.copy(), lo, hi)
    n, k = q.shape
    r = fun(q, 1)
    cost = np.sum(r * r, 1)
    lam = np.full(n, 1e-2)
    eye = np.eye(k)
    for _ in range(iters):
        Rp = fun(np.concatenate([q + 1e-6 * eye[j] for j in range(k)]), k).reshape(k, n, -1)
        Jm = np.empty((n, r.shape[1], k))
        for j in range(k):
            Jm[:, :, j] = (Rp[j] - r) / 1e-6
        A = np.einsum("nrk,nrl->nkl", Jm, Jm) + lam[:, None, None] * eye
        dq = -np.linalg.solve(A, np.einsum("nrk,nr->nk", Jm, r)[..., None])[..., 0]
        qn = np.clip(q + dq, lo, hi)
        rn = fun(qn, 1)
        cn = np.sum(rn * rn, 1)
        ok = cn < cost
        q[ok], r[ok], cost[ok] = qn[ok], rn[ok], cn[ok]
        lam = np.where(ok, lam * 0.3, lam * 10.0)
        if np.abs(dq).max() < 1e-8:
            break
    return q


@dataclass
class _Person:
    asf: AsfSkeleton
    height: float
    T: int
    yaw: float  # facing direction in the world (rad), 0 = +x
    origin: np.ndarray  # world xy of the pelvis start

    def __post_init__(self) -> None:
        self.names = self.asf.channel_names()
        self.col = {n: i for i, n in enumerate(self.names)}
        self.ch = np.zeros((self.T, len(self.names)))
        self.ch[:, self.col["root.ry"]] = self.yaw + np.pi / 2  # ASF forward is +z; ry=90 deg faces +x
        self.t = np.arange(self.T) / FPS

    def set(self, name: str, values: np.ndarray | float) -> None:
        self.ch[:, self.col[name]] = values

    def add(self, name: str, values: np.ndarray | float) -> None:
        self.ch[:, self.col[name]] += values

    def limits(self) -> tuple[np.ndarray, np.ndarray]:
        lo = np.full(len(self.names), -np.inf)
        hi = np.full(len(self.names), np.inf)
        for b in self.asf.order:
            bone = self.asf.bones[b]
            if bone.limits is not None:
                for k, c in enumerate(bone.dof):
                    lo[self.col[f"{b}.{c}"]], hi[self.col[f"{b}.{c}"]] = bone.limits[k]
        return lo, hi

    def fk(self) -> tuple[Motion, np.ndarray]:
        m = self.asf.motion_from_channels(self.ch, FPS, {"path": "<synth>", "format": "synth"})
        _, G = forward_kinematics(m.skeleton, m.local_rotations, m.root_translation)
        return m, G

    def place_on_floor(self, anchor_feet: bool, left_stance: np.ndarray | None = None) -> None:
        """Set root height so the lowest foot point touches z = 0; with ``anchor_feet`` also move the root
        horizontally so the stance foot (``left_stance`` per frame, else the lower foot) does not slide."""
        self.set("root.tx", 0.0)
        self.set("root.ty", 0.0)
        self.set("root.tz", 0.0)
        m, _ = self.fk()
        feet = ["lfoot", "ltoes", "ltibia", "rfoot", "rtoes", "rtibia"]
        idx = [m.joints.index(f) for f in feet]
        z = m.positions[:, idx, 2]
        root = np.zeros((self.T, 3))
        root[:, 2] = -z.min(axis=1)
        root[:, :2] = self.origin
        if anchor_feet:
            toe_l = (
                m.positions[:, m.joints.index("ltoes"), :2] * 0.5 + m.positions[:, m.joints.index("ltibia"), :2] * 0.5
            )
            toe_r = (
                m.positions[:, m.joints.index("rtoes"), :2] * 0.5 + m.positions[:, m.joints.index("rtibia"), :2] * 0.5
            )
            zl = m.positions[:, [m.joints.index("ltoes"), m.joints.index("ltibia")], 2].min(1)
            zr = m.positions[:, [m.joints.index("rtoes"), m.joints.index("rtibia")], 2].min(1)
            if left_stance is None:
                left_stance = zl <= zr
            for t in range(1, self.T):
                f = toe_l if left_stance[t] else toe_r
                root[t, :2] = root[t - 1, :2] - (f[t] - f[t - 1])
        # world z-up -> ASF y-up channel values: x_a = x, y_a = z, z_a = -y
        self.set_root(root)

    def set_root(self, root: np.ndarray) -> None:
        """Root position (T, 3) world z-up metres -> ASF y-up channels: x_a = x, y_a = z, z_a = -y."""
        self.set("root.tx", root[:, 0])
        self.set("root.ty", root[:, 2])
        self.set("root.tz", -root[:, 1])

    # ------------------------------------------------------------------ arm IK
    def solve_arm(self, side: str, wrist: np.ndarray, step: int = 4) -> None:
        """Set humerus (3) and radius (1) channels so the wrist follows ``wrist`` (T, 3) world metres.

        Solved every ``step`` frames with warm start and interpolated between (targets are smooth).
        """
        s = side[0]
        m, G = self.fk()
        sk = m.skeleton
        jc, jh, jr = sk.index(f"{s}clavicle"), sk.index(f"{s}humerus"), sk.index(f"{s}radius")
        A = Y_UP_TO_Z_UP
        Ch = A @ euler_to_matrix("xyz", self.asf.bones[f"{s}humerus"].axis[None])[0]
        Cr = A @ euler_to_matrix("xyz", self.asf.bones[f"{s}radius"].axis[None])[0]
        oh, orad = sk.offsets[jh], sk.offsets[jr]
        cols = [
            self.col[f"{s}humerus.rx"],
            self.col[f"{s}humerus.ry"],
            self.col[f"{s}humerus.rz"],
            self.col[f"{s}radius.rx"],
        ]
        lo, hi = self.limits()
        lo, hi = lo[cols], hi[cols]
        out_dir = 1.0 if s == "l" else -1.0

        T = self.T
        S = m.positions[:, jc]
        lateral = np.einsum("tij,j->ti", G[:, 0], np.array([out_dir, 0.0, 0.0]))

        def residual(q: np.ndarray, qref: np.ndarray, idx: np.ndarray) -> np.ndarray:
            """q (n, 4) at frames idx -> residuals (n, 9): wrist error, elbow-low and elbow-out preferences, damping."""
            Gh = G[idx, jc] @ Ch @ euler_to_matrix("xyz", q[:, :3]) @ Ch.T
            d = Gh @ oh
            W = S[idx] + d + (Gh @ Cr @ euler_to_matrix("x", q[:, 3:4]) @ Cr.T) @ orad
            return np.concatenate(
                [
                    W - wrist[idx],
                    0.08 * d[:, 2:3],
                    0.04 * (0.1 - np.sum(d * lateral[idx], 1, keepdims=True)),
                    0.02 * (q - qref),
                ],
                axis=1,
            )

        # frame 0: multi-start with scipy; then chunks of frames by a vectorised Levenberg-Marquardt,
        # each chunk starting from the previous chunk's last solution (so the elbow stays on one branch)
        best = None
        zero = np.array([0])
        for guess in ([0, 0, 0, -0.3], [1.5, 0, 0, -0.3], [-1.5, 0, 0, -0.3], [0, 0, 1.5, -0.3], [0, 0, -1.5, -0.3]):
            g0 = np.clip(np.array(guess, float), lo + 1e-6, hi - 1e-6)
            r = least_squares(lambda qq, g0=g0: residual(qq[None], g0[None], zero)[0], g0, bounds=(lo, hi))
            if best is None or r.cost < best.cost:
                best = r
        frames = np.arange(0, T, step)
        if frames[-1] != T - 1:
            frames = np.append(frames, T - 1)
        sol = np.empty((len(frames), 4))
        prev = best.x
        for c0 in range(0, len(frames), 8):
            sub = frames[c0 : c0 + 8]
            qref = np.tile(prev, (len(sub), 1))
            sol[c0 : c0 + 8] = _levenberg_marquardt(
                lambda qq, m, qref=qref, sub=sub: residual(qq, np.tile(qref, (m, 1)), np.tile(sub, m)), qref, lo, hi
            )
            prev = sol[min(c0 + 8, len(frames)) - 1]
        for i, c in enumerate(cols):
            self.ch[:, c] = np.interp(np.arange(T), frames, sol[:, i])

    def motion(self, kind: str, params: dict) -> Motion:
        lo, hi = self.limits()
        rot = [i for i, n in enumerate(self.names) if n.split(".")[1].startswith("r") and not n.startswith("root")]
        self.ch[:, rot] = np.clip(self.ch[:, rot], lo[rot], hi[rot])
        m = self.asf.motion_from_channels(self.ch, FPS, {"path": f"<synth:{kind}>", "format": "synth"})
        m.source["synth"] = {"kind": kind, **params}
        m.source["asf"] = self.asf.path
        return m

    def shoulder_frame(self, side: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Per-frame shoulder position and the person's forward, left and up unit vectors (world)."""
        m, G = self.fk()
        S = m.positions[:, m.joints.index(f"{side[0]}clavicle")]
        fwd = np.array([np.cos(self.yaw), np.sin(self.yaw), 0.0])
        left = np.array([-np.sin(self.yaw), np.cos(self.yaw), 0.0])
        return S, fwd, left, np.array([0.0, 0.0, 1.0])


def _arm_length(p: _Person, side: str) -> float:
    b = p.asf.bones
    return (b[f"{side[0]}humerus"].length + b[f"{side[0]}radius"].length) * CMU_UNIT_M


def _rest_wrist(p: _Person, side: str) -> np.ndarray:
    """Relaxed arm: wrist slightly forward of and below the shoulder, in the (fwd, left, up) frame."""
    la = _arm_length(p, side)
    out = 1.0 if side == "left" else -1.0
    return np.array([0.06, out * 0.06, -0.96 * la])


def _body(rng: np.random.Generator, height: float | None) -> tuple[float, AsfSkeleton]:
    h = float(rng.uniform(1.55, 1.95)) if height is None else float(height)
    return h, make_skeleton(h, rng=rng)


def _arms_rest(p: _Person, sides: tuple[str, ...] = ("left", "right"), extra: dict | None = None) -> None:
    for side in sides:
        S, fwd, left, up = p.shoulder_frame(side)
        rel = _rest_wrist(p, side)
        if extra and side in extra:
            rel = rel + extra[side]
        p.solve_arm(side, S + rel[0] * fwd + rel[1] * left + np.outer(np.ones(p.T), rel[2] * up))


# ---------------------------------------------------------------------------- single person
# paper 000's "exercise" set: every DOF moved in turn; (channel, excursion in degrees), both sides
_EXERCISE = (
    ("femur.rx", -45),
    ("femur.ry", 25),
    ("femur.rz", 25),
    ("tibia.rx", 70),
    ("foot.rx", 25),
    ("foot.rz", 15),
    ("lowerback.rx", 20),
    ("lowerback.ry", 20),
    ("lowerback.rz", 15),
    ("thorax.ry", 15),
    ("lowerneck.rx", 20),
    ("lowerneck.ry", 30),
    ("humerus.rx", -60),
    ("humerus.ry", 45),
    ("humerus.rz", 50),
    ("radius.rx", 80),
    ("wrist.ry", 40),
)


def _exercise(rng: np.random.Generator, height: float | None, speed: float) -> Motion:
    """Each DOF of each body segment in turn: out to its excursion and back (min-jerk), from rest."""
    h, asf = _body(rng, height)
    steps = []
    for name, deg in _EXERCISE:
        joint = name.split(".")[0]
        if joint in ("femur", "tibia", "foot", "humerus", "radius", "wrist"):
            for side in "lr":
                mirror = -1 if side == "r" and name.endswith((".ry", ".rz")) else 1
                steps.append((side + name, mirror * deg))
        else:
            steps.append((name, deg))
    move = float(rng.uniform(0.9, 1.1)) / speed  # seconds per DOF (out and back)
    T = int(round((len(steps) * move + 0.6) * FPS)) + 1
    p = _Person(asf, h, T, float(rng.uniform(-0.4, 0.4)), rng.uniform(-0.3, 0.3, 2))
    _arms_rest(p)
    p.ch[:] = p.ch[0]  # a constant rest pose (the arm IK's swivel may drift over a long clip)
    lo, hi = p.limits()
    scale = rng.uniform(0.8, 1.0, len(steps))
    for i, (name, deg) in enumerate(steps):
        c = p.col[name]
        amp = np.deg2rad(deg * scale[i])
        if not lo[c] <= p.ch[0, c] + amp <= hi[c]:  # the excursion goes the way the joint can move
            amp = -amp
        s = np.clip((p.t - (0.3 + i * move)) / move, 0.0, 1.0)
        p.add(name, amp * np.sin(np.pi * min_jerk(s)))
    p.place_on_floor(anchor_feet=False)
    return p.motion("exercise", {"height_m": h, "speed": speed, "dofs": [n for n, _ in steps]})


def _walk(rng: np.random.Generator, height: float | None, speed: float, duration: float) -> Motion:
    h, asf = _body(rng, height)
    T = int(round(duration * FPS)) + 1
    yaw = float(rng.uniform(-np.pi, np.pi))
    p = _Person(asf, h, T, yaw, rng.uniform(-1.0, 1.0, 2))
    period = float(rng.uniform(1.0, 1.15)) / speed * np.sqrt(h / 1.75)
    hip_amp = np.deg2rad(rng.uniform(22, 28)) * min(1.3, speed**0.5)
    phase0 = float(rng.uniform(0, 2 * np.pi))
    ramp = _ramp(p.t, 0.0, 0.6)
    left_stance = np.zeros(T, dtype=bool)
    for s, off in (("l", 0.0), ("r", np.pi)):
        ph = 2 * np.pi * p.t / period + phase0 + off
        flex = hip_amp * np.sin(ph) + np.deg2rad(5)  # swing while flexion grows: cos(ph) > 0
        stance_s = np.mod(ph - np.pi / 2, 2 * np.pi)  # 0..pi: stance, heel strike at 0
        knee = (
            np.deg2rad(5)
            + np.deg2rad(58) * np.clip(np.cos(ph - 0.35), 0, None) ** 1.5
            + np.deg2rad(12) * np.clip(np.sin(2 * stance_s), 0, None) * (stance_s < np.pi / 2)
        )
        ankle = np.deg2rad(8) * np.sin(ph + 0.5)
        p.set(f"{s}femur.rx", -ramp * flex)  # flexion is negative rx on this skeleton
        p.set(f"{s}tibia.rx", ramp * knee)
        p.set(f"{s}foot.rx", ramp * ankle)
        if s == "l":
            left_stance = np.cos(ph) < 0
    p.set("lowerback.rx", np.deg2rad(4))
    p.set("thorax.ry", ramp * np.deg2rad(4) * np.sin(2 * np.pi * p.t / period + phase0))
    p.place_on_floor(anchor_feet=True, left_stance=left_stance)
    for side, off in (("left", np.pi), ("right", 0.0)):
        S, fwd, left, up = p.shoulder_frame(side)
        rel = _rest_wrist(p, side)
        swing = 0.12 * speed * np.sin(2 * np.pi * p.t / period + phase0 + off) * ramp
        W = S + np.outer(rel[0] + swing, fwd) + rel[1] * left + np.outer(np.full(T, rel[2]) + 0.03 * np.abs(swing), up)
        p.solve_arm(side, W)
    return p.motion("walk", {"height_m": h, "speed": speed, "period_s": period, "yaw_rad": yaw})


def _arm_action(kind: str, rng: np.random.Generator, height: float | None, speed: float, side: str) -> Motion:
    h, asf = _body(rng, height)
    move = float(rng.uniform(0.9, 1.3)) / speed
    hold = float(rng.uniform(0.4, 0.8)) / speed
    t_start = float(rng.uniform(0.25, 0.45))
    duration = t_start + 2 * move + hold + (1.6 / speed if kind == "wave" else 0.0) + 0.3
    T = int(round(duration * FPS)) + 1
    yaw = float(rng.uniform(-0.4, 0.4))
    p = _Person(asf, h, T, yaw, rng.uniform(-0.3, 0.3, 2))
    p.place_on_floor(anchor_feet=False)
    other = "left" if side == "right" else "right"
    _arms_rest(p, (other,))
    la = _arm_length(p, side)
    out = 1.0 if side == "left" else -1.0
    rest = _rest_wrist(p, side)
    u = rng.uniform(-1, 1, 3)
    if kind == "push_forward":  # close a drawer: hand forward at waist-chest height
        goal = np.array([0.88 * la, out * 0.10, -0.25 * la]) + np.array([0.05, 0.05, 0.12]) * u
    elif kind == "reach_side":  # close a closet door: hand out to the side
        goal = np.array([0.25 * la, out * 0.85 * la, -0.05 * la]) + np.array([0.08, 0.05, 0.12]) * u
    elif kind == "reach_top":  # close a cabinet: hand up and forward, above the shoulder
        goal = np.array([0.45 * la, out * 0.08, 0.72 * la]) + np.array([0.08, 0.05, 0.08]) * u
    elif kind == "point_side":  # arm straight out sideways, slightly forward
        goal = np.array([0.35 * la, out * 0.90 * la, 0.10 * la]) + np.array([0.06, 0.02, 0.08]) * u
    elif kind == "wave":  # hand raised beside the head
        goal = np.array([0.18 * la, out * 0.35 * la, 0.55 * la]) + np.array([0.04, 0.04, 0.06]) * u
    else:  # pragma: no cover
        raise InvalidArgument(kind)
    t1 = t_start + move
    t2 = t1 + hold + (1.6 / speed if kind == "wave" else 0.0)
    s = _ramp(p.t, t_start, t1) - _ramp(p.t, t2, t2 + move)
    rel = rest[None] + s[:, None] * (goal - rest)[None]
    if kind == "wave":
        n_waves = 3
        w = np.clip((p.t - t1) / max(t2 - t1, 1e-6), 0, 1)
        env = np.sin(np.pi * w)
        rel[:, 1] += out * 0.12 * la * env * np.sin(2 * np.pi * n_waves * w)
    S, fwd, left, up = p.shoulder_frame(side)
    p.solve_arm(side, S + np.outer(rel[:, 0], fwd) + np.outer(rel[:, 1], left) + np.outer(rel[:, 2], up))
    return p.motion(
        kind,
        {
            "height_m": h,
            "speed": speed,
            "side": side,
            "goal_rel_shoulder_m": goal.tolist(),
            "t_reach_s": [t_start, t1],
            "t_return_s": [t2, t2 + move],
            "yaw_rad": yaw,
        },
    )


def _one_leg_balance(rng: np.random.Generator, height: float | None, speed: float, side: str) -> Motion:
    h, asf = _body(rng, height)
    lift = "l" if side == "left" else "r"
    stance = "r" if lift == "l" else "l"
    move = float(rng.uniform(0.9, 1.2)) / speed
    hold = float(rng.uniform(1.5, 2.5))
    t0 = 0.4
    shift = 0.6 / speed
    duration = t0 + shift + move + hold + move + shift + 0.4
    T = int(round(duration * FPS)) + 1
    p = _Person(asf, h, T, float(rng.uniform(-0.4, 0.4)), rng.uniform(-0.3, 0.3, 2))
    # weight shift over the stance foot: both hips ab/adduct, stance ankle compensates
    t1 = t0 + shift
    t2 = t1 + move
    t3 = t2 + hold
    t4 = t3 + move
    w = _ramp(p.t, t0, t1) - _ramp(p.t, t4, t4 + shift)
    lift_s = _ramp(p.t, t1, t2) - _ramp(p.t, t3, t4)
    hip_w = float(asf.bones["lhipjoint"].length * CMU_UNIT_M * asf.bones["lhipjoint"].direction[0])
    leg = float((asf.bones["lfemur"].length + asf.bones["ltibia"].length) * CMU_UNIT_M)
    theta = np.arcsin(min(0.9, hip_w / leg))
    best = None
    for sign in (1.0, -1.0):
        p.set(f"{stance}femur.rz", sign * theta * w)
        p.set(f"{lift}femur.rz", sign * theta * w)
        p.set(f"{stance}foot.rz", -sign * theta * w)
        m, _ = p.fk()
        pel = m.positions[:, 0, :2]
        foot = m.positions[:, m.joints.index(f"{stance}tibia"), :2]
        err = np.linalg.norm(pel[-T // 2] - foot[-T // 2]) if False else np.linalg.norm((pel - foot)[np.argmax(w)])
        if best is None or err < best[0]:
            best = (err, sign)
    sign = best[1]
    p.set(f"{stance}femur.rz", sign * theta * w)
    p.set(f"{lift}femur.rz", sign * theta * w)
    p.set(f"{stance}foot.rz", -sign * theta * w)
    hip_flex = np.deg2rad(rng.uniform(50, 75))
    knee = np.deg2rad(rng.uniform(60, 90))
    p.set(f"{lift}femur.rx", -hip_flex * lift_s)
    p.set(f"{lift}tibia.rx", knee * lift_s)
    p.set(f"{lift}foot.rx", np.deg2rad(15) * lift_s)
    # anchor on the stance foot for the whole clip
    p.set("root.tx", 0.0)
    p.set("root.ty", 0.0)
    p.set("root.tz", 0.0)
    m, _ = p.fk()
    j = m.joints.index(f"{stance}tibia")
    root = np.zeros((T, 3))
    root[:, :2] = p.origin - (m.positions[:, j, :2] - m.positions[0, j, :2])
    zi = [m.joints.index(f"{stance}{b}") for b in ("foot", "toes", "tibia")]
    root[:, 2] = -m.positions[:, zi, 2].min(axis=1)
    p.set_root(root)
    _arms_rest(
        p, extra={"left": np.array([0.0, 0.18, 0.15]) * np.array([1, 1, 1]), "right": np.array([0.0, -0.18, 0.15])}
    )
    return p.motion(
        "one_leg_balance",
        {
            "height_m": h,
            "speed": speed,
            "lifted": side,
            "hip_flexion_rad": hip_flex,
            "knee_flexion_rad": knee,
            "t_lift_s": [t1, t2],
            "t_lower_s": [t3, t4],
        },
    )


# ---------------------------------------------------------------------------- two people
def _pair(
    kind: str, rng: np.random.Generator, height: float | None, speed: float, offset: np.ndarray | None
) -> tuple[Motion, Motion]:
    hA, asfA = _body(rng, height)
    hB, asfB = _body(rng, None)
    dist = float(rng.uniform(0.7, 0.85))
    lateral = float(rng.uniform(-0.08, 0.08))
    move = {"handover": 1.0, "handshake": 0.9, "high_five": 0.6}[kind] * float(rng.uniform(0.9, 1.15)) / speed
    hold = {"handover": 0.5, "handshake": 1.5, "high_five": 0.15}[kind] / speed
    t0 = float(rng.uniform(0.3, 0.6))
    delay = {"handover": 0.35, "handshake": 0.05, "high_five": 0.0}[kind] / speed
    duration = t0 + delay + 2 * move + hold + 0.6
    T = int(round(duration * FPS)) + 1
    base = rng.uniform(-0.3, 0.3, 2)
    A = _Person(asfA, hA, T, 0.0, base)
    B = _Person(asfB, hB, T, np.pi, base + np.array([dist, lateral]))
    for p in (A, B):
        p.place_on_floor(anchor_feet=False)
        _arms_rest(p, ("left",))
    h_mean = 0.5 * (hA + hB)
    meet_z = {"handover": 0.62, "handshake": 0.6, "high_five": 0.97}[kind] * h_mean + float(
        rng.uniform(-0.05, 0.05)
    ) * h_mean
    meet = np.array([base[0] + dist / 2, base[1] + lateral / 2, meet_z])
    if offset is not None:
        meet = meet + np.asarray(offset, dtype=float)
    for p, t_start, sgn in ((A, t0, 1.0), (B, t0 + delay, -1.0)):
        S, fwd, left, up = p.shoulder_frame("right")
        rest = (
            S
            + _rest_wrist(p, "right")[0] * fwd
            + _rest_wrist(p, "right")[1] * left
            + np.outer(np.full(T, _rest_wrist(p, "right")[2]), up)
        )
        gap = 0.045 if kind != "high_five" else 0.03
        goal = meet - sgn * np.array([gap, 0.0, 0.0])
        t1 = t_start + move
        t2 = t0 + delay + move + hold
        s = _ramp(p.t, t_start, t1) - _ramp(p.t, t2, t2 + move)
        W = rest + s[:, None] * (goal[None] - rest)
        if kind == "handshake":  # three pumps while the hands are together
            w = np.clip((p.t - (t0 + delay + move)) / hold, 0, 1)
            W[:, 2] += 0.035 * np.sin(np.pi * w) * np.sin(2 * np.pi * 3 * w)
        p.solve_arm("right", W)
    params = {
        "meet_point_m": meet.tolist(),
        "distance_m": dist,
        "speed": speed,
        "offset_m": None if offset is None else list(map(float, offset)),
        "t_contact_s": t0 + delay + move,
        # the interaction's annotated segment: the observed agent's first move to the end of both retractions
        "segment_s": [t0, t0 + delay + 2 * move + hold],
    }
    a = A.motion(kind, {**params, "role": "observed", "height_m": hA})
    b = B.motion(kind, {**params, "role": "partner", "height_m": hB})
    return a, b


def synth(
    kind: str,
    seed: int = 0,
    *,
    height: float | None = None,
    speed: float | None = None,
    side: str = "right",
    duration: float = 4.0,
    offset: np.ndarray | None = None,
) -> Motion | tuple[Motion, Motion]:
    """Generate a procedural demonstration.

    Parameters
    ----------
    kind : one of ``SINGLE_KINDS`` (returns a Motion) or ``PAIR_KINDS`` (returns (observed, partner))
    seed : varies body size, position, target, speed
    height : standing height in metres (default: drawn from 1.55-1.95 m by seed)
    speed : time scale (1 = natural; default drawn from 0.85-1.2 by seed)
    side : arm (arm actions) or lifted leg (one_leg_balance)
    duration : seconds (walk only)
    offset : world shift (dx, dy, dz) metres of the meeting point (pair kinds), for generalisation tests
    """
    rng = np.random.default_rng(seed)
    if speed is None:
        speed = float(rng.uniform(0.85, 1.2))
    if not (np.isfinite(speed) and 0.2 <= speed <= 5.0):
        raise InvalidArgument(f"speed must be within 0.2-5, got {speed}")
    if height is not None and not (0.5 <= height <= 2.5):
        raise InvalidArgument(f"height must be within 0.5-2.5 m, got {height}")
    if side not in ("left", "right"):
        raise InvalidArgument(f"side must be 'left' or 'right', got {side!r}")
    gens: dict[str, Callable[[], Motion | tuple[Motion, Motion]]] = {
        "walk": lambda: _walk(rng, height, speed, duration),
        "one_leg_balance": lambda: _one_leg_balance(rng, height, speed, side),
        "exercise": lambda: _exercise(rng, height, speed),
        **{k: (lambda k=k: _arm_action(k, rng, height, speed, side)) for k in ARM_ACTIONS},
        **{k: (lambda k=k: _pair(k, rng, height, speed, offset)) for k in PAIR_KINDS},
    }
    if kind not in gens:
        raise InvalidArgument(f"unknown demonstration kind {kind!r}; valid: {', '.join(SINGLE_KINDS + PAIR_KINDS)}")
    out = gens[kind]()
    ms = out if isinstance(out, tuple) else (out,)
    for m in ms:
        m.source["seed"] = seed
    return out
