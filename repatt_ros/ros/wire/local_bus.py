"""In-process delivery of messages between nodes composed in one process (no rclpy).

rclpy has no intra-process communication: two nodes in one process still hand every
message to DDS, which serialises nothing here (the nodes send CDR bytes) but costs ~40 us
per message in the executor and the DDS take, ~27 of the ~40 ms of a 36-robot lockstep step.
:class:`LocalBus` does what rclcpp's intra-process manager does for composed nodes: a
message published on a topic with a subscriber in this process goes straight to that
subscriber's callback.  The nodes keep their ROS publishers, and publish on DDS too
whenever a subscriber outside the process listens (``ros2 topic echo``, a viewer), so
the topics stay visible; see :meth:`repatt_ros.ros.world_node.WorldNode.attach_local`.
A message goes by the bus as the value its receiver would decode from its CDR bytes
(:mod:`repatt_ros.ros.wire.bus_values`), as rclcpp hands a composed node the message itself;
the bytes are built only for a recorder in the process (its tap) and outside listeners.

Delivery order: :meth:`LocalBus.publish` only queues (one FIFO queue); :meth:`LocalBus.pump`,
called by the publisher when it is done (the world node after an observation), delivers
until the queue is empty, and a callback that publishes queues its messages behind the
ones waiting (no recursion).  So a lockstep run delivers in a fixed order and gives the
same result as over DDS (test/ros/test_local_bus.py).
"""
from __future__ import annotations

from collections import defaultdict, deque
import math
import time
from typing import Callable

#: s of wall time between two looks at who listens from outside (:class:`OutsideListeners`)
OUTSIDE_REFRESH_S = 0.5


class LocalBus:
    """Topic -> callbacks of this process, and the queue of deliveries not made yet."""

    def __init__(self):
        self._subs: dict[str, list[Callable]] = defaultdict(list)
        self._queue: deque = deque()
        self._pumping = False
        self.delivered = 0               # messages handed to callbacks so far

    def subscribe(self, topic: str, callback: Callable[[bytes], None]) -> None:
        """Call ``callback(raw)`` with every message published on ``topic`` (an absolute name)."""
        self._subs[topic].append(callback)

    def has_subscriber(self, topic: str) -> bool:
        return bool(self._subs.get(topic))

    def publish(self, topic: str, raw: bytes) -> None:
        """Queue ``raw`` for every subscriber of ``topic`` (delivered by the next :meth:`pump`)."""
        for callback in self._subs.get(topic, ()):
            self._queue.append((callback, raw))

    def pump(self) -> None:
        """Deliver queued messages in order until none is left (a no-op while delivering)."""
        if self._pumping:
            return
        self._pumping = True
        queue = self._queue
        try:
            while queue:
                callback, raw = queue.popleft()
                self.delivered += 1
                callback(raw)
        finally:
            self._pumping = False


class OutsideListeners:
    """Which of a node's publishers a subscriber outside the process listens to, looked up now and then.

    ``pubs``: {key: rclpy Publisher}.  :meth:`listened` returns the keys whose publisher
    has a subscriber, as rclpy counted them at most :data:`OUTSIDE_REFRESH_S` s of wall
    time ago.  A node that sends by the bus publishes on DDS too only for those: asking
    rclpy per message (~2 us, 400 times a step) cost more than the message.  A viewer that
    subscribes mid-run (``ros2 topic echo``) gets the messages from the next look on,
    which DDS discovery outlasts anyway.  Nothing the lockstep run consumes depends on it.
    """

    def __init__(self, pubs: dict, refresh_s: float = OUTSIDE_REFRESH_S):
        self.pubs = pubs
        self.refresh_s = float(refresh_s)
        self._at = -math.inf
        self._keys: frozenset = frozenset()

    def listened(self) -> frozenset:
        now = time.monotonic()
        if now - self._at >= self.refresh_s:
            self._at = now
            self._keys = frozenset(k for k, p in self.pubs.items() if p.get_subscription_count())
        return self._keys
