"""Homing round an obstacle (issue 31 item 4): controller.homing_avoidance.

``straight`` (the paper's, the default) avoids a bump as in any state and drives straight
at the nest again: behind a wall it never gets home.  ``follow`` (Bug-style, bumpers,
odometry and the nest bearing only) gets round a wall, a box, a disc and out of a cup, on
crafted scenes in the engine; the reference world steps with it identically; the core's
state functions on hand-made cases; the choice leaves a run without obstacles alone.
"""
import math

import numpy as np
import pytest

from helpers import assert_engine_matches_reference, small
from repatt_ros.core.options import AVOIDING, HOMING, SEARCHING
from repatt_ros.core.params import load_params
from repatt_ros.core.policy import (controller_step, FOLLOW_AWAY, make_command, make_controller_state,
                                    make_observation)

WALL = [{"segment": [4.0, -3.0, 4.0, 3.0], "thickness": 0.2}]
SCENES = {
    "wall": WALL,
    "box": [{"box": [3.0, -2.0, 5.0, 2.5]}],
    "disc": [{"disc": [4.5, 0.0, 1.5]}],
    # a cup open away from the nest, the robot and its target inside it
    "cup": [{"segment": [4.0, -2.0, 4.0, 2.0], "thickness": 0.2},
            {"segment": [4.0, 2.0, 8.0, 2.0], "thickness": 0.2},
            {"segment": [4.0, -2.0, 8.0, -2.0], "thickness": 0.2}],
}


def one_robot_behind(obstacles, mode, **extra):
    """One robot at (7.5, 0) facing its one target at (7, 0), capacity 1: it picks it and homes."""
    over = {"world.robots": 1, "world.targets": 1, "world.distribution": "one_cluster",
            "world.cluster_distance": 7.0, "world.cluster_radius": 0.01, "world.start_mode": "pose",
            "world.start_x": 7.5, "world.start_y": 0.0, "world.start_heading_deg": 180.0,
            "controller.capacity": 1, "controller.variant": "random_walk", "run.time_cap": 300.0,
            "world.obstacles": obstacles, "controller.homing_avoidance": mode}
    over.update(extra)
    return load_params(overrides=over)


@pytest.mark.parametrize("scene", SCENES)
def test_following_gets_a_robot_home_round_the_obstacle(scene):
    """Deterministic: no draw while following; the path is at most a few times the straight line."""
    from sim_world.engine.simulation import Simulation
    results = [Simulation(one_robot_behind(SCENES[scene], "follow"), seed=s).run() for s in (0, 1)]
    assert all(r.delivered == 1 for r in results)
    assert results[0].t90 == results[1].t90 < 80.0       # 7 m straight: 11.6 s + 5 s processing


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_straight_homing_stays_behind_the_wall(seed):
    from sim_world.engine.simulation import Simulation
    res = Simulation(one_robot_behind(WALL, "straight"), seed=seed).run()
    assert res.censored and res.delivered == 0


def test_a_following_robot_never_enters_the_obstacle_and_keeps_near_it():
    from sim_world.engine.simulation import Simulation
    from sim_world.rules import nearest_obstacle
    sim = Simulation(one_robot_behind(WALL, "follow"), seed=0)
    rows, r = sim.scenario.obstacles, sim.core.radius
    gaps, along = [], []
    while not sim.done:
        sim.advance_to(sim.time + sim.core.dt)
        gaps.append(nearest_obstacle(rows, sim.world.px[0], sim.world.py[0])[0])
        if sim.state.follow_side[0] != 0:
            along.append(gaps[-1])
    assert min(gaps) >= r - 1e-9
    assert len(along) > 100 and max(along) < 4.0 * r     # it keeps within a leg of the wall


def test_the_reference_world_steps_with_following_identically():
    p = small(world__size=12.0, world__robots=10, world__targets=40, world__distribution="uniform",
              world__uniform_margin=1.0, controller__homing_avoidance="follow", controller__capacity=2,
              world__obstacles=[{"box": [1.5, -2.5, 3.0, -1.0]},
                                {"segment": [-4.0, 1.5, -1.0, 3.5], "thickness": 0.3},
                                {"disc": [2.5, 2.5, 0.6]}])
    assert_engine_matches_reference(p, seed=6, steps=4000)


def test_without_obstacles_the_choice_changes_little_and_never_the_paper_default():
    """At the default the run is the run before the key; follow only acts on a homing robot's bump."""
    from sim_world.engine.simulation import Simulation
    base = small(world__robots=12)
    a = Simulation(base, seed=3).run()
    b = Simulation(base.replace(controller__homing_avoidance="straight"), seed=3).run()
    assert a.to_json() | {"wall_time": 0} == b.to_json() | {"wall_time": 0}


