"""world.obstacles in the pybullet world (issue 31 items 2, 4).

Static bodies of the shapes (a box, a thick segment with round ends, a disc); driving
into one presses the bumper on the side of the contact, as on a real Kobuki; a robot
homing behind a wall reaches the nest with ``controller.homing_avoidance: follow`` (the
controller the ROS node runs, fed the bumper events as the node reads them) and not with
the paper's straight homing.
"""
import math

import numpy as np
import pytest

pytest.importorskip("pybullet")

from test_bullet_world import fill_policy_observation  # noqa: E402

from repatt_ros.core.frames import BUMPER_CENTER, BUMPER_LEFT, BUMPER_RIGHT  # noqa: E402
from repatt_ros.core.params import load_params  # noqa: E402
from repatt_ros.core.policy import controller_step, make_command, make_controller_state  # noqa: E402
from repatt_ros.core.policy import make_observation  # noqa: E402
from sim_world.bullet.world import BulletWorld  # noqa: E402

SHAPES = [{"box": [2.0, -1.0, 3.0, 1.0]}, {"segment": [-3.0, -1.0, -3.0, 1.0], "thickness": 0.2},
          {"disc": [0.0, 3.0, 0.5]}]


@pytest.fixture(scope="module")
def world():
    over = {"world.robots": 1, "world.targets": 0, "world.size": 10.0, "world.obstacles": SHAPES,
            "world.start_mode": "pose", "world.start_x": 0.0, "world.start_y": -3.0}
    with BulletWorld(load_params(overrides=over)) as w:
        yield w


def test_every_shape_is_a_static_body_of_its_extent(world):
    c = world.client
    assert len(world.obstacle_ids) == 3
    lo, hi = c.getAABB(world.obstacle_ids[0])
    assert lo[:2] == pytest.approx((2.0, -1.0), abs=0.05) and hi[:2] == pytest.approx((3.0, 1.0), abs=0.05)
    hit = c.rayTest((-4.0, 1.05, 0.15), (-2.0, 1.05, 0.15))[0]          # the segment's round end
    assert hit[0] == world.obstacle_ids[1]
    assert hit[3][0] == pytest.approx(-3.0 - math.sqrt(0.01 - 0.0025), abs=1e-3)
    hit = c.rayTest((0.0, 1.0, 0.15), (0.0, 3.0, 0.15))[0]
    assert hit[0] == world.obstacle_ids[2] and hit[3][1] == pytest.approx(2.5, abs=1e-3)
    assert all(c.getBodyInfo(b) and c.getDynamicsInfo(b, -1)[0] == 0.0 for b in world.obstacle_ids)


@pytest.mark.parametrize("start, yaw, expected", [
    ((1.3, 0.0), 0.0, BUMPER_CENTER),                    # straight at the box's face
    ((1.3, 0.3), -math.pi / 4, BUMPER_LEFT),             # the face on its left front
    ((1.3, -0.3), math.pi / 4, BUMPER_RIGHT),            # on its right front
    ((-2.2, 0.0), math.pi, BUMPER_CENTER),               # the segment
    ((0.0, 1.8), 0.5 * math.pi, BUMPER_CENTER),          # the disc
])
def test_driving_into_an_obstacle_presses_the_bumper_of_its_side(world, start, yaw, expected):
    world.place_robot(0, *start, yaw)
    cmd = make_command(1)
    cmd.linear[0] = 0.605
    seen = []
    for _ in range(80):
        world.step(cmd)
        seen.append(world.observe().bumpers[0])
    first = next((b for b in seen if b), None)
    assert first == (expected,)
    x, y, _ = world.robots[0].pose()
    gap = min(abs(x - 2.0) if abs(y) < 1 else 9, abs(x + 3.0) - 0.1 if abs(y) < 1 else 9,
              math.hypot(x, y - 3.0) - 0.5)
    assert gap > world.robots[0].body_radius - 0.02          # solid: it stays outside


def home_behind_a_wall(mode, seconds=150.0):
    """One robot behind a wall (x = 4, |y| <= 3) picks its target at (7, 0) and homes; return the world."""
    p = load_params(overrides={
        "world.robots": 1, "world.targets": 1, "world.distribution": "one_cluster",
        "world.cluster_distance": 7.0, "world.cluster_radius": 0.01, "world.start_mode": "pose",
        "world.start_x": 7.5, "world.start_y": 0.0, "world.start_heading_deg": 180.0,
        "controller.capacity": 1, "controller.variant": "random_walk",
        "world.obstacles": [{"segment": [4.0, -3.0, 4.0, 3.0], "thickness": 0.2}],
        "controller.homing_avoidance": mode})
    with BulletWorld(p, seed=0) as w:
        c = w.p
        s, o, cmd = make_controller_state(1, c.queue), make_observation(1), make_command(1)
        rng = np.random.default_rng(1)
        w.bumps = 0
        for _ in range(int(seconds / c.dt)):
            ob = w.observe()
            w.bumps += bool(ob.bumpers[0])
            fill_policy_observation(ob, o)
            controller_step(s, o, cmd, c, rng)
            w.step(cmd)
            if w.delivered:
                break
    return w


def test_a_robot_homing_behind_a_wall_reaches_the_nest_by_following_it():
    w = home_behind_a_wall("follow")
    assert w.delivered == 1 and w.time < 90.0 and w.bumps >= 2


def test_straight_homing_stays_behind_the_wall():
    w = home_behind_a_wall("straight")
    assert w.delivered == 0 and w.bumps >= 10
