"""Scripted motions: velocity and acceleration against finite differences of the position, closed-form
properties (radius, amplitude, peak speed, extent), the YAML form and its errors."""

from __future__ import annotations

import numpy as np
import pytest

from fabgen.scenarios.motions import (MAX_HARMONICS, PEAK_SAMPLES, BackAndForth, Circular, Linear, MotionError, Smooth,
                                      motion_from_dict)

P0 = np.array([0.5, -0.1, 0.6])
MOTIONS = [Linear((0.1, -0.3, 0.05)), Circular((0.4, 0.0, 0.7), (0.2, 0.1, 1.0), -0.8),
           BackAndForth((1.0, 2.0, 0.0), 0.15, 2.5), Smooth(7, (0.05, 0.15, 0.08), 0.1),
           Smooth(1, (0.2, 0.0, 0.0), 0.3, harmonics=1)]
IDS = [m.kind + str(i) for i, m in enumerate(MOTIONS)]


@pytest.mark.parametrize("motion", MOTIONS, ids=IDS)
def test_velocity_and_acceleration_are_the_derivatives_of_the_position(motion):
    t = np.linspace(0.0, 12.0, 241)
    h = 1e-5
    p, v, a = motion.state(P0, t)
    assert p.shape == v.shape == a.shape == (len(t), 3)
    (pp, vp, _), (pm, vm, _) = motion.state(P0, t + h), motion.state(P0, t - h)
    np.testing.assert_allclose((pp - pm) / (2 * h), v, atol=1e-8)   # central differences: O(h^2) ~ 1e-10
    np.testing.assert_allclose((vp - vm) / (2 * h), a, atol=1e-8)
    np.testing.assert_allclose(p[0], P0, atol=1e-15)                  # every motion starts at p0


def test_circular_keeps_its_radius_and_plane():
    m = MOTIONS[1]
    k = np.array(m.axis) / np.linalg.norm(m.axis)
    p, v, _ = m.state(P0, np.linspace(0, 20, 400))
    r = p - np.array(m.center)
    radial = r - np.outer(r @ k, k)
    np.testing.assert_allclose(np.linalg.norm(radial, axis=1), np.linalg.norm(radial[0]), rtol=1e-12)
    np.testing.assert_allclose(r @ k, r[0] @ k, atol=1e-12)           # stays in its plane
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), 0.8 * np.linalg.norm(radial[0]), rtol=1e-12)
    # w < 0: clockwise about k, i.e. the angular momentum r x v points along -k
    assert np.all(np.cross(radial, v) @ k < 0)


def test_back_and_forth_amplitude_and_period():
    m = MOTIONS[2]
    u = np.array(m.direction) / np.linalg.norm(m.direction)
    t = np.linspace(0, 2.5, 1001)
    p, v, _ = m.state(P0, t)
    disp = (p - P0) @ u
    np.testing.assert_allclose(p - P0, np.outer(disp, u), atol=1e-15)  # along the direction only
    assert disp.max() == pytest.approx(0.15, abs=1e-9) and disp.min() == pytest.approx(-0.15, abs=1e-9)
    np.testing.assert_allclose(m.state(P0, [2.5])[0][0], P0, atol=1e-12)   # one period later, back at p0
    np.testing.assert_allclose(v[0], 0.15 * 2 * np.pi / 2.5 * u)             # starts along +u at its peak speed


def test_smooth_path_spans_its_extent_at_its_peak_speed_and_repeats():
    m = MOTIONS[3]
    t = np.linspace(0, m.period, 20001)
    p, v, _ = m.state(P0, t)
    np.testing.assert_allclose(p.max(axis=0) - p.min(axis=0), 2 * np.array(m.extent), rtol=1e-4)
    np.testing.assert_allclose(0.5 * (p.max(axis=0) + p.min(axis=0)), P0 + m.midrange, atol=1e-4)
    assert np.linalg.norm(v, axis=1).max() == pytest.approx(0.1, rel=1e-4)
    np.testing.assert_allclose(m.state(P0, [m.period])[0][0], P0, atol=1e-12)
    flat = MOTIONS[4].state(P0, np.linspace(0, 30, 300))[0]
    np.testing.assert_allclose(flat[:, 1:], np.tile(P0[1:], (300, 1)), atol=1e-15)   # a zero extent stays put
    assert PEAK_SAMPLES >= 1000


