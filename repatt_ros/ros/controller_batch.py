"""Lockstep controller nodes of one process stepping their cores in one call (no rclpy here).

The composed modes of ``repatt-swarm`` (the controllers in the world's process, or
``controller_group`` processes) hold N :class:`repatt_ros.ros.controller_node.ControllerNode`
in one process.  Stepped one by one, each runs the core with N = 1, and the call costs
more than the robot's step (~55 us: passing the state, observation, command and random
generator into compiled code).  :class:`LockstepBatch` instead lets each node take its
inputs and prepare its observation as before, and once every node of the batch has
its step's inputs, runs :class:`repatt_ros.core.robot_controller.ControllerBatch` (the
same core function over arrays of N robots, robot i drawing from its own generator),
then has every node publish its decision, in the batch's order.  The decisions are
bit for bit those of N separate steps (test/core/test_controller_batch.py,
test/ros/test_lockstep_batch.py); only the order in which the robots' messages go out
within a step changes, which the world's barrier does not look at.

A node whose core is restarted (a parameter change) leaves the batch and steps alone
from then on; nodes of different core parameters step in batches of their own.
"""
from __future__ import annotations

import time

from repatt_ros.core.robot_controller import ControllerBatch


class LockstepBatch:
    """The lockstep nodes ``nodes`` (ControllerNode) of one process, stepped together.

    Each node's :attr:`batch` is set to this object; the node calls :meth:`takes` and
    :meth:`ready` from its step (see ``ControllerNode._step``).
    """

    def __init__(self, nodes):
        self.nodes = [n for n in nodes if n.lockstep]
        self.batches: list[tuple[ControllerBatch, list]] = []
        self._of: dict[int, int] = {}            # id(node) -> index into batches
        self._pending: dict[int, dict] = {}      # batch index -> {id(node): (node, odom)}
        self.steps = 0                           # batch steps run
        self._build(self.nodes)
        for n in self.nodes:
            n.batch = self

    def _build(self, nodes) -> None:
        """Batches of the nodes ``nodes`` by equal core parameters, in the nodes' order."""
        groups: list[list] = []
        for n in nodes:
            for g in groups:
                if g[0].robot.core == n.robot.core:
                    g.append(n)
                    break
            else:
                groups.append([n])
        self.batches = [(ControllerBatch([n.robot for n in g]), g) for g in groups]
        self._of = {id(n): k for k, (_, g) in enumerate(self.batches) for n in g}
        self._pending = {k: {} for k in range(len(self.batches))}

    def takes(self, node) -> bool:
        """Return True when ``node`` steps in a batch; False: it steps alone (not batched, or reset)."""
        k = self._of.get(id(node))
        if k is None:
            return False
        if self.batches[k][0].holds(node.robot):
            return True
        self._leave(node)
        return False

    def _leave(self, node) -> None:
        """Take ``node`` (its controller restarted) out; the others keep their state and pending steps."""
        pending = {i: v for p in self._pending.values() for i, v in p.items() if i != id(node)}
        self.nodes = [n for n in self.nodes if n is not node]
        self._build(self.nodes)
        for i, v in pending.items():
            self._pending[self._of[i]][i] = v
        self._step_complete()

    def ready(self, node, odom, pose) -> None:
        """``node`` has prepared its step at ``pose`` (x, y, heading) on ``odom`` (CDR bytes).

        Steps its batch once every node of it has.
        """
        k = self._of[id(node)]
        pending = self._pending[k]
        if id(node) in pending:
            raise RuntimeError(f"lockstep batch: {node.get_namespace()} stepped twice before "
                               "the rest of its batch had their inputs")
        pending[id(node)] = (node, odom, pose)
        self._step_complete()

    def _step_complete(self) -> None:
        """Run every batch whose nodes are all prepared; each node then publishes, in order.

        A node whose controller was restarted while it waited steps alone, at the pose it had.
        """
        for k, (batch, members) in enumerate(self.batches):
            pending = self._pending[k]
            if len(pending) < len(members):
                continue
            self._pending[k] = {}
            t0 = time.perf_counter()
            decisions = batch.step()
            members[-1].timing["controllers"] += time.perf_counter() - t0
            self.steps += 1
            for n, d in zip(members, decisions):
                _, odom, pose = pending[id(n)]
                n.finish_step(n.robot.step(*pose) if d is None else d, odom)
