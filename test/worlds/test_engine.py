"""The fast engine: determinism, invariants, homing rules, grid search."""
import math

import numpy as np
import pytest

from helpers import small
from sim_world.engine import kernels as engine
from sim_world.engine import targets
from sim_world.engine.simulation import Simulation
from sim_world.rules import goal_count

#: _take_target has no Python entry point when compiled (jit.COMPILED_CALLERS_ONLY): its source runs here
take_target = getattr(engine._take_target, "py_func", engine._take_target)


def trajectory(params, seed, seconds, every=1.0):
    sim = Simulation(params, seed)
    poses = []
    t = 0.0
    while t < seconds and not sim.done:
        t += every
        sim.advance_to(t)
        poses.append(np.column_stack([sim.world.px, sim.world.py, sim.world.heading]).copy())
    return sim, np.array(poses)


def test_same_seed_same_run_different_seed_different_run():
    p = small(signal__comm="noisy_sound", signal__queue=10)
    a, ta = trajectory(p, 5, 60.0)
    b, tb = trajectory(p, 5, 60.0)
    c, tc = trajectory(p, 6, 60.0)
    assert np.array_equal(ta, tb)
    assert not np.array_equal(ta[-1], tc[-1])
    ra, rb = Simulation(p, 5).run(), Simulation(p, 5).run()
    assert ra.t90 == rb.t90 and ra.delivered_times == rb.delivered_times
    assert ra.seed == 5


def test_paper_scenario_terminates_and_records_the_series():
    res = Simulation(small(world__robots=12, world__targets=60, world__size=30.0)).run()
    assert not res.censored and res.t90 is not None
    assert res.delivered >= goal_count(60, 0.9) == 54
    assert res.delivered_counts == sorted(res.delivered_counts)
    assert res.delivered_times == sorted(res.delivered_times)
    assert res.t90 == res.delivered_times[-1] == res.sim_time


def test_time_cap_censors_and_keeps_t90_apart():
    res = Simulation(small(run__time_cap=20.0)).run()
    assert res.censored and res.t90 is None
    assert res.sim_time == pytest.approx(20.0) and res.steps == 800


def test_invariants_over_a_run():
    p = small(world__robots=16, world__targets=60, controller__variant="repeller")
    sim = Simulation(p, seed=2)
    r = sim.core.radius
    half = sim.world.half_x
    worst_overlap = 0.0
    t = 0.0
    while not sim.done and t < 400:
        t += 0.5
        sim.advance_to(t)          # checks conservation after every call
        w = sim.world
        assert np.all(np.abs(w.px) <= half - r + 1e-9) and np.all(np.abs(w.py) <= half - r + 1e-9)
        d = np.hypot(w.px[:, None] - w.px[None], w.py[:, None] - w.py[None])
        np.fill_diagonal(d, np.inf)
        worst_overlap = max(worst_overlap, 2 * r - d.min())
        ground, held = int(w.alive.sum()), int(w.carried.sum() + w.processing.sum())
        assert ground + held + sim.delivered == sim.total
        assert np.all(w.carried <= p.controller.capacity)
    assert worst_overlap <= 1e-9


def test_conservation_check_catches_a_leak():
    sim = Simulation(small())
    sim.advance_to(1.0)
    sim.world.alive[0] = False   # a target vanishes without being carried
    with pytest.raises(Exception, match="not conserved"):
        sim.check_conservation()


@pytest.mark.parametrize("rule, stranded", [("full", True), ("full_or_timeout", False),
                                            ("full_or_empty_view", False)])
def test_homing_rules_on_a_world_with_a_partial_load(rule, stranded):
    # 7 targets, capacity 5, everything must be delivered: read literally, two are always left
    # in a searching robot's load; the timeout and empty-view rules bring them home.
    p = small(world__robots=2, world__targets=7, world__size=12.0, world__distribution="uniform",
              run__goal_fraction=1.0, run__time_cap=3000.0, controller__homing_rule=rule,
              controller__variant="random_walk")
    res = Simulation(p, seed=4).run()
    if stranded:
        assert res.censored and res.delivered <= 5
    else:
        assert not res.censored and res.delivered == 7


def test_global_detector_always_sees_the_nearest_target():
    p = small(controller__variant="global_detector")
    sim = Simulation(p, seed=1)
    sim.advance_to(0.025)
    w, o = sim.world, sim.obs
    assert np.all(o.n_seen == p.controller.capacity + 1)   # 40 in view, counted up to c_m + 1
    for i in range(len(w.px)):
        d = np.hypot(w.tx - o.x[i], w.ty - o.y[i])
        assert (o.target_x[i], o.target_y[i]) == (w.tx[np.argmin(d)], w.ty[np.argmin(d)])