# ----------------------------------------------------------------- the core's rule, by hand
def core(mode="follow"):
    return load_params(overrides={"controller.homing_avoidance": mode}).core()


def homing_robot(x, y, heading, p):
    s, o, c = make_controller_state(1, p.queue), make_observation(1), make_command(1)
    s.mode[0] = HOMING
    o.x[0], o.y[0], o.heading[0], o.carried[0] = x, y, heading, 1
    return s, o, c


def test_a_bump_while_homing_starts_following_on_the_side_nearer_the_nest():
    """A robot at (5, 1) heading home meets a wall between it and the nest (outward normal 0 rad).

    The nest's bearing (-169 deg) is clockwise of the normal, so the tangent nearer it is -90 deg
    (-y): side -1, a slide to -(90 deg - FOLLOW_AWAY), a counter-clockwise rotation from the heading.
    """
    p = core()
    s, o, c = homing_robot(5.0, 1.0, math.atan2(-1.0, -5.0), p)
    o.bumped[0], o.bump_normal[0] = True, 0.0
    rng = np.random.default_rng(0)
    controller_step(s, o, c, p, rng)
    assert s.mode[0] == HOMING and s.follow_side[0] == -1
    assert s.follow_hit[0] == pytest.approx(math.hypot(5.0, 1.0))
    assert s.goal_heading[0] == pytest.approx(-(0.5 * math.pi - FOLLOW_AWAY))
    assert s.rotating[0] and c.linear[0] == 0.0 and c.angular[0] > 0.0
    assert rng.random() == np.random.default_rng(0).random()        # no draw


def test_straight_homing_avoids_a_bump_as_any_state():
    p = core("straight")
    s, o, c = homing_robot(5.0, 1.0, math.pi, p)
    o.bumped[0], o.bump_normal[0] = True, 0.0
    controller_step(s, o, c, p, np.random.default_rng(0))
    assert s.mode[0] == AVOIDING and s.follow_side[0] == 0


def test_following_leaves_when_closer_than_the_hit_with_the_nest_bearing_free():
    p = core()
    s, o, c = homing_robot(3.0, 0.0, 0.0, p)
    s.follow_side[0], s.follow_hit[0], s.follow_normal[0] = 1, 5.0, math.pi   # normal towards the nest
    controller_step(s, o, c, p, np.random.default_rng(0))
    assert s.follow_side[0] == 0 and s.mode[0] == HOMING and c.angular[0] != 0.0   # turning to the nest
    s, o, c = homing_robot(3.0, 0.0, 0.0, p)
    s.follow_side[0], s.follow_hit[0], s.follow_normal[0] = 1, 5.0, 0.0        # normal away from it
    controller_step(s, o, c, p, np.random.default_rng(0))
    assert s.follow_side[0] == 1
    s, o, c = homing_robot(3.0, 0.0, 0.0, p)
    s.follow_side[0], s.follow_hit[0], s.follow_normal[0] = 1, 2.0, math.pi    # free, not closer
    controller_step(s, o, c, p, np.random.default_rng(0))
    assert s.follow_side[0] == 1


def test_after_a_slide_each_probe_turns_towards_the_obstacle_and_gives_up_after_a_full_turn():
    p = core()
    s, o, c = homing_robot(5.0, 0.0, 0.5 * math.pi, p)
    s.follow_side[0], s.follow_hit[0], s.follow_normal[0] = 1, 5.0, 0.0
    s.leg_x[0], s.leg_y[0] = 5.0, -1.0                       # the leg's straight is done
    controller_step(s, o, c, p, np.random.default_rng(0))
    assert s.follow_leg[0] == 1 and s.goal_heading[0] == pytest.approx(0.75 * math.pi)
    s.follow_leg[0] = 9
    s.rotating[0] = False
    controller_step(s, o, c, p, np.random.default_rng(0))
    assert s.follow_side[0] == 0


def test_delivering_or_searching_ends_following():
    p = core()
    s, o, c = homing_robot(0.6, 0.0, math.pi, p)
    s.follow_side[0], s.follow_hit[0] = 1, 5.0
    controller_step(s, o, c, p, np.random.default_rng(0))
    assert c.deposit[0] and s.follow_side[0] == 0
    o.carried[0] = 0
    controller_step(s, o, c, p, np.random.default_rng(0))
    assert s.mode[0] == SEARCHING and s.follow_side[0] == 0
