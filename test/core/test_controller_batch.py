"""N controllers stepped by one call of the core decide exactly what N separate steps decide."""
import numpy as np
import pytest

from repatt_ros.core.params import load_params
from repatt_ros.core.robot_controller import ControllerBatch, RobotController
from repatt_ros.core.streams import rng_at, robot_streams

N = 9


def _feed(robot, k, i, rng_inputs):
    """Feed robot ``i`` at step ``k``: signals that rise and fall, bumps, targets and loads."""
    u = rng_inputs.random(6)
    robot.set_mic(float(3.0 * u[0] * (1 + np.sin(0.02 * k + i))), float(u[1] * (k % 300 < 150)))
    if u[2] < 0.02:
        robot.bumper_event(int(u[3] * 3), 1)
    robot.set_targets([(0.3 + u[4], 0.2 - 0.4 * u[5])] if (k // 200 + i) % 4 == 1 else [])
    robot.set_carried(5 * int((k // 400 + i) % 3 == 2))     # a full load: homing
    robot.set_processing(False)


def _poses(k):
    return [(0.01 * k * np.cos(i), 0.01 * k * np.sin(i) + 0.1 * i, 0.003 * k + i) for i in range(N)]


def test_one_call_for_n_robots_decides_bit_for_bit_as_n_calls():
    p = load_params(overrides={"controller.variant": "rep_att"})
    alone = [RobotController(p, seed=7, robot_id=i) for i in range(N)]
    batched = [RobotController(p, seed=7, robot_id=i) for i in range(N)]
    batch = ControllerBatch(batched)
    fa, fb = np.random.default_rng(1), np.random.default_rng(1)   # the same inputs to both
    states = set()
    for k in range(4000):
        poses = _poses(k)
        expect = []
        for i, r in enumerate(alone):
            _feed(r, k, i, fa)
            expect.append(r.step(*poses[i]))
        for i, r in enumerate(batched):
            _feed(r, k, i, fb)
            r.prepare(*poses[i])
        got = batch.step()
        assert got == expect, f"step {k}"
        states |= {d.state for d in got}
    assert states == {"searching", "acquiring", "homing", "avoiding"}   # every branch ran
    assert [r.steps for r in batched] == [4000] * N
    # each robot drew from its own generator, which advanced as the lone robot's did
    assert [r.rng.random() for r in batched] == [r.rng.random() for r in alone]
    # the controllers' own views show the batch's rows
    assert batched[3].cmd.linear[0] == batch.cmd.linear[3]
    assert batched[3].decision() == expect[3]


def test_a_reset_controller_leaves_the_batch_and_the_others_go_on():
    p = load_params()
    robots = [RobotController(p, seed=1, robot_id=i) for i in range(3)]
    batch = ControllerBatch(robots)
    assert all(batch.holds(r) for r in robots)
    robots[1].reset()
    assert not batch.holds(robots[1]) and batch.holds(robots[0])
    for r in robots:
        r.prepare(0.0, 0.0, 0.0)
    out = batch.step()
    assert out[1] is None and out[0] is not None
    assert robots[1].steps == 0 and robots[0].steps == 1
    assert not batch.holds(RobotController(p))


def test_a_batch_needs_one_core():
    a = RobotController(load_params(), robot_id=0)
    b = RobotController(load_params(overrides={"controller.variant": "random_walk"}), robot_id=1)
    with pytest.raises(ValueError, match="robot 1's core parameters differ"):
        ControllerBatch([a, b])
    with pytest.raises(ValueError):
        ControllerBatch([])


def test_rng_at_gives_the_generator_or_robot_i_s():
    g = np.random.default_rng(0)
    assert rng_at(g, 5) is g
    gens = [np.random.default_rng(i) for i in range(3)]
    streams = robot_streams(gens)
    assert rng_at(streams, 2) is gens[2]
    with pytest.raises(ValueError):
        robot_streams([])
