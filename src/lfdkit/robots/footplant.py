"""Foot plants: when a human foot stands on the floor, and robot foot targets that stay put while it does.

A retargeted foot follows the human's leg directions at the robot's link lengths; the robot's legs are not
the person's, so a foot that stands still in the recording drifts on the robot's floor (foot sliding).
:func:`foot_contacts` finds the frames in which a human foot is planted (low and slow, from the recording's
own floor height); :func:`pin_plants` holds a target still over each plant and, once the foot lifts, lets
the difference to the free target fade within ``release_s`` (the classic footskate clean-up: Kovar,
Schreiner and Gleicher, "Footskate cleanup for motion capture editing", SCA 2002).
"""

from __future__ import annotations

import numpy as np

__all__ = ["foot_contacts", "floor_height", "pin_plants", "PLANT_HEIGHT_M", "PLANT_SPEED_M_PER_S"]

PLANT_HEIGHT_M = 0.04  #: a human ankle at most this high above its lowest stance height may stand
PLANT_SPEED_M_PER_S = 0.4  #: ... and moves horizontally slower than this
PLANT_MIN_S = 0.1  #: plants shorter than this are noise (a heel brushing the floor)


def floor_height(*ankles: np.ndarray) -> float:
    """The recording's floor, as the height of a standing ankle (m): the 2nd percentile of the ankle heights
    (T, 3) given, the lowest over the feet. Estimated from the data: recordings differ in where their floor
    is and how high the ankle marker sits above it."""
    return float(min(np.percentile(np.asarray(a, float)[:, 2], 2) for a in ankles))


def foot_contacts(
    ankle: np.ndarray,
    floor_h: float,
    fps: float,
    *,
    height: float = PLANT_HEIGHT_M,
    speed: float = PLANT_SPEED_M_PER_S,
    min_s: float = PLANT_MIN_S,
) -> tuple[np.ndarray, np.ndarray]:
    """The plants of an ankle (T, 3) m, z up: ``(contact, flat)`` (T,) bool each.

    ``flat``: within ``height`` of ``floor_h`` and slower than ``speed`` m/s horizontally (central
    differences), in runs of at least ``min_s`` seconds, one-frame gaps closed: the foot flat on the floor.
    ``contact``: each such run extended back over the low frames before it (the heel strike and the roll
    onto the sole: a person's ankle still moves there, a flat robot foot must already stand where the
    person's foot comes to rest)."""
    a = np.asarray(ankle, float)
    T = len(a)
    if T == 0:
        return np.zeros(0, bool), np.zeros(0, bool)
    v = np.zeros(T)
    if T > 1:
        v = np.linalg.norm(np.gradient(a[:, :2], axis=0), axis=1) * fps
    low = a[:, 2] - floor_h < height
    flat = low & (v < speed)
    flat[1:-1] |= flat[:-2] & flat[2:]  # a one-frame gap
    n_min = max(1, int(round(min_s * fps)))
    for s, e in _runs(flat):
        if e - s < n_min:
            flat[s:e] = False
    contact = flat.copy()
    for s, _ in _runs(flat):
        while s > 0 and low[s - 1] and not contact[s - 1]:
            s -= 1
            contact[s] = True
    return contact, flat


def pin_plants(
    target: np.ndarray, contact: np.ndarray, fps: float, release_s: float = 0.15, anchor: np.ndarray | None = None
) -> np.ndarray:
    """``target`` (T, k) held still over each run of ``contact`` (T,): at its value at the run's first
    ``anchor`` frame (T,) bool (default: the run's first frame); after a run, the difference to ``target``
    decays linearly to zero over ``release_s`` seconds (a later plant starts from wherever the faded target
    is). Returns a new (T, k) array."""
    x = np.asarray(target, float)
    c = np.asarray(contact, bool)
    anc = c if anchor is None else np.asarray(anchor, bool) & c
    out = x.copy()
    n_rel = max(1, int(round(release_s * fps)))
    off = np.zeros(x.shape[1:])
    left = 0  # frames of release to go
    runs = {s: e for s, e in _runs(c)}
    t = 0
    while t < len(x):
        if t in runs:
            e = runs[t]
            hits = np.flatnonzero(anc[t:e])
            k = t + (int(hits[0]) if hits.size else 0)
            held = x[k] + off
            out[t:e] = held
            off = held - x[e - 1]
            left = n_rel
            t = e
            continue
        if left > 0:
            off = off * (left - 1) / left
            left -= 1
        out[t] = x[t] + off
        t += 1
    return out


def _runs(c: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) of each run of True in a bool vector."""
    d = np.diff(np.r_[0, c.astype(np.int8), 0])
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1), strict=True))
