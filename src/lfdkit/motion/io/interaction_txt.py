"""Two-person skeleton recordings in the "dt, n_joints, n_joints x (x, y, z) mm" text format.

One line per frame: the time since the previous frame in seconds, the joint count (8), then the
joints' x, y, z in millimetres in the sensor frame (x horizontal, y up, z depth). One file per
person; partners recorded together share the time column. Joint order (torso, head, gesture-arm
shoulder, other shoulder, gesture elbow, other elbow, gesture hand, other hand) is named
``torso, head, r_shoulder, l_shoulder, r_elbow, l_elbow, r_hand, l_hand`` (the gesture arm is taken
to be the right one). Data are converted to metres in a right-handed z-up frame: x stays, z is the sensor's
up, y its depth. The sensor frame (x, y up, z depth) is left-handed: with a rotation to z-up instead (as
for y-up mocap), in every shared recording (32 person-recordings) the gesture-arm shoulder lies on the
person's left when they face their partner, i.e. the person comes out mirrored, a right-handed wave or
hand-shake as a left-handed one (issue 20; ``tests/test_formats.py`` checks the side on the shared data).

A partner's arm that is a constant fill-in (elbow and hand a rigid chain that never moves relative
to the shoulder) is detected and listed in ``motion.source["filled_joints"]``, so models can ignore it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lfdkit.errors import ParseError
from lfdkit.motion.io._text import floats, read_text
from lfdkit.motion.motion import Motion

__all__ = ["load_interaction_txt", "MARKERS8", "looks_like_interaction_txt"]

# sensor (x horizontal, y up, z depth; left-handed) -> right-handed z-up: (x, z, y), a reflection (det -1)
SENSOR_TO_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])

MARKERS8 = ["torso", "head", "r_shoulder", "l_shoulder", "r_elbow", "l_elbow", "r_hand", "l_hand"]


def looks_like_interaction_txt(first_line: str) -> bool:
    tok = first_line.split()
    try:
        return len(tok) >= 5 and int(float(tok[1])) * 3 + 2 == len(tok)
    except ValueError:
        return False


def load_interaction_txt(path: str | Path) -> Motion:
    """Load one person of a two-person recording.

    Returns
    -------
    Motion, positions shape (T, 8, 3) metres z-up, ``source["frame_dt"]`` the per-frame time steps
    """
    path = str(path)
    text = read_text(path)
    rows = []
    for ln, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        tok = line.split()
        if len(tok) < 2:
            raise ParseError(path, f"expected 'dt n_joints x y z ...', found {line.strip()[:40]!r}", ln)
        vals = floats(tok, None, path, ln, "frame")
        n = int(vals[1])
        if vals[1] != n or n != 8:
            raise ParseError(path, f"joint count must be 8, found {tok[1]!r}", ln)
        if len(vals) != 2 + 3 * n:
            raise ParseError(path, f"expected {2 + 3 * n} numbers for {n} joints, found {len(vals)}", ln)
        if vals[0] < 0:
            raise ParseError(path, f"negative time step {vals[0]}", ln)
        rows.append(vals)
    if len(rows) < 2:
        raise ParseError(path, f"need at least 2 frames, found {len(rows)}")
    a = np.array(rows)
    dt = a[:, 0]
    xyz = a[:, 2:].reshape(len(a), 8, 3) * 1e-3 @ SENSOR_TO_Z_UP.T
    steps = dt[1:] if dt[0] == 0 else dt
    fps = 1.0 / float(np.mean(steps)) if np.mean(steps) > 0 else 30.0
    filled = []
    for sh, el, ha in ((2, 4, 6), (3, 5, 7)):  # a rigid chain hanging from the shoulder = a fill-in, not motion
        upper = np.ptp(xyz[:, el] - xyz[:, sh], axis=0).max()
        lower = np.ptp(xyz[:, ha] - xyz[:, el], axis=0).max()
        if upper < 1e-3 and lower < 1e-3:
            filled += [MARKERS8[el], MARKERS8[ha]]
    return Motion(
        positions=xyz,
        joints=list(MARKERS8),
        fps=fps,
        source={
            "path": path,
            "format": "interaction_txt",
            "units_in": "mm",
            "frame_dt": dt.tolist(),
            "filled_joints": filled,
        },
    )
