"""The sound model's exp (repatt_ros.core.fast_exp) and the row-wise sound sums that use it."""
import math

import numpy as np
import pytest

from repatt_ros.core import fast_exp, signals


def _ulps(got, want):
    return np.abs(got - want) / np.spacing(np.abs(want))


def _many(xs):
    return np.array([fast_exp.exp(float(v)) for v in xs])


def test_exp_by_hand():
    assert fast_exp.exp(0.0) == 1.0                       # k = 0, r = 0: the polynomial's 1
    assert fast_exp.exp(math.log(2.0)) == pytest.approx(2.0, rel=2.3e-16)
    assert fast_exp.exp(-1.0) == pytest.approx(0.36787944117144233, rel=2.3e-16)
    # eq 4 at the paper's fit: 140.5193 exp(-0.5965) + 48.1824 = 140.5193 * 0.5507358... + 48.1824
    assert 140.5193 * fast_exp.exp(-0.1193 * 5.0) + 48.1824 == pytest.approx(125.571415, abs=1e-6)


def test_exp_within_one_ulp_of_the_c_library():
    # eq 4's arguments: -alpha d for d within c_max (the paper: down to -1.79), densely
    near = np.linspace(-3.0, 0.0, 30001)
    wide = np.linspace(-700.0, 700.0, 14001)            # every binade the table serves
    for xs in (near, wide):
        got = _many(xs)
        want = np.array([math.exp(v) for v in xs])
        assert _ulps(got, want).max() <= 1.0
    got = _many(near)
    assert np.mean(got == np.array([math.exp(v) for v in near])) > 0.8   # most agree to the bit


def test_exp_clamps_outside_its_domain():
    assert fast_exp.exp(-1000.0) == fast_exp.exp(fast_exp.X_MIN)
    assert 0.0 <= fast_exp.exp(fast_exp.X_MIN) < 1e-320
    assert fast_exp.exp(1000.0) == fast_exp.exp(fast_exp.X_MAX)
    assert fast_exp.exp(fast_exp.X_MAX) == pytest.approx(math.exp(fast_exp.X_MAX), rel=2.3e-16)


def test_compiled_exp_gives_the_python_bits():
    pytest.importorskip("numba")
    from numba import njit

    @njit
    def many(xs, out):
        for i in range(xs.shape[0]):
            out[i] = fast_exp.exp(xs[i])

    xs = np.concatenate([np.linspace(-2.0, 0.0, 4001), np.linspace(-745.0, 709.0, 4001)])
    out = np.empty_like(xs)
    many(xs, out)
    assert np.array_equal(out, np.array([fast_exp.exp.py_func(float(v)) for v in xs]))


def _scratch(n, rows):
    """Work arrays for n receivers whose row buffer holds ``rows`` values (>= n)."""
    s = signals.make_sound_scratch(n, 0)
    return s._replace(rows=np.zeros(rows))


@pytest.mark.parametrize("comm", ["sound", "noisy_sound", "ideal_noisy"])
def test_row_sums_in_chunks_give_the_same_bits(defaults, comm):
    """_sum_rows with every emitter's row at once, a few at a time or one at a time: the same sums."""
    if comm == "ideal_noisy":
        p = defaults.replace(signal__comm="ideal").core()._replace(noisy=True)
    else:
        p = defaults.replace(signal__comm=comm).core()
    rng = np.random.default_rng(11)
    n = 30
    x = rng.uniform(-20, 20, n)
    y = rng.uniform(-20, 20, n)
    x[:3] = y[:3] = 1.0                         # three robots on one spot
    ex = np.concatenate([x, [0.0, 60.0, -5.0]])  # three static sources, one out of everyone's range
    ey = np.concatenate([y, [0.0, 0.0, 4.0]])
    on = np.zeros((n + 3, 2), dtype=bool)
    on[:n] = rng.random((n, 2)) < 0.5
    on[n:, 1] = True
    results = {}
    for label, rows in (("all", (n + 3) * n), ("chunks of 4", 4 * n), ("one", n)):
        out = np.zeros((n, 2))
        scratch = _scratch(n, rows)
        signals.sense_intensities(x, y, ex, ey, on, True, p, np.random.default_rng(2), out, scratch)
        results[label] = (out, scratch.sum_sq.copy())
    for label in ("all", "chunks of 4"):
        assert np.array_equal(results[label][0], results["one"][0]), label
        assert np.array_equal(results[label][1], results["one"][1]), label
    out = results["all"][0]
    assert (out > 0).any() and (out == 0).any()
    # and each receiver's noise-free sum is the sum of its sources' amplitudes, in emitter order
    clean = p._replace(noisy=False)
    out = np.zeros((n, 2))
    signals.sense_intensities(x, y, ex, ey, on, True, clean, np.random.default_rng(2), out,
                              _scratch(n, 4 * n))
    for i in (0, 3, 17):
        for k in (0, 1):
            want = 0.0
            for j in range(n + 3):
                if on[j, k] and j != i:
                    want += signals.source_amplitude(math.hypot(ex[j] - x[i], ey[j] - y[i]), clean)
            assert out[i, k] == want


