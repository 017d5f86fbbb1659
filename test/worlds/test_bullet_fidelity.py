"""The pybullet world's physics settings measured against what they could break (issue 10).

The defaults (1/120 s sub-steps, 10 solver iterations, 1 mm contact-breaking distance, no
speculative contacts) cost half the time of :data:`sim_world.bullet.world.FINE_PHYSICS` (the
settings before: 1/240 s, 20 iterations, Bullet's contact distances).  Each test drives a
robot through one manoeuvre under both and asserts on the numbers: straight-line drift
over 5 m, rotation in place, the step and sector of a bumper press on a wall, another
robot and the nest, and the pick-up at a target.
"""
import math

import pytest

pytest.importorskip("pybullet")

from repatt_ros.core.frames import BUMPER_CENTER, BUMPER_LEFT, BUMPER_RIGHT  # noqa: E402
from repatt_ros.core.params import load_params  # noqa: E402
from repatt_ros.core.policy import HOMING, make_command, SEARCHING  # noqa: E402
from sim_world.bullet.world import BulletWorld, FINE_PHYSICS  # noqa: E402

SETTINGS = {"default": {}, "fine": FINE_PHYSICS}


def make_world(setting: str, size: float = 20.0) -> BulletWorld:
    params = load_params(overrides={"world.robots": 2, "world.targets": 4, "world.size": size})
    return BulletWorld(params, seed=3, **SETTINGS[setting])


def drive_5m(setting: str, yaw: float) -> tuple[float, float, float]:
    """Drive robot 0 straight at 0.605 m/s from rest until 5 m along ``yaw``.

    Returns (time s, lateral drift m, heading change rad).  The path passes 2 m beside
    the nest.
    """
    with make_world(setting) as w:
        w.place_robot(1, 8.0, 8.0, 0.0)
        x0 = -2.5 * math.cos(yaw) - 2.0 * math.sin(yaw)
        y0 = -2.5 * math.sin(yaw) + 2.0 * math.cos(yaw)
        w.place_robot(0, x0, y0, yaw)
        cmd = make_command(2)
        cmd.linear[0] = 0.605
        for _ in range(1000):
            w.step(cmd)
            x, y, h = w.robots[0].pose()
            if (x - x0) * math.cos(yaw) + (y - y0) * math.sin(yaw) >= 5.0:
                break
        across = -(x - x0) * math.sin(yaw) + (y - y0) * math.cos(yaw)
        return w.time, across, math.remainder(h - yaw, 2 * math.pi)


@pytest.mark.parametrize("yaw", [0.0, 0.3, math.pi / 4, 2.0, -1.2])
def test_straight_line_drift_over_5_m(yaw):
    t, across, turn = drive_5m("default", yaw)
    t_fine, across_fine, _ = drive_5m("fine", yaw)
    # 5 m at 0.605 m/s behind the 3 m/s^2 smoother: 8.26 s + 0.1 s of ramp
    assert t == pytest.approx(5.0 / 0.605 + 0.1, abs=0.05)
    assert t == pytest.approx(t_fine, abs=0.026)            # within one control step
    assert abs(across) < 0.01                                # measured <= 2.7 mm (fine: 3.7 mm)
    assert abs(across_fine) < 0.01
    assert abs(turn) < 0.005                                 # rad; measured <= 0.43 mrad


def rotate(setting: str, rate: float) -> tuple[float, float]:
    """Rotate robot 0 in place at ``rate`` rad/s for 1 s, then stand 0.5 s.

    Returns (heading turned, rad; distance moved, m).
    """
    with make_world(setting) as w:
        w.place_robot(1, 8.0, 8.0, 0.0)
        w.place_robot(0, -2.0, -1.0, 0.0)
        cmd = make_command(2)
        cmd.angular[0] = rate
        for _ in range(40):
            w.step(cmd)
        cmd.angular[0] = 0.0
        for _ in range(20):
            w.step(cmd)
        x, y, h = w.robots[0].pose()
        turned = math.remainder(h - rate, 2 * math.pi) + rate    # unwrapped near the command
        return turned, math.hypot(x + 2.0, y + 1.0)


@pytest.mark.parametrize("rate", [0.5, 1.57, -3.0])
def test_rotation_in_place_accuracy(rate):
    turned, moved = rotate("default", rate)
    turned_fine, _ = rotate("fine", rate)
    assert turned == pytest.approx(rate, rel=0.02)           # measured within 0.7 %
    assert turned == pytest.approx(turned_fine, rel=0.02)
    assert moved < 0.005                                     # m; measured <= 0.3 mm


def first_press(w: BulletWorld, cmd, steps: int = 200) -> tuple[int, tuple]:
    """(step, bumper codes) of robot 0's first press event; (-1, ()) when none came."""
    for k in range(steps):
        w.step(cmd)
        b = w.observe().bumpers[0]
        if b:
            return k, b
    return -1, ()


