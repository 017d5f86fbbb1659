"""The worlds under the [choice] options and the robustness set-ups of issue 12.

The fast engine and the reference world stay bit-identical under every new option
(``test_reference.py`` style); the start modes and the layout draws are what
:func:`sim_world.scenario.build_scenario` gives every world, the pybullet world too;
the pick-up margin changes where a robot takes a target, by hand.
"""
import math

import numpy as np
import pytest

from helpers import assert_engine_matches_reference, small
from sim_world.engine.reference import ReferenceWorld
from sim_world.engine.simulation import Simulation
from sim_world.layouts import generate_layout, layout_for, load_world_file
from sim_world.scenario import build_scenario

R = 0.177   # m, robot radius


@pytest.mark.parametrize("extra", [
    {"signal__comm": "noisy_sound", "signal__queue": 3, "signal__filter": "adjacent"},
    {"signal__comm": "noisy_sound", "signal__queue": 3, "signal__filter_restart": "search_and_turn"},
    {"signal__comm": "noisy_sound", "signal__queue": 3, "signal__noise_kind": "bound"},
    {"controller__avoid_turn": "random_turn"},
    {"controller__avoid_spread_deg": 0.0},
    {"controller__pickup_margin": 0.1},
    {"world__start_mode": "annulus", "world__start_inner_radius": 0.8, "world__start_outer_radius": 4.0},
    {"world__start_mode": "uniform"},
    {"world__redraw_layout": True},
    {"world__layout_seed": 7, "world__nest_radius": 1.0, "world__cluster_radius": 2.0},
], ids=lambda d: ",".join(f"{k.split('__')[1]}={v}" for k, v in d.items()))
def test_engine_matches_reference_under_each_option(extra):
    p = small(controller__variant="rep_att", **extra)
    assert_engine_matches_reference(p, seed=4, steps=1500)


# --- start modes --------------------------------------------------------------------------
def _pairwise_min(pos):
    d = np.hypot(pos[:, None, 0] - pos[None, :, 0], pos[:, None, 1] - pos[None, :, 1])
    return d[~np.eye(len(pos), dtype=bool)].min()


def test_annulus_start_lies_in_the_annulus_without_overlaps_and_random_headings():
    p = small(world__robots=36, world__start_mode="annulus")
    scn = build_scenario(p, np.random.default_rng(3), seed=3)
    pos = np.column_stack([scn.robot_x, scn.robot_y])
    r = np.hypot(pos[:, 0], pos[:, 1])
    assert r.min() >= 0.8 and r.max() <= 4.0
    assert _pairwise_min(pos) >= 2 * R
    assert np.all(np.abs(scn.robot_heading) <= math.pi) and np.std(scn.robot_heading) > 1.0
    # uniform over the area: about (2^2 - 0.8^2) / (4^2 - 0.8^2) = 22 % of the robots within 2 m
    p100 = small(world__robots=100, world__size=40.0, world__start_mode="annulus")
    r = np.concatenate([np.hypot(m.robot_x, m.robot_y) for m in (
        build_scenario(p100, np.random.default_rng(k), seed=k) for k in range(5))])
    assert np.mean(r < 2.0) == pytest.approx((4 - 0.64) / (16 - 0.64), abs=0.05)


def test_uniform_start_covers_the_arena_clear_of_the_nest_and_walls():
    p = small(world__robots=40, world__start_mode="uniform")        # 20 m world
    scn = build_scenario(p, np.random.default_rng(2), seed=2)
    pos = np.column_stack([scn.robot_x, scn.robot_y])
    assert np.all(np.abs(pos) <= 10.0 - R)
    assert np.hypot(pos[:, 0], pos[:, 1]).min() >= 0.5 + R
    assert _pairwise_min(pos) >= 2 * R
    assert np.abs(pos).max() > 6.0                                   # not huddled at the nest


def test_random_starts_are_the_seeds_and_differ_from_the_rings():
    p = small(world__start_mode="annulus")
    a = build_scenario(p, np.random.default_rng(5), seed=5)
    b = build_scenario(p, np.random.default_rng(5), seed=5)
    c = build_scenario(p, np.random.default_rng(6), seed=6)
    rings = build_scenario(small(), np.random.default_rng(5), seed=5)
    assert a.robot_x.tolist() == b.robot_x.tolist() and a.robot_heading.tolist() == b.robot_heading.tolist()
    assert a.robot_x.tolist() != c.robot_x.tolist()
    assert a.robot_x.tolist() != rings.robot_x.tolist()


