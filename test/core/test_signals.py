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


def test_noisy_literal_draws_one_normal_per_reading_in_order(defaults):
    """Eq 5 summed: ``sum A_j - sigma sqrt(sum A_j^2) z``, one N(0, 1) per reading with a source."""
    p = defaults.replace(signal__comm="noisy_sound").core()
    x, y = _three_robots()
    on = np.array([[True, False], [True, False], [True, False]])
    out = np.zeros((3, 2))
    rng = np.random.default_rng(7)
    sense_intensities(x, y, x, y, on, True, p, rng, out)
    z = np.random.default_rng(7).standard_normal(3)   # receivers 0, 1, 2, repulsion only (no attraction)
    a = lambda d: 140.5193 * math.exp(-0.1193 * d) + 48.1824  # noqa: E731
    d12 = math.sqrt(153.0)
    expect0 = a(3.0) + a(12.0) - 0.06 * math.sqrt(a(3.0) ** 2 + a(12.0) ** 2) * z[0]
    expect1 = a(3.0) + a(d12) - 0.06 * math.sqrt(a(3.0) ** 2 + a(d12) ** 2) * z[1]
    expect2 = a(12.0) + a(d12) - 0.06 * math.sqrt(a(12.0) ** 2 + a(d12) ** 2) * z[2]
    assert out[:, 0] == pytest.approx([expect0, expect1, expect2], rel=1e-12)
    assert np.all(out[:, 1] == 0.0)
    # exactly three draws were taken: the generators are in step
    assert rng.standard_normal() == np.random.default_rng(7).standard_normal(4)[3]


def test_noisy_total_has_the_distribution_of_a_draw_per_source(defaults):
    """Mean and spread of the one-draw reading equal those of eq 5 applied per source."""
    p = defaults.replace(signal__comm="noisy_sound").core()
    x, y = _three_robots()
    on = np.array([[True, False], [True, False], [True, False]])
    rng = np.random.default_rng(11)
    out = np.zeros((3, 2))
    once = np.array([sense_intensities(x, y, x, y, on, True, p, rng, out) or out[0, 0]
                     for _ in range(20000)])
    a = np.array([source_amplitude(3.0, p), source_amplitude(12.0, p)])
    z = np.random.default_rng(12).standard_normal((20000, 2))
    per_source = (a * (1 - 0.06 * z)).sum(axis=1)
    sd = 0.06 * math.sqrt((a ** 2).sum())
    for sample in (once, per_source):
        assert sample.mean() == pytest.approx(a.sum(), abs=4 * sd / math.sqrt(20000))
        assert sample.std() == pytest.approx(sd, rel=0.03)


def test_bound_noise_keeps_a_draw_per_source(defaults):
    p = defaults.replace(signal__comm="noisy_sound", signal__noise_kind="bound").core()
    x, y = _three_robots()
    on = np.array([[True, False], [True, False], [True, False]])
    out = np.zeros((3, 2))
    sense_intensities(x, y, x, y, on, True, p, np.random.default_rng(7), out)
    u = 2.0 * np.random.default_rng(7).random(6) - 1.0   # receivers 0, 1, 2; two sources each
    a = lambda d: 140.5193 * math.exp(-0.1193 * d) + 48.1824  # noqa: E731
    d12 = math.sqrt(153.0)
    expect0 = a(3.0) * (1 - 0.06 * u[0]) + a(12.0) * (1 - 0.06 * u[1])
    expect2 = a(12.0) * (1 - 0.06 * u[4]) + a(d12) * (1 - 0.06 * u[5])
    assert out[[0, 2], 0] == pytest.approx([expect0, expect2], rel=1e-12)


@pytest.mark.parametrize("comm", ["ideal", "sound", "noisy_sound"])
def test_receiver_grid_gives_the_bits_of_the_plain_sum(defaults, comm):
    """From GRID_MIN_RECEIVERS receivers on, the sums go through cells of side c_max: same bits."""
    from repatt_ros.core import signals
    p = defaults.replace(signal__comm=comm, signal__c_max=6.0).core()
    rng = np.random.default_rng(3)
    n = signals.GRID_MIN_RECEIVERS + 36
    x = rng.uniform(-40, 40, n)
    y = rng.uniform(-25, 25, n)
    x[:5] = y[:5] = 0.0           # a few receivers on top of each other
    ex = np.concatenate([x, [70.0, -3.0]])      # and two static sources, one far outside
    ey = np.concatenate([y, [0.0, 2.0]])
    on = np.zeros((n + 2, 2), dtype=bool)
    on[:n] = rng.random((n, 2)) < 0.6
    on[n:, 0] = True
    grid = np.zeros((n, 2))
    sense_intensities(x, y, ex, ey, on, True, p, np.random.default_rng(5), grid)
    plain = np.zeros((n, 2))
    for i in range(n):      # one receiver at a time: below the grid's threshold
        one = np.zeros((1, 2))
        mask_self = on.copy()
        mask_self[i] = False    # robot i does not hear itself
        sense_intensities(x[i:i + 1], y[i:i + 1], ex, ey, mask_self, False, p.__class__(
            **{**p._asdict(), "noisy": False}), np.random.default_rng(0), one)
        plain[i] = one[0]
    if comm == "noisy_sound":
        assert np.all(np.isfinite(grid)) and not np.array_equal(grid, plain)   # noise was added
        grid_clean = np.zeros((n, 2))
        clean = p.__class__(**{**p._asdict(), "noisy": False})
        sense_intensities(x, y, ex, ey, on, True, clean, np.random.default_rng(0), grid_clean)
        assert np.array_equal(grid_clean, plain)
    else:
        assert np.array_equal(grid, plain)
    assert (plain > 0).any() and (plain == 0).any()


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