@pytest.mark.parametrize("yaw, expected", [(0.0, BUMPER_CENTER), (-math.pi / 4, BUMPER_LEFT),
                                           (math.pi / 4, BUMPER_RIGHT)])
def test_wall_press_at_the_same_step_and_sector(yaw, expected):
    presses = {}
    for setting in SETTINGS:
        with make_world(setting, size=10.0) as w:
            w.place_robot(1, -4.0, -4.0, 0.0)
            w.place_robot(0, 4.0, 0.0, yaw)                  # the wall's inner face at x = 5
            cmd = make_command(2)
            cmd.linear[0] = 0.605
            presses[setting] = first_press(w, cmd)
    assert presses["default"][1] == presses["fine"][1] == (expected,)
    assert abs(presses["default"][0] - presses["fine"][0]) <= 1, presses


def test_robot_press_at_the_same_step():
    presses = {}
    for setting in SETTINGS:
        with make_world(setting, size=10.0) as w:
            w.place_robot(0, -2.0, 2.0, 0.0)
            w.place_robot(1, -1.3, 2.0, 0.0)
            cmd = make_command(2)
            cmd.linear[0] = 0.3
            presses[setting] = first_press(w, cmd)
    assert presses["default"][1] == presses["fine"][1] == (BUMPER_CENTER,)
    assert presses["default"][0] >= 0
    assert abs(presses["default"][0] - presses["fine"][0]) <= 1, presses


@pytest.mark.parametrize("state, pressed", [(SEARCHING, True), (HOMING, False)])
def test_nest_press_unless_homing_and_the_deposit(state, pressed):
    out = {}
    for setting in SETTINGS:
        with make_world(setting, size=10.0) as w:
            w.place_robot(1, -4.0, -4.0, 0.0)
            w.place_robot(0, -1.5, 0.0, 0.0)                 # heading for the nest at the origin
            w.carried[0] = 1
            w.on_ground[0] = False
            w.holder[0] = 0
            cmd = make_command(2)
            cmd.linear[0] = 0.3
            cmd.state[0] = state
            cmd.deposit[0] = state == HOMING
            k, b = first_press(w, cmd, 200)
            out[setting] = (k, b, w.delivered)
    assert out["default"][1] == out["fine"][1]
    assert abs(out["default"][0] - out["fine"][0]) <= 1, out
    if pressed:
        assert out["default"][1] == (BUMPER_CENTER,)
        assert out["default"][2] == 0
    else:
        assert out["default"][0] == -1                       # touching the nest homing: no bump
        assert out["default"][2] == out["fine"][2] == 1      # and the load is delivered


def test_pickup_at_the_target_at_the_same_step():
    steps = {}
    for setting in SETTINGS:
        with make_world(setting, size=10.0) as w:
            w.place_robot(1, -4.0, -4.0, 0.0)
            w.target_xy[:] = [[2.0, 2.0], [4.0, -4.0], [-4.0, 4.0], [4.0, 4.0]]
            w.place_robot(0, 0.0, 2.0, 0.0)                  # 2 m short of target 0
            cmd = make_command(2)
            cmd.linear[0] = 0.3
            cmd.pickup[0] = True
            for k in range(400):
                w.step(cmd)
                if w.processing[0]:
                    break
            steps[setting] = k
            assert w.processed[0] == 0
            x, _, _ = w.robots[0].pose()
            # taken once the robot's disc reaches it: centre within radius + margin
            reach = w.p.radius + w.p.pickup_margin
            assert 2.0 - x == pytest.approx(reach, abs=0.3 * w.p.dt + 0.01)
    assert abs(steps["default"] - steps["fine"]) <= 1, steps


def creep(setting: str) -> float:
    """Speed (m/s) of a robot standing on zero commands, 1 to 3 s after braking from 0.605 m/s."""
    with make_world(setting) as w:
        w.place_robot(1, 8.0, 8.0, 0.0)
        w.place_robot(0, -3.0, 0.0, 0.3)
        cmd = make_command(2)
        cmd.linear[0] = 0.605
        for _ in range(80):
            w.step(cmd)
        cmd.linear[0] = 0.0
        for _ in range(40):
            w.step(cmd)
        x0, y0, _ = w.robots[0].pose()
        for _ in range(80):
            w.step(cmd)
        x, y, _ = w.robots[0].pose()
        return math.hypot(x - x0, y - y0) / (80 * w.p.dt)


def test_a_stopped_robot_stands():
    # the wheels' velocity motors hold it, up to the solver's residual: measured 0.42 mm/s
    # (the fine settings 0.07 mm/s); either is a drift of millimetres over a processing stop
    assert creep("default") < 1e-3
    assert creep("fine") < 1e-3