def test_a_start_that_does_not_fit_is_an_error():
    p = small(world__robots=200, world__start_mode="annulus", world__start_outer_radius=1.5)
    with pytest.raises(ValueError, match="no free start place"):
        build_scenario(p, np.random.default_rng(0), seed=0)
    with pytest.raises(ValueError, match="not beyond"):
        build_scenario(small(world__start_mode="annulus", world__start_outer_radius=0.5),
                       np.random.default_rng(0), seed=0)


@pytest.mark.parametrize("mode", ["annulus", "uniform"])
def test_every_world_starts_from_the_same_random_poses(mode):
    pytest.importorskip("pybullet")
    from sim_world.bullet.world import BulletWorld
    p = small(world__robots=6, world__start_mode=mode)
    sim, ref = Simulation(p, seed=9), ReferenceWorld(p, seed=9)
    bullet = BulletWorld(p, seed=9)
    try:
        want = np.column_stack([sim.scenario.robot_x, sim.scenario.robot_y, sim.scenario.robot_heading])
        assert np.array_equal(np.column_stack([ref.x, ref.y, ref.heading]), want)
        assert np.array_equal(np.column_stack([bullet.scenario.robot_x, bullet.scenario.robot_y,
                                               bullet.scenario.robot_heading]), want)
        assert bullet.poses()[:, :2] == pytest.approx(want[:, :2], abs=1e-3)   # the bodies placed there
    finally:
        bullet.close()


# --- layouts ----------------------------------------------------------------------------------
def test_redrawn_layouts_come_from_the_run_seed_not_params_run_seed():
    p = small(world__redraw_layout=True)
    a, b = Simulation(p, seed=11).scenario, Simulation(p, seed=12).scenario
    assert a.layout_source == "redrawn"
    assert not np.array_equal(a.targets, b.targets)
    want = generate_layout("two_clusters", 40, 20.0, [p.world.layout_seed, 11])
    assert np.array_equal(a.targets, want)
    assert np.array_equal(ReferenceWorld(p, seed=11).tx, want[:, 0])
    # its own stream: not the run generator's first draws
    assert not np.array_equal(want, generate_layout("two_clusters", 40, 20.0, 11))


def test_another_layout_seed_is_another_fixed_layout():
    from repatt_ros.core.params import load_params
    w = load_params(overrides={"world.layout_seed": 3, "world.distribution": "uniform"}).world
    t, source = layout_for(w)
    assert source == "generated"
    assert np.array_equal(t, layout_for(w, seed=99)[0])            # the run seed plays no part
    assert not np.allclose(t, load_world_file("uniform")["targets"])


# --- controller.pickup_margin ------------------------------------------------------------------
@pytest.mark.parametrize("margin, steps", [(0.0, 121), (0.1, 114)])
def test_pickup_margin_takes_the_target_that_much_earlier(margin, steps):
    """One robot from (-3, 0) facing +x towards one target at (-1, 0).

    It drives 0.605 x 0.025 = 0.015125 m a step and requests the pick-up at the first
    step whose start is within 0.177 + margin of the target, which then leaves the ground:
    the gap 2 - 0.015125 k is first <= 0.177 at k = 121 (0.169875 m), <= 0.277 at k = 114
    (0.27575 m).
    """
    p = small(world__robots=1, world__targets=0, world__size=10.0, world__start_mode="pose",
              world__start_x=-3.0, world__start_heading_deg=0.0, controller__pickup_margin=margin,
              controller__variant="random_walk", controller__p_base=0.0)
    ref = ReferenceWorld(p, seed=0)
    ref.tx, ref.ty, ref.on_ground = np.array([-1.0]), np.array([0.0]), np.array([True])
    x_at = None
    for _ in range(400):
        x_before = ref.x[0]
        ref.step()
        if ref.processing[0]:
            x_at = x_before
            break
    assert x_at is not None and not ref.on_ground[0]
    assert x_at == pytest.approx(-3.0 + steps * 0.605 * 0.025, abs=1e-9)