def test_smooth_is_deterministic_by_seed_and_hashable():
    a, b, c = Smooth(3, (0.1, 0.1, 0.1), 0.2), Smooth(3, (0.1, 0.1, 0.1), 0.2), Smooth(4, (0.1, 0.1, 0.1), 0.2)
    assert a == b and hash(a) == hash(b) and a != c
    t = np.linspace(0, 5, 50)
    np.testing.assert_array_equal(a.state(P0, t)[0], b.state(P0, t)[0])
    assert not np.allclose(a.state(P0, t)[0], c.state(P0, t)[0])


@pytest.mark.parametrize("motion", MOTIONS, ids=IDS)
def test_yaml_form_round_trips(motion):
    back = motion_from_dict(motion.to_dict(), "motion")
    assert back == motion
    t = np.linspace(0, 3, 7)
    np.testing.assert_array_equal(back.state(P0, t)[1], motion.state(P0, t)[1])


def test_circular_axis_defaults_to_z():
    m = motion_from_dict({"type": "circular", "center": [0, 0, 0], "angular_velocity": 1.0}, "m")
    assert m.axis == (0.0, 0.0, 1.0)


@pytest.mark.parametrize("data, match", [
    ([1, 2], r"^m: expected a mapping with a type \(linear, circular, back_and_forth, smooth\)"),
    ({"type": "spiral"}, r"^m.type: expected one of linear, circular, back_and_forth, smooth, got 'spiral'"),
    ({"type": "linear"}, r"^m: missing required key\(s\) velocity"),
    ({"type": "linear", "velocity": [0, 1]}, r"^m.velocity: expected a list of 3 numbers"),
    ({"type": "linear", "velocity": [0, 1, 0], "speed": 1}, r"^m: unknown key\(s\) speed"),
    ({"type": "circular", "center": [0, 0, 0], "axis": [0, 0, 0], "angular_velocity": 1}, r"^m.axis: must be a "
                                                                                           r"non-zero vector"),
    ({"type": "circular", "center": [0, 0, 0], "angular_velocity": float("nan")}, r"^m.angular_velocity: expected "
                                                                                  r"a finite number"),
    ({"type": "back_and_forth", "direction": [0, 0, 0], "amplitude": 0.1, "period": 1}, r"^m.direction: must be "
                                                                                        r"a non-zero vector"),
    ({"type": "back_and_forth", "direction": [1, 0, 0], "amplitude": 0.1, "period": 0}, r"^m.period: must be > 0"),
    ({"type": "back_and_forth", "direction": [1, 0, 0], "amplitude": -1, "period": 1}, r"^m.amplitude: must be > 0"),
    ({"type": "smooth", "seed": 1, "extent": [0, 0, 0], "speed": 0.1}, r"^m.extent: every value must be >= 0 and "
                                                                       r"one > 0"),
    ({"type": "smooth", "seed": 1, "extent": [0.1, 0, 0], "speed": 0.1, "harmonics": MAX_HARMONICS + 1},
     rf"^m.harmonics: must be 1 .. {MAX_HARMONICS}"),
    ({"type": "smooth", "seed": 1.5, "extent": [0.1, 0, 0], "speed": 0.1}, r"^m.seed: expected an integer"),
    ({"type": "smooth", "seed": 1, "extent": [0.1, 0, 0], "speed": 0}, r"^m.speed: must be > 0"),
])
def test_errors_name_the_field(data, match):
    with pytest.raises(MotionError, match=match):
        motion_from_dict(data, "m")


def test_errors_take_the_callers_exception():
    class Mine(ValueError):
        pass

    with pytest.raises(Mine, match=r"^obstacles\[2\].motion.period: must be > 0"):
        motion_from_dict({"type": "back_and_forth", "direction": [1, 0, 0], "amplitude": 0.1, "period": -1},
                         "obstacles[2].motion", error=Mine)
