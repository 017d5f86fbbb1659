"""The shared world rules (sim_world.rules) on hand-computed cases; compiled = source.

The engine's grid searches (its compiled twins of the nearest-target rule) equal the rule.
"""
import math

import numpy as np
import pytest

from helpers import small
from repatt_ros.core.options import ACQUIRING, AVOIDING, HOMING, SEARCHING
from sim_world import rules
from sim_world.rules import (add_band_time, band_fractions, band_index, CONTACT_EPS, deposit_allowed,
                             emitter_table, finish_allowed, goal_count, nearest_within, nest_is_obstacle,
                             nest_reach, pickup_allowed, pickup_reach, run_goal)

EDGES = np.array([0.5, 1.0, 2.0])
TX = np.array([1.0, 0.0, 0.5, 3.0])      # targets (1, 0), (0, 1), (0.5, 0.5), (3, 0): d2 = 1, 1, 0.5, 9
TY = np.array([0.0, 1.0, 0.5, 0.0])
ALL = np.ones(4, dtype=np.bool_)
NOT_2 = np.array([True, True, False, True])


def test_reaches():
    assert CONTACT_EPS == 1e-9
    assert pickup_reach(0.2) == 0.2 + 1e-9
    assert nest_reach(0.5, 0.177, 5e-3) == 0.5 + 0.177 + 5e-3


@pytest.mark.parametrize("requested, processing, pick, finish", [
    (True, False, True, False), (True, True, False, True), (False, False, False, False),
    (False, True, False, False)])
def test_pickup_and_finish_need_the_processing_state(requested, processing, pick, finish):
    assert pickup_allowed(requested, processing) == pick
    assert finish_allowed(requested, processing) == finish


@pytest.mark.parametrize("requested, carried, x, y, expect", [
    (True, 2, 0.6, 0.3, True),      # 0.36 + 0.09 = 0.45 <= 0.677^2 = 0.458329
    (True, 2, 0.6, 0.35, False),    # 0.36 + 0.1225 = 0.4825 > 0.458329
    (True, 2, -0.677, 0.0, True),   # on the reach exactly
    (True, 0, 0.0, 0.0, False),     # nothing to deliver
    (False, 3, 0.0, 0.0, False),    # not asked
])
def test_deposit_rule(requested, carried, x, y, expect):
    assert deposit_allowed(requested, carried, x, y, 0.677) == expect


@pytest.mark.parametrize("on_ground, reach, expect", [
    (ALL, 1.0, (3, 2)),            # (0.5, 0.5) nearest
    (NOT_2, 1.0, (2, 0)),          # tie at d = 1 between 0 and 1: the lower index
    (ALL, 0.5, (0, -1)),           # none within 0.5 m (nearest is 0.707 m)
    (ALL, math.inf, (4, 2)),       # the Global Detector sees every ground target
    (np.zeros(4, dtype=np.bool_), math.inf, (0, -1)),
])
def test_nearest_within(on_ground, reach, expect):
    assert tuple(nearest_within(TX, TY, on_ground, 0.0, 0.0, reach)) == expect


@pytest.mark.parametrize("d, k", [(0.0, 0), (0.2, 0), (0.5, 1), (0.99, 1), (1.0, 2), (1.999, 2),
                                  (2.0, 3), (50.0, 3)])
def test_band_index(d, k):
    assert band_index(d, EDGES) == k


def test_band_time_and_fractions():
    band_time = np.zeros(4)
    # distances from (1, 1): 0.3, 1.5, 1.5, 10
    px = np.array([1.3, 1.0, -0.5, 11.0])
    py = np.array([1.0, 2.5, 1.0, 1.0])
    add_band_time(px, py, 1.0, 1.0, EDGES, band_time, 0.025)
    assert band_time.tolist() == [0.025, 0.0, 0.05, 0.025]
    assert band_fractions(np.array([1.0, 1.0, 2.0]), 4.0) == [0.25, 0.25, 0.5]
    assert band_fractions(np.zeros(3), 0.0) == []


def test_emitter_table_robots_then_static_sources():
    ex, ey, on = emitter_table(2, np.array([[5.0, 6.0, 1.0], [7.0, 8.0, 0.0]]))
    assert ex.tolist() == [0.0, 0.0, 5.0, 7.0] and ey.tolist() == [0.0, 0.0, 6.0, 8.0]
    assert on.tolist() == [[False, False], [False, False], [False, True], [True, False]]
    ex, ey, on = emitter_table(3, np.zeros((0, 3)))
    assert ex.shape == (3,) and on.shape == (3, 2) and not on.any()


def test_the_nest_blocks_every_state_but_homing():
    assert [bool(nest_is_obstacle(s)) for s in (SEARCHING, ACQUIRING, HOMING, AVOIDING)] == \
        [True, True, False, True]
    states = np.array([SEARCHING, HOMING, AVOIDING, HOMING], dtype=np.int8)
    assert nest_is_obstacle(states).tolist() == [True, False, True, False]


