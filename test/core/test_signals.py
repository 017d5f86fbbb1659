"""Equations 1, 2, 4, 5 (signals) and 6 (Idealized Foraging) against hand-computed values."""
import math

import numpy as np
import pytest

from repatt_ros.core.signals import (linear_amplitude, noisy_amplitude, sense_intensities,
                                     sound_amplitude, source_amplitude)
from sim_world.idealized import idealized_time, mean_neighbour_distance, mean_nest_distance


def test_eq1_linear():
    assert linear_amplitude(6.0, 15.0) == pytest.approx(0.6)
    assert linear_amplitude(0.0, 15.0) == 1.0
    assert linear_amplitude(15.0, 15.0) == 0.0
    assert linear_amplitude(15.01, 15.0) == 0.0


def test_eq4_sound():
    assert sound_amplitude(5.0, 140.5193, 0.1193, 48.1824) == pytest.approx(125.5714, abs=1e-4)
    assert sound_amplitude(0.0, 140.5193, 0.1193, 48.1824) == pytest.approx(188.7017)
    assert sound_amplitude(15.0, 140.5193, 0.1193, 48.1824) == pytest.approx(71.6553, abs=1e-4)


def test_eq5_noise_is_multiplicative():
    assert noisy_amplitude(100.0, 1.0, 0.06) == pytest.approx(94.0)
    assert noisy_amplitude(100.0, -2.0, 0.06) == pytest.approx(112.0)
    assert noisy_amplitude(100.0, 0.0, 0.06) == 100.0


def test_source_amplitude_literal_cuts_at_c_max(defaults):
    sound = defaults.replace(signal__comm="sound").core()
    assert source_amplitude(5.0, sound) == pytest.approx(125.5714, abs=1e-4)
    assert source_amplitude(15.5, sound) == 0.0
    ideal = defaults.core()
    assert source_amplitude(6.0, ideal) == pytest.approx(0.6)


def _three_robots():
    # robot 0 at the origin, robot 1 3 m east, robot 2 12 m north
    x = np.array([0.0, 3.0, 0.0])
    y = np.array([0.0, 0.0, 12.0])
    return x, y


def test_eq2_sums_broadcasting_others_per_type(defaults, rng):
    x, y = _three_robots()
    on = np.array([[True, False], [True, True], [True, False]])
    out = np.zeros((3, 2))
    sense_intensities(x, y, x, y, on, True, defaults.core(), rng, out)
    assert out[0, 0] == pytest.approx(0.8 + 0.2)            # hears 1 (3 m) and 2 (12 m)
    assert out[0, 1] == pytest.approx(0.8)                  # only robot 1 sends attraction
    assert out[1, 0] == pytest.approx(0.8 + 0.175379, abs=1e-6)  # 2 is sqrt(153) m away
    assert out[1, 1] == 0.0                                  # never hears itself
    assert out[2, 1] == pytest.approx((15 - math.sqrt(153)) / 15)


def test_literal_sound_reads_zero_without_sources_in_range(defaults, rng):
    p = defaults.replace(signal__comm="noisy_sound").core()
    x = np.array([0.0, 20.0])
    y = np.zeros(2)
    on = np.array([[True, True], [True, True]])
    out = np.ones((2, 2))
    sense_intensities(x, y, x, y, on, True, p, rng, out)
    assert np.all(out == 0.0)


def test_noisy_literal_draws_one_normal_per_source_in_order(defaults):
    p = defaults.replace(signal__comm="noisy_sound").core()
    x, y = _three_robots()
    on = np.array([[True, False], [True, False], [True, False]])
    out = np.zeros((3, 2))
    sense_intensities(x, y, x, y, on, True, p, np.random.default_rng(7), out)
    z = np.random.default_rng(7).standard_normal(6)   # receivers 0, 1, 2; two sources each
    a = lambda d: 140.5193 * math.exp(-0.1193 * d) + 48.1824  # noqa: E731
    d12 = math.sqrt(153.0)
    expect0 = a(3.0) * (1 - 0.06 * z[0]) + a(12.0) * (1 - 0.06 * z[1])
    expect1 = a(3.0) * (1 - 0.06 * z[2]) + a(d12) * (1 - 0.06 * z[3])
    expect2 = a(12.0) * (1 - 0.06 * z[4]) + a(d12) * (1 - 0.06 * z[5])
    assert out[:, 0] == pytest.approx([expect0, expect1, expect2], rel=1e-12)
    assert np.all(out[:, 1] == 0.0)


def test_physical_model_ambient_once_no_cutoff(defaults, rng):
    p = defaults.replace(signal__comm="sound", signal__sound_model="physical").core()
    x = np.array([0.0, 20.0])
    y = np.zeros(2)
    on = np.array([[True, False], [False, False]])
    out = np.zeros((2, 2))
    sense_intensities(x, y, x, y, on, True, p, rng, out)
    # robot 1 hears robot 0 at 20 m (beyond c_max) plus the ambient once
    assert out[1, 0] == pytest.approx(48.1824 + 140.5193 * math.exp(-0.1193 * 20))
    assert out[0, 0] == pytest.approx(48.1824)   # nobody else broadcasts: ambient only
    assert out[0, 1] == pytest.approx(48.1824)


def test_static_sources_are_heard_by_everyone(defaults, rng):
    rx = np.array([0.0])
    ry = np.array([0.0])
    ex = np.array([0.0, 1.5])   # the robot itself, then a static attraction source 1.5 m east
    ey = np.array([0.0, 0.0])
    on = np.array([[False, False], [False, True]])
    out = np.zeros((1, 2))
    sense_intensities(rx, ry, ex, ey, on, True, defaults.core(), rng, out)
    assert out[0] == pytest.approx([0.0, 0.9])


def test_eq6_idealized_both_forms():
    # N_R = 2, V_R = 1 m/s, N_T = 10, R_C = 5, D_TB = 10 m, D_TN = 1 m, T_P = 5 s
    assert idealized_time(2, 1.0, 10, 5, 10.0, 1.0, 5.0, "per_trip") == pytest.approx(49.0)
    assert idealized_time(2, 1.0, 10, 5, 10.0, 1.0, 5.0, "printed") == pytest.approx(47.0)
    with pytest.raises(ValueError):
        idealized_time(2, 1.0, 10, 5, 10.0, 1.0, 5.0, "other")


def test_eq6_geometry_terms():
    line = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]])
    assert mean_nest_distance(line) == pytest.approx(1.5)
    assert mean_neighbour_distance(line, 1) == pytest.approx(1.0)
    assert mean_neighbour_distance(line, 2) == pytest.approx(1.25)
    with pytest.raises(ValueError):
        mean_neighbour_distance(line, 4)
