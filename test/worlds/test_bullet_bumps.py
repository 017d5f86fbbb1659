"""What counts as a bump in the pybullet world: a bumper down while the robot drives forward.

As in the fast engine, where only a refused forward move is a bump: a robot rotating in
place against a wall, or standing while another robot pushes it, gets no press event (on
the Kobuki hardware its side bumper would go down as it turns); a bumper still in contact
when the robot drives on goes down then.  The counts are those of robot 0's press
events (:meth:`BulletWorld.observe`'s ``bumpers``) step by step.
"""
import math

import pytest

pytest.importorskip("pybullet")

from repatt_ros.core.frames import BUMPER_CENTER, BUMPER_RIGHT  # noqa: E402
from repatt_ros.core.params import load_params  # noqa: E402
from repatt_ros.core.policy import make_command  # noqa: E402
from sim_world.bullet.world import BulletWorld  # noqa: E402


def make_world() -> BulletWorld:
    params = load_params(overrides={"world.robots": 2, "world.targets": 4, "world.size": 10.0})
    return BulletWorld(params, seed=3)


def run(w: BulletWorld, cmd, steps: int) -> list[tuple[int, tuple]]:
    """(step, codes) of robot 0's press events over ``steps`` steps of ``cmd``."""
    out = []
    for k in range(steps):
        w.step(cmd)
        b = w.observe().bumpers[0]
        if b:
            out.append((k, b))
    return out


def test_rotating_in_place_against_a_wall_is_no_bump_and_driving_on_is_one():
    with make_world() as w:
        w.place_robot(1, -4.0, -4.0, 0.0)
        w.place_robot(0, 4.0, 0.0, 0.0)                      # facing the wall x = 5
        cmd = make_command(2)
        cmd.linear[0] = 0.605
        first = run(w, cmd, 200)
        assert first and first[0][1] == (BUMPER_CENTER,)
        cmd.linear[0], cmd.angular[0] = 0.0, 1.57             # turn left in place, touching
        # 0.75 s, ~55 degrees: the contact passes from the centre to the right bumper's
        # sector (at ~32 degrees), a press event on the hardware; none here
        assert run(w, cmd, 30) == []
        x, y, yaw = w.robots[0].pose()
        assert 0.8 < yaw < 1.2 and x > 5.0 - 0.2              # still at the wall, turned
        cmd.linear[0], cmd.angular[0] = 0.3, 0.0              # drive on, diagonally into it
        again = run(w, cmd, 40)
        assert again and again[0][0] <= 2 and again[0][1] == (BUMPER_RIGHT,)


def test_a_robot_pushed_while_standing_is_not_bumped_the_pusher_is():
    with make_world() as w:
        w.place_robot(0, -1.3, 2.0, math.pi / 2)              # standing, side on to robot 1
        w.place_robot(1, -2.0, 2.0, 0.0)                      # drives into robot 0
        cmd = make_command(2)
        cmd.linear[1] = 0.3
        pushed, pusher = [], []
        for _ in range(120):
            w.step(cmd)
            b = w.observe().bumpers
            pushed += list(b[0])
            pusher += list(b[1])
        assert pusher == [BUMPER_CENTER]                      # one press, held while pushing
        assert pushed == []


def test_driving_off_along_a_wall_is_no_bump():
    """The right bumper reaches 100 degrees round: a wall at 95 degrees is touched, not driven into."""
    with make_world() as w:
        w.place_robot(1, -4.0, -4.0, 0.0)
        w.place_robot(0, 4.0, 0.0, 0.0)
        cmd = make_command(2)
        cmd.linear[0] = 0.605
        assert run(w, cmd, 200)
        cmd.linear[0], cmd.angular[0] = 0.0, 1.0
        for _ in range(200):                                  # turn left until ~95 degrees
            run(w, cmd, 1)
            if w.robots[0].pose()[2] >= math.radians(94.0):
                break
        x, _, yaw = w.robots[0].pose()
        assert math.radians(94.0) <= yaw <= math.radians(99.0) and x > 5.0 - 0.2
        cmd.linear[0], cmd.angular[0] = 0.3, 0.0
        assert run(w, cmd, 40) == []