def test_grid_search_equals_brute_force():
    p = small(world__targets=300, world__distribution="half_cluster")
    sim = Simulation(p, seed=0)
    w = sim.world
    rng = np.random.default_rng(9)
    w.alive[rng.random(len(w.alive)) < 0.3] = False
    for x, y in rng.uniform(-10, 10, size=(400, 2)):
        for radius in (3.0, 0.177):
            count, best = targets.nearest_target(w.tx, w.ty, w.alive, w.cell_start, w.cell_items,
                                                 _near(w), w.cell_size, w.half_x, w.half_y,
                                                 w.ncx, w.ncy, x, y, radius)
            d = np.where(w.alive, np.hypot(w.tx - x, w.ty - y), np.inf)
            assert count == int((d <= radius).sum())
            assert best == (int(np.argmin(d)) if count else -1)


def _near(w):
    """near_count recomputed from the ground targets (the engine keeps it incrementally)."""
    cx = np.clip(((w.tx + w.half_x) / w.cell_size).astype(int), 0, w.ncx - 1)
    cy = np.clip(((w.ty + w.half_y) / w.cell_size).astype(int), 0, w.ncy - 1)
    grid = np.zeros((w.ncy, w.ncx), dtype=np.int64)
    np.add.at(grid, (cy[w.alive], cx[w.alive]), 1)
    pad = np.pad(grid, 1)
    return sum(pad[1 + a:1 + a + w.ncy, 1 + b:1 + b + w.ncx] for a in (-1, 0, 1)
               for b in (-1, 0, 1)).reshape(-1)


def test_incremental_near_count_matches_recount():
    sim = Simulation(small(world__robots=12), seed=3)
    sim.advance_to(200.0)
    assert sim.world.alive.sum() < 40
    assert np.array_equal(sim.world.near_count, _near(sim.world))


def test_headings_are_the_first_draws_of_the_seed():
    sim = Simulation(small(), seed=11)
    expect = np.random.default_rng(11).uniform(-math.pi, math.pi, size=8)
    assert np.array_equal(sim.scenario.robot_heading, expect)


@pytest.mark.parametrize("enough", [1, 6, 10 ** 6])
def test_fine_grid_search_equals_brute_force(enough):
    """The nearest target exactly, the count up to ``enough`` (rows and cells past the nearest skipped)."""
    p = small(world__targets=300, world__distribution="half_cluster")
    sim = Simulation(p, seed=0)
    w = sim.world
    rng = np.random.default_rng(5)
    for t in np.flatnonzero(rng.random(len(w.alive)) < 0.3):
        take_target(w, int(t))          # keeps coarse and fine grids in step
    pts = rng.uniform(-10, 10, size=(500, 2))
    # points exactly between two targets: the tie goes to the lower index
    ground = np.flatnonzero(w.alive)
    a, b = ground[:20], ground[20:40]
    pts = np.vstack([pts, np.column_stack([(w.tx[a] + w.tx[b]) / 2, (w.ty[a] + w.ty[b]) / 2])])
    for radius in (3.0, 0.177):
        count = np.zeros(len(pts), dtype=np.int64)
        best = np.zeros(len(pts), dtype=np.int64)
        targets.nearest_fine(w.fine_x, w.fine_y, w.fine_id, w.fine_start, w.near_count, w.cell_size,
                             w.fine_size, w.half_x, w.half_y, w.ncx, w.ncy, w.fncx, w.fncy,
                             pts[:, 0].copy(), pts[:, 1].copy(), radius, enough, count, best)
        for (x, y), c, bb in zip(pts, count, best):
            d2 = np.where(w.alive, (w.tx - x) ** 2 + (w.ty - y) ** 2, np.inf)
            assert c == min(int((d2 <= radius * radius).sum()), enough)
            assert bb == (int(np.argmin(d2)) if c else -1)


