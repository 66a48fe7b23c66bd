"""Foot plants (robots.footplant): contacts and pinned targets on ankle paths whose plants are known."""

from __future__ import annotations

import numpy as np
import pytest

from lfdkit.robots.footplant import floor_height, foot_contacts, pin_plants

FPS = 30.0


def _step_cycle() -> np.ndarray:
    """An ankle (60, 3) m: planted at x = 0 for 20 frames, a 0.5 m swing 10 cm high over 10 frames, planted at
    x = 0.5 for 20 frames, a swing back over 10 frames; 8 cm above a floor at z = 0."""
    a = np.zeros((60, 3))
    a[:, 2] = 0.08
    u = np.linspace(0.0, 1.0, 12)[1:-1]
    a[20:30, 0] = 0.5 * u
    a[20:30, 2] += 0.1 * np.sin(np.pi * u)
    a[30:50, 0] = 0.5
    a[50:60, 0] = 0.5 * (1 - u)
    a[50:60, 2] += 0.1 * np.sin(np.pi * u)
    return a


def test_the_floor_is_where_the_ankles_stand():
    a = _step_cycle()
    assert floor_height(a, a + [0, 0, 0.02]) == pytest.approx(0.08)


def test_planted_runs_are_found_and_swings_are_not():
    contact, flat = foot_contacts(_step_cycle(), 0.08, FPS)
    assert flat[:19].all() and flat[32:49].all()  # the frames next to a swing move (central differences)
    assert not flat[21:29].any() and not flat[51:59].any()
    assert (contact >= flat).all()  # contact extends flat, never drops it


def test_a_landing_is_a_contact_before_the_foot_is_flat():
    """The ankle comes down within 4 cm but still moving fast: not flat yet, already a contact (heel strike)."""
    a = _step_cycle()
    a[28:30, 2] = 0.10  # low (2 cm above its stance) and fast in the last swing frames
    contact, flat = foot_contacts(a, 0.08, FPS)
    assert not flat[28] and contact[28:30].all()


def test_a_short_touch_is_noise():
    """Two frames of the return swing down on the floor and still: shorter than a plant (0.1 s), dropped."""
    a = _step_cycle()
    a[53:57, 0] = a[53, 0]
    a[54:56, 2] = 0.08
    _, flat = foot_contacts(a, 0.08, FPS)
    assert not flat[50:59].any()
    _, flat = foot_contacts(a, 0.08, FPS, min_s=0.05)
    assert flat[54:56].all()


def test_a_pinned_target_holds_then_fades_back():
    T = 40
    x = np.zeros((T, 1))
    x[:, 0] = 0.01 * np.arange(T)  # a target drifting 1 cm per frame (0.3 m/s)
    c = np.zeros(T, bool)
    c[5:15] = True
    out = pin_plants(x, c, FPS, release_s=0.2)  # 6 frames of release
    assert np.all(out[5:15, 0] == x[5, 0])  # held at the run's first frame
    off = out[15:21, 0] - x[15:21, 0]
    assert off[0] < 0 and np.all(np.diff(off) > 0) and off[-1] == pytest.approx(0.0)  # fades linearly
    np.testing.assert_array_equal(out[:5], x[:5])
    np.testing.assert_allclose(out[20:], x[20:])


def test_the_anchor_frame_sets_where_a_plant_is_held():
    x = np.arange(10.0)[:, None]
    c = np.zeros(10, bool)
    c[2:8] = True
    flat = np.zeros(10, bool)
    flat[4:8] = True  # the heel strike frames 2-3 come first; the foot rests where it is at frame 4
    out = pin_plants(x, c, FPS, anchor=flat)
    assert np.all(out[2:8, 0] == 4.0)


def test_empty_and_single_frame_inputs():
    c, f = foot_contacts(np.zeros((0, 3)), 0.0, FPS)
    assert c.shape == f.shape == (0,)
    c, f = foot_contacts(np.zeros((1, 3)), 0.0, FPS, min_s=0.0)
    assert c.tolist() == [True] and f.tolist() == [True]
