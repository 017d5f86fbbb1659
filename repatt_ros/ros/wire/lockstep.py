"""Count barriers of the lockstep protocol (no rclpy: plain queues and counters).

* :class:`CommandBarrier` -- the world's: per robot and topic a FIFO queue of messages;
  step k may run once every robot has one message queued on every topic (the four
  :data:`repatt_ros.ros.wire.topics.OUTPUTS` of a controller), whatever order they came in.
* :class:`InputCounter` -- a controller's: counts messages per topic since its last step;
  it steps once every topic (the seven :data:`repatt_ros.ros.wire.topics.INPUTS`) has at
  least one.
* :class:`LockstepTimeout` and :func:`describe_laggards` -- reporting a barrier not met.
"""
from __future__ import annotations

from collections import deque
from typing import Iterable


class LockstepTimeout(RuntimeError):
    """The lockstep barrier was not met within ``step_timeout`` (with ``fail_on_timeout``)."""


class CommandBarrier:
    """Per-robot, per-topic message queues; :attr:`ready` once each holds a message."""

    def __init__(self, n_robots: int, topics: Iterable[str]):
        self.topics = tuple(topics)
        self.boxes = [{t: deque() for t in self.topics} for _ in range(n_robots)]
        self._filled = [0] * n_robots   # per robot: topics with a queued message
        self._ready = 0                 # robots with a message queued on every topic

    @property
    def ready(self) -> bool:
        """Every robot has a message queued on every topic."""
        return self._ready == len(self.boxes)

    def put(self, i: int, topic: str, msg) -> bool:
        """Queue robot ``i``'s ``msg`` of ``topic``; True when this made the barrier ready."""
        box = self.boxes[i][topic]
        box.append(msg)
        if len(box) == 1:                 # one more topic of robot i has its message
            self._filled[i] += 1
            if self._filled[i] == len(self.topics):
                self._ready += 1
                return self._ready == len(self.boxes)
        return False

    def pop(self) -> list[dict]:
        """Return the oldest message of every robot and topic.

        [{topic: msg}, ...] per robot (call only when :attr:`ready`).
        """
        out = [{t: box[t].popleft() for t in self.topics} for box in self.boxes]
        self._filled = [sum(1 for t in self.topics if box[t]) for box in self.boxes]
        self._ready = sum(1 for f in self._filled if f == len(self.topics))
        return out

    def missing(self) -> dict[int, list[str]]:
        """Robot -> topics without a queued message (the laggards of the current step)."""
        out = {}
        for i, box in enumerate(self.boxes):
            miss = [t for t in self.topics if not box[t]]
            if miss:
                out[i] = miss
        return out


class InputCounter:
    """Messages per topic since the last step of one controller."""

    def __init__(self, topics: Iterable[str]):
        self.topics = tuple(topics)
        self.pending = dict.fromkeys(self.topics, 0)
        self._missing = len(self.topics)    # topics without a message since the last step

    def arrived(self, topic: str) -> list[str] | None:
        """Count one message of ``topic``.

        When every topic has one since the last step, reset and return the topics that got more than one
        (usually []); else None.
        """
        pending = self.pending
        k = pending[topic]
        pending[topic] = k + 1
        if k:                      # a second one: it cannot complete the step
            return None
        self._missing -= 1
        if self._missing:
            return None
        extra = [t for t, n in pending.items() if n > 1]
        self.pending = dict.fromkeys(self.topics, 0)
        self._missing = len(self.topics)
        return extra


def describe_laggards(waiting: dict[int, list[str]]) -> str:
    """``{robot: topics}`` (robot -1: the recorder) as ``robot_1: cmd_vel, state; ...``."""
    return "; ".join(f"{'robot_%d' % i if i >= 0 else 'recorder'}: {', '.join(ts)}"
                     for i, ts in sorted(waiting.items()))
