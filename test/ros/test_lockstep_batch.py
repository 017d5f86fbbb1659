"""The composed controllers' batch: it steps once all its nodes have their inputs, in order.

Plain objects stand in for the nodes (no rclpy): :class:`LockstepBatch` only uses their
``lockstep``, ``robot``, ``timing`` and ``finish_step``.
"""
import pytest

from repatt_ros.core.params import load_params
from repatt_ros.core.robot_controller import RobotController
from repatt_ros.ros.controller_batch import LockstepBatch


class FakeNode:
    def __init__(self, i, params, finished):
        self.lockstep = True
        self.robot = RobotController(params, seed=3, robot_id=i)
        self.timing = {"controllers": 0.0}
        self.i, self.finished = i, finished

    def get_namespace(self):
        return f"/robot_{self.i}"

    def finish_step(self, d, odom):
        self.finished.append((self.i, odom, d))

    def step(self, batch, pose, odom):          # what ControllerNode._step does
        self.robot.set_mic(0.5 + 0.1 * self.i, 0.2)
        if batch.takes(self):
            self.robot.prepare(*pose)
            batch.ready(self, odom, pose)
        else:
            self.finish_step(self.robot.step(*pose), odom)


def test_the_batch_steps_when_the_last_node_is_ready_and_publishes_in_order():
    p = load_params()
    finished, lone = [], []
    nodes = [FakeNode(i, p, finished) for i in range(4)]
    alone = [FakeNode(i, p, lone) for i in range(4)]
    batch = LockstepBatch(nodes)
    assert all(n.batch is batch for n in nodes)
    for k in range(50):
        pose = (0.01 * k, 0.0, 0.02 * k)
        for n in (nodes[2], nodes[0], nodes[3]):       # inputs in any order
            n.step(batch, pose, f"odom{k}")
        assert len(finished) == 4 * k                  # robot 1 has not got its inputs yet
        nodes[1].step(batch, pose, f"odom{k}")
        assert [(i, o) for i, o, _ in finished[-4:]] == [(i, f"odom{k}") for i in range(4)]
        for n in alone:
            n.step(LockstepBatch([]), pose, f"odom{k}")
    assert [d for _, _, d in finished] == [d for _, _, d in lone]   # the same decisions
    assert batch.steps == 50 and nodes[3].timing["controllers"] > 0


def test_a_node_ready_twice_in_a_step_is_an_error():
    finished = []
    nodes = [FakeNode(i, load_params(), finished) for i in range(2)]
    batch = LockstepBatch(nodes)
    nodes[0].step(batch, (0.0, 0.0, 0.0), "a")
    with pytest.raises(RuntimeError, match="/robot_0 stepped twice"):
        nodes[0].step(batch, (0.0, 0.0, 0.0), "b")


def test_a_restarted_controller_steps_alone_and_the_rest_stay_batched():
    p = load_params()
    finished = []
    nodes = [FakeNode(i, p, finished) for i in range(3)]
    batch = LockstepBatch(nodes)
    nodes[0].step(batch, (0.0, 0.0, 0.0), "s0")
    nodes[1].robot.reset()               # a parameter change restarted its core, mid-step
    nodes[1].step(batch, (0.0, 0.0, 0.0), "s0")
    assert [i for i, _, _ in finished] == [1]          # alone, at once
    nodes[2].step(batch, (0.0, 0.0, 0.0), "s0")
    assert sorted(i for i, _, _ in finished) == [0, 1, 2]
    assert [n.robot.steps for n in nodes] == [1, 1, 1]
    assert [len(g) for _, g in batch.batches] == [2]
    finished.clear()
    nodes[1].step(batch, (0.1, 0.0, 0.0), "s1")          # no longer waited for
    assert [i for i, _, _ in finished] == [1]


def test_a_node_reset_while_its_batch_waits_still_steps_once():
    p = load_params()
    finished = []
    nodes = [FakeNode(i, p, finished) for i in range(2)]
    batch = LockstepBatch(nodes)
    nodes[0].step(batch, (0.0, 0.0, 0.0), "s0")
    nodes[0].robot.reset()                               # after it was prepared
    nodes[1].step(batch, (0.0, 0.0, 0.0), "s0")
    assert sorted(i for i, _, _ in finished) == [0, 1]
    assert [n.robot.steps for n in nodes] == [1, 1]


def test_nodes_of_different_cores_step_in_batches_of_their_own():
    finished = []
    a = [FakeNode(i, load_params(), finished) for i in range(2)]
    b = [FakeNode(i + 2, load_params(overrides={"controller.variant": "random_walk"}), finished)
         for i in range(2)]
    batch = LockstepBatch([a[0], b[0], a[1], b[1]])
    assert [[n.i for n in g] for _, g in batch.batches] == [[0, 1], [2, 3]]
    a[0].step(batch, (0.0, 0.0, 0.0), "s")
    a[1].step(batch, (0.0, 0.0, 0.0), "s")
    assert [i for i, _, _ in finished] == [0, 1]