def test_too_small_work_arrays_are_refused(defaults):
    p = defaults.replace(signal__comm="sound").core()
    x = np.zeros(4)
    on = np.ones((4, 2), dtype=bool)
    with pytest.raises(ValueError, match="SoundScratch too small"):
        signals.sense_intensities(x, x, x, x, on, True, p, np.random.default_rng(0), np.zeros((4, 2)),
                                  _scratch(4, 0))


def test_row_sums_by_hand(defaults):
    """Two robots 3 m apart and a static source: eq 4 per source, cut at c_max, not oneself."""
    p = defaults.replace(signal__comm="sound").core()
    x = np.array([0.0, 3.0])
    y = np.array([0.0, 0.0])
    ex = np.array([0.0, 3.0, 0.0])
    ey = np.array([0.0, 0.0, 14.0])          # 14 m from robot 0, sqrt(205) > 14.3 m from robot 1
    on = np.array([[True, False], [True, True], [False, True]])
    out = np.zeros((2, 2))
    signals.sense_intensities(x, y, ex, ey, on, True, p, np.random.default_rng(0), out)

    def a(d):
        return 140.5193 * math.exp(-0.1193 * d) + 48.1824

    assert out[0, 0] == pytest.approx(a(3.0), rel=1e-14)            # robot 1's repulsion
    assert out[1, 0] == pytest.approx(a(3.0), rel=1e-14)            # robot 0's (not its own)
    assert out[0, 1] == pytest.approx(a(3.0) + a(14.0), rel=1e-14)  # robot 1 and the source
    assert out[1, 1] == pytest.approx(a(math.hypot(3.0, 14.0)), rel=1e-14)   # 14.32 m < c_max 15


@pytest.mark.parametrize("comm", ["sound", "noisy_sound"])
def test_receiver_grid_batches_give_the_bits_of_the_rows(defaults, comm):
    """From GRID_MIN_RECEIVERS on, each emitter's receivers in reach are batched (_near_run, _add_near)."""
    p = defaults.replace(signal__comm=comm, signal__c_max=8.0).core()
    rng = np.random.default_rng(21)
    n = signals.GRID_MIN_RECEIVERS + 50
    x = rng.uniform(-30, 30, n)
    y = rng.uniform(-30, 30, n)
    on = rng.random((n, 2)) < 0.6
    sums = []
    for cells in (signals.grid_cells_bound(60.0, 60.0, p.c_max), 0):   # 0: no room for the grid
        scratch = signals.make_sound_scratch(n, cells)
        assert scratch.rows.shape == (n,) and scratch.near.shape == (n,)
        out = np.zeros((n, 2))
        signals.sense_intensities(x, y, x, y, on, True, p, np.random.default_rng(8), out, scratch)
        sums.append((out, scratch.sum_sq.copy()))
    assert np.array_equal(sums[0][0], sums[1][0]) and np.array_equal(sums[0][1], sums[1][1])
    assert (sums[0][0] > 0).any() and (sums[0][0] == 0).any()