def test_skipping_search_equals_brute_force_while_walkers_step_and_targets_leave():
    """nearest_fine_skipping answers as a full search every step; far walkers are answered without one."""
    p = small(world__targets=300, world__distribution="half_cluster")
    w = Simulation(p, seed=0).world
    rng = np.random.default_rng(8)
    n = 200
    xs = rng.uniform(-9.5, 9.5, n)
    ys = rng.uniform(-9.5, 9.5, n)
    cx, cy, c2 = np.zeros(n), np.zeros(n), np.full(n, -1.0)
    count = np.zeros(n, dtype=np.int64)
    best = np.zeros(n, dtype=np.int64)
    skipped = 0
    blind = 0
    for step in range(300):
        heading = rng.uniform(-np.pi, np.pi, n)
        xs = np.clip(xs + 0.015 * np.cos(heading), -9.9, 9.9)   # 1.5 cm a step, as a robot
        ys = np.clip(ys + 0.015 * np.sin(heading), -9.9, 9.9)
        if step % 10 == 0:
            for t in np.flatnonzero(w.alive & (rng.random(len(w.alive)) < 0.05)):
                take_target(w, int(t))
        skipped += int(((xs - cx) ** 2 + (ys - cy) ** 2 < c2).sum())
        targets.nearest_fine_skipping(w.fine_x, w.fine_y, w.fine_id, w.fine_start, w.near_count, w.cell_size,
                                      w.fine_size, w.half_x, w.half_y, w.ncx, w.ncy, w.fncx, w.fncy,
                                      xs, ys, 3.0, 6, count, best, w.tx, w.ty, w.alive, w.cell_start,
                                      w.cell_items, cx, cy, c2)
        d2 = np.where(w.alive[None, :],
                      (w.tx[None, :] - xs[:, None]) ** 2 + (w.ty[None, :] - ys[:, None]) ** 2, np.inf)
        seen = (d2 <= 9.0).sum(axis=1)
        blind += int((seen == 0).sum())
        assert np.array_equal(count, np.minimum(seen, 6)), step
        assert np.array_equal(best, np.where(seen > 0, np.argmin(d2, axis=1), -1)), step
        # a clearance never promises more room than there is around where it was measured
        far = c2 > 0
        room = np.sqrt(np.where(w.alive[None, :], (w.tx[None, :] - cx[far, None]) ** 2
                                + (w.ty[None, :] - cy[far, None]) ** 2, np.inf).min(axis=1)) - 3.0
        assert np.all(np.sqrt(c2[far]) < room), step
    assert blind > 1000 and skipped > 0.8 * blind      # most searches that find nothing are skipped


def single_robot(**kw):
    from repatt_ros.core.params import load_params
    base = {"world.size": 5.0, "world.arena_height": 3.0, "world.robots": 1, "world.targets": 0,
            "world.nest_radius": 0.0, "world.start_mode": "pose", "world.source_signal": "attraction",
            "robot.speed": 0.1, "signal.comm": "noisy_sound", "signal.queue": 40,
            "controller.variant": "selective_attraction", "run.time_cap": 60.0}
    base.update(kw)
    return load_params(overrides=base)


def test_single_robot_world_bands_and_walls():
    res = Simulation(single_robot(**{"robot.speed": 1e-4}), seed=1).run()
    assert res.censored and res.t90 is None and res.sim_time == pytest.approx(60.0)
    # starting 1.5 m from the source and barely moving: all the time in the 1-2 m band
    assert res.band_edges == [0.5, 1.0, 2.0]
    assert res.band_fractions == pytest.approx([0.0, 0.0, 1.0, 0.0])
    sim = Simulation(single_robot(**{"run.time_cap": 300.0}), seed=2)
    r = sim.core.radius
    t = 0.0
    while not sim.done:
        t += 1.0
        sim.advance_to(t)
        x, y = sim.world.px[0], sim.world.py[0]
        assert abs(x) <= 2.5 - r + 1e-9 and abs(y) <= 1.5 - r + 1e-9     # 5 m x 3 m walls
        assert np.hypot(x + 1.5, y) >= 0.27 - 1e-9                       # the speaker is an obstacle
    res = sim.result()
    assert sum(res.band_fractions) == pytest.approx(1.0)


def test_block_reach_bounds_everything_outside_the_3x3_cells():
    """targets.block_reach2: a cell side plus the gap to the cell's edges, squared (clearance and room)."""
    # cells of 2 m from (-5, -5): (0.5, -0.2) is in cell (2, 2) = [-1, 1] x [-1, 1]; the nearest
    # edge is x = 1, 0.5 away: 2 + 0.5 = 2.5 m, squared 6.25
    assert targets.block_reach2(0.5, -0.2, 2, 2, 2.0, 5.0, 5.0) == 6.25
    rng = np.random.default_rng(3)
    side, h = 1.5, 6.0
    for _ in range(300):
        x, y = rng.uniform(-h, h, 2)
        cx, cy = int((x + h) / side), int((y + h) / side)
        reach2 = targets.block_reach2(x, y, cx, cy, side, h, h)
        px, py = rng.uniform(-h, h, (2, 400))
        outside = (np.abs(((px + h) // side) - cx) > 1) | (np.abs(((py + h) // side) - cy) > 1)
        d2 = (px - x) ** 2 + (py - y) ** 2
        assert np.all(d2[outside] >= reach2)
        # never less than one cell side (a gap is never negative)
        assert reach2 >= side ** 2
