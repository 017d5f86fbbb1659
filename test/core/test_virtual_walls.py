"""Virtual walls from odometry (SPEC exp 5): normals, RobotController and controller_node."""
import math

import numpy as np
import pytest

from repatt_ros.core.params import load_params
from repatt_ros.core.robot_controller import RobotController
from repatt_ros.core.virtual_walls import VirtualWalls, walls_from_settings

PI = math.pi
R = 0.177
ARENA = VirtualWalls(0.0, 0.0, 5.0, 3.0, R)       # touch lines x = +-2.323, y = +-1.323


@pytest.mark.parametrize("x, y, normal", [
    (2.33, 0.0, PI), (3.0, 0.5, PI),                       # east: touching, and beyond
    (-2.33, 0.2, 0.0), (-2.9, -1.0, 0.0),                  # west
    (0.0, 1.33, -PI / 2), (1.5, 2.0, -PI / 2),             # north
    (-1.0, -1.33, PI / 2), (2.0, -1.9, PI / 2),            # south
    (2.4, 1.4, -3 * PI / 4), (-2.4, 1.4, -PI / 4),         # corners: NE, NW
    (-2.4, -1.4, PI / 4), (2.4, -1.4, 3 * PI / 4),         # SW, SE
])
def test_normal_points_back_into_the_arena(x, y, normal):
    assert ARENA.normal(x, y) == pytest.approx(normal, abs=1e-12)
    assert not ARENA.inside(x, y)


@pytest.mark.parametrize("x, y", [(0.0, 0.0), (2.32, 0.0), (-2.32, 1.32), (0.0, -1.32), (2.0, 1.0)])
def test_no_contact_inside(x, y):
    assert ARENA.normal(x, y) is None and ARENA.inside(x, y)
    assert all(ARENA.bump(x, y, h) is None for h in np.linspace(-PI, PI, 17))


def test_off_centre_arena():
    w = VirtualWalls(1.0, -2.0, 2.0, 1.0, 0.1)              # x in [0, 2], y in [-2.5, -1.5]
    assert w.normal(1.95, -2.0) == PI and w.normal(0.05, -2.0) == 0.0
    assert w.normal(1.0, -1.55) == -PI / 2 and w.normal(1.0, -2.45) == PI / 2
    assert w.normal(1.0, -2.0) is None and w.normal(1.85, -1.65) is None


def test_bump_only_when_heading_into_the_wall():
    assert ARENA.bump(2.4, 0.0, 0.0) == PI                  # driving east into the east wall
    assert ARENA.bump(2.4, 0.0, 1.2) == PI                  # at an angle, still into it
    assert ARENA.bump(2.4, 0.0, PI) is None                 # heading back in
    assert ARENA.bump(2.4, 0.0, PI / 2) is None             # along the wall
    assert ARENA.bump(0.0, -1.4, -PI / 2) == PI / 2         # south wall
    assert ARENA.bump(2.4, 1.4, PI / 4) == pytest.approx(-3 * PI / 4)   # into the NE corner
    assert ARENA.bump(2.4, 1.4, 0.0) == PI                  # into the east wall only
    assert ARENA.bump(2.4, 1.4, PI / 2 + 0.1) == -PI / 2    # into the north wall only
    assert ARENA.bump(2.4, 1.4, -PI / 2) is None            # leaving both


def test_sizes_must_exceed_the_robot_diameter():
    with pytest.raises(ValueError, match="size_x = 0.3 m must be > 2 \\* robot radius = 0.354"):
        VirtualWalls(0.0, 0.0, 0.3, 3.0, R)
    settings = {"virtual_walls": False, "virtual_walls_center_x": 0.0, "virtual_walls_center_y": 0.0,
                "virtual_walls_size_x": 5.0, "virtual_walls_size_y": 0.354}
    with pytest.raises(ValueError, match="^virtual_walls_size_y: 0.354 is out of range"):
        walls_from_settings(settings, R)                    # checked even while off
    settings["virtual_walls_size_y"] = 3.0
    assert walls_from_settings(settings, R) is None
    assert walls_from_settings({**settings, "virtual_walls": True}, R) == ARENA
    with pytest.raises(ValueError, match="^virtual_walls_center_x: nan"):
        walls_from_settings({**settings, "virtual_walls_center_x": float("nan")}, R)


def drive(robot, x, y, th, steps, dt):
    """Unicycle kinematics of the robot's own commands; rows (x, y, th, state, linear)."""
    rows = []
    for _ in range(steps):
        d = robot.step(x, y, th)
        rows.append((x, y, th, d.state, d.linear))
        th += d.angular * dt
        x += d.linear * dt * math.cos(th)
        y += d.linear * dt * math.sin(th)
    return rows


def test_controller_turns_away_at_the_virtual_wall_and_heads_back_in():
    p = load_params(overrides={"controller.p_base": 0.0, "robot.speed": 0.1,
                               "world.nest_radius": 0.0})
    dt, v = p.core().dt, 0.1
    robot = RobotController(p, seed=3, virtual_walls=ARENA)
    rows = drive(robot, 2.0, 0.0, 0.0, 600, dt)             # straight east, no random turns
    first = next(k for k, r in enumerate(rows) if r[3] == "avoiding")
    assert all(r[3] == "searching" for r in rows[:first])
    x_bump = rows[first][0]
    assert 2.5 - R <= x_bump < 2.5 - R + v * dt + 1e-9     # on the step the disc reaches the wall
    assert first == math.ceil((2.5 - R - 2.0) / (v * dt) - 1e-9)
    assert rows[first][4] == 0.0 and robot.wall_bumps >= 1
    # it rotates in place, then leaves along the escape heading, within 90 deg of the normal (pi)
    leave = next(k for k in range(first, len(rows)) if rows[k][4] > 0)
    assert all(r[0] == x_bump for r in rows[first:leave + 1])
    assert math.cos(rows[leave][2] - PI) >= math.cos(PI / 2 + p.core().heading_tolerance)
    assert robot.wall_bumps == 1                             # the turn itself pressed nothing
    back = next(k for k in range(leave, len(rows)) if rows[k][0] < 2.5 - R - 0.01)
    assert rows[back][3] in ("avoiding", "searching") and max(r[0] for r in rows) == x_bump


def test_controller_stays_in_the_arena():
    p = load_params(overrides={"robot.speed": 0.605, "world.nest_radius": 0.0})
    dt, v = p.core().dt, 0.605
    robot = RobotController(p, seed=5, virtual_walls=ARENA)
    xy = np.array([r[:2] for r in drive(robot, 0.0, 0.0, 0.0, 8000, dt)])   # 200 s
    over = max(np.abs(xy[:, 0]).max() - (2.5 - R), np.abs(xy[:, 1]).max() - (1.5 - R))
    assert 0.0 <= over <= v * dt + 1e-9                      # at most one step past the touch line
    assert robot.wall_bumps >= 10
    assert xy[:, 0].min() < -1.5 and xy[:, 0].max() > 1.5 and np.ptp(xy[:, 1]) > 2.0


def test_without_walls_nothing_changes():
    p = load_params(overrides={"controller.p_base": 0.0})
    a = RobotController(p, seed=1)
    b = RobotController(p, seed=1, virtual_walls=None)
    for k in range(50):   # a pose far beyond where a wall would be: still searching, straight on
        da, db = a.step(3.0 + 0.01 * k, 0.0, 0.0), b.step(3.0 + 0.01 * k, 0.0, 0.0)
        assert da == db and da.state == "searching" and da.linear > 0
    assert a.wall_bumps == 0