@pytest.mark.parametrize("total, fraction, goal", [(200, 0.9, 180), (7, 0.5, 4), (10, 1.0, 10),
                                                   (3, 0.9, 3), (0, 0.9, None)])
def test_goal(total, fraction, goal):
    assert run_goal(total, fraction) == goal
    if total:
        assert goal_count(total, fraction) == goal


CASES = [
    (rules.pickup_reach, (0.177,)), (rules.nest_reach, (0.5, 0.177, 1e-9)),
    (rules.pickup_allowed, (True, False)), (rules.pickup_allowed, (True, True)),
    (rules.finish_allowed, (True, True)), (rules.finish_allowed, (False, True)),
    (rules.deposit_allowed, (True, 2, 0.6, 0.3, 0.677)),
    (rules.deposit_allowed, (True, 2, 0.6, 0.35, 0.677)),
    (rules.nearest_within, (TX, TY, NOT_2, 0.1, -0.2, 1.3)),
    (rules.nearest_within, (TX, TY, ALL, 0.0, 0.0, math.inf)),
    (rules.band_index, (1.5, EDGES)), (rules.band_index, (0.1, EDGES)),
    (rules.nest_is_obstacle, (HOMING,)), (rules.nest_is_obstacle, (SEARCHING,)),
]


@pytest.mark.parametrize("rule, args", CASES)
def test_compiled_rules_equal_their_source(rule, args):
    if not hasattr(rule, "py_func"):
        pytest.skip("numba is not in use")
    assert rule(*args) == rule.py_func(*args)


def test_compiled_band_time_equals_its_source():
    if not hasattr(add_band_time, "py_func"):
        pytest.skip("numba is not in use")
    rng = np.random.default_rng(5)
    px, py = rng.uniform(-3, 3, 50), rng.uniform(-3, 3, 50)
    a, b = np.zeros(4), np.zeros(4)
    add_band_time(px, py, 0.2, -0.4, EDGES, a, 0.025)
    add_band_time.py_func(px, py, 0.2, -0.4, EDGES, b, 0.025)
    assert a.tolist() == b.tolist() and a.sum() > 0


@pytest.mark.parametrize("view", [3.0, 0.177 + 1e-9])
def test_engine_grid_searches_equal_the_rule(view):
    """Check that the fast engine's nearest-target searches answer as the rule.

    The fine-grid and coarse-grid searches (its compiled twins) answer as
    :func:`sim_world.rules.nearest_within`, with targets taken off the ground.
    """
    from sim_world.engine import kernels, targets
    from sim_world.engine.simulation import Simulation
    sim = Simulation(small(world__targets=120, world__size=20.0, controller__view_range=3.0), seed=1)
    w = sim.world
    rng = np.random.default_rng(2)
    for t in rng.choice(len(w.tx), 30, replace=False):
        getattr(kernels._take_target, "py_func", kernels._take_target)(w, t)   # no Python entry compiled
    # points on and near targets (ties and edge cases) and anywhere in the arena
    xs = np.concatenate([w.tx[:40] + rng.normal(0, 0.1, 40), rng.uniform(-w.half_x, w.half_x, 200)])
    ys = np.concatenate([w.ty[:40] + rng.normal(0, 0.1, 40), rng.uniform(-w.half_y, w.half_y, 200)])
    count = np.zeros(len(xs), dtype=np.int64)
    best = np.zeros(len(xs), dtype=np.int64)
    targets.nearest_fine(w.fine_x, w.fine_y, w.fine_id, w.fine_start, w.near_count, w.cell_size,
                         w.fine_size, w.half_x, w.half_y, w.ncx, w.ncy, w.fncx, w.fncy,
                         xs, ys, view, 10 ** 9, count, best)   # counted in full
    seen = 0
    for i in range(len(xs)):
        expect = tuple(nearest_within(w.tx, w.ty, w.alive, xs[i], ys[i], view))
        assert (count[i], best[i]) == expect
        coarse = targets.nearest_target(w.tx, w.ty, w.alive, w.cell_start, w.cell_items, w.near_count,
                                        w.cell_size, w.half_x, w.half_y, w.ncx, w.ncy, xs[i], ys[i], view)
        assert tuple(coarse) == expect
        seen += expect[0] > 0
    assert seen > 20       # the comparison saw targets in reach
    every = targets.nearest_target(w.tx, w.ty, w.alive, w.cell_start, w.cell_items, w.near_count,
                                   w.cell_size, w.half_x, w.half_y, w.ncx, w.ncy, 1.0, 2.0, math.inf)
    assert tuple(every) == tuple(nearest_within(w.tx, w.ty, w.alive, 1.0, 2.0, math.inf))
