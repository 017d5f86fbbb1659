"""``/diagnostics``: one diagnostic_msgs/DiagnosticStatus per node, about once a second.

Each node of the package owns one :class:`NodeDiagnostics` and calls
:meth:`NodeDiagnostics.publish` when :class:`Every` says a period has passed, on a time
base the node chooses: sim time in lockstep (the stamp of the step's odometry, or the
world's steps x dt), so what is published and when is deterministic; the node's clock
otherwise (a 1 Hz timer).  A status (``name``: the node's fully qualified name,
``hardware_id``: its robot, e.g. ``robot_3``) carries these ``values`` (KeyValue strings):

================== =========================================================================
key                value
================== =========================================================================
steps              control steps (controller) or world steps so far
step_rate_hz       steps per second of the node's time base over the last period
wall_step_rate_hz  steps per second of wall time over the last period
dropped_total      input messages dropped by the checks (:mod:`repatt_ros.ros.wire.input_checks`)
dropped/<topic>    the same per input topic (``dropped/mic/repulsion`` ...)
laggards           world node: the robots the lockstep barrier waits for, with their topics
                   (``robot_1: cmd_vel, state``), "" when none
================== =========================================================================

``level`` is OK, or WARN when messages were dropped during the period or robots lag;
``message`` says which.  :class:`DiagnosticsCollector` keeps the latest status of every
node (``repatt-swarm``'s summary takes ``dropped_inputs`` from it).  The statuses are
built by the rclpy-free :func:`status_values`; publishing costs one message per second.
"""
from __future__ import annotations

import time

from repatt_ros.ros.wire.topics import DIAGNOSTICS_TOPIC, QOS_DEPTH

#: diagnostic_msgs/DiagnosticStatus levels
OK, WARN, ERROR = 0, 1, 2
#: period of the statuses, s (of the node's time base)
PERIOD_S = 1.0
_NS = 1_000_000_000


class Every:
    """Due once per ``period`` s of a time base given in ns (the first time at ``period``)."""

    def __init__(self, period: float = PERIOD_S):
        self.period_ns = int(round(period * _NS))
        self.next_ns = self.period_ns

    def due(self, t_ns: int) -> bool:
        """Tell (once) whether ``t_ns`` reached the next multiple of the period."""
        if t_ns < self.next_ns:
            return False
        self.next_ns = (t_ns // self.period_ns + 1) * self.period_ns
        return True


def status_values(steps: int, rate: float, wall_rate: float, dropped: dict,
                  laggards: str = "") -> list[tuple[str, str]]:
    """Return the (key, value) pairs of a status (the module's table); ``dropped``: {topic: n}."""
    out = [("steps", str(int(steps))), ("step_rate_hz", f"{rate:.6g}"),
           ("wall_step_rate_hz", f"{wall_rate:.6g}"),
           ("dropped_total", str(int(sum(dropped.values()))))]
    out += [(f"dropped/{t}", str(int(n))) for t, n in dropped.items()]
    if laggards is not None:
        out.append(("laggards", laggards))
    return out


def values_of(status) -> dict[str, str]:
    """{key: value} of a DiagnosticStatus (or its rclpy-free decoded form)."""
    return {kv.key: kv.value for kv in status.values}


def dropped_of(status) -> dict[str, int]:
    """{topic: dropped messages} of a status published by :class:`NodeDiagnostics`."""
    return {k[len("dropped/"):]: int(v) for k, v in values_of(status).items()
            if k.startswith("dropped/")}


class NodeDiagnostics:
    """The ``/diagnostics`` publisher of one node.

    ``hardware_id``: e.g. its robot; ``laggards``: its statuses carry the key; ``t0_s``: the
    start of its time base, 0.0 for sim time, from which the first status's rates count
    (None: the node's clock now).
    """

    def __init__(self, node, hardware_id: str = "", laggards: bool = False,
                 t0_s: float | None = None):
        from diagnostic_msgs.msg import DiagnosticArray  # lazy: ROS message package; status_values: ROS-free
        self.node = node
        self.name = node.get_fully_qualified_name()
        self.hardware_id = hardware_id
        self.with_laggards = laggards
        self.pub = node.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, QOS_DEPTH)
        self.published = 0
        t0 = node.get_clock().now().nanoseconds * 1e-9 if t0_s is None else t0_s
        self._last = (t0, time.monotonic(), 0, 0)   # (time s, wall s, steps, dropped) at the last status

    def publish(self, t_s: float, steps: int, dropped: dict, laggards: str = "", stamp=None):
        """Publish the status at ``t_s`` s of the node's time base; return the message.

        ``stamp``: its builtin_interfaces/Time (default: the node's clock now).
        """
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue  # lazy: ROS messages
        wall = time.monotonic()
        total = int(sum(dropped.values()))
        t0, w0, s0, d0 = self._last
        rate = (steps - s0) / (t_s - t0) if t_s > t0 else 0.0
        wall_rate = (steps - s0) / (wall - w0) if wall > w0 else 0.0
        new_drops = total - d0
        self._last = (t_s, wall, steps, total)
        notes = []
        if new_drops:
            notes.append(f"{new_drops} input message(s) dropped (non-finite or out of range)")
        if laggards:
            notes.append(f"waiting for {laggards}")
        status = DiagnosticStatus(level=bytes([WARN if notes else OK]), name=self.name,
                                  message="; ".join(notes) or "ok", hardware_id=self.hardware_id)
        status.values = [KeyValue(key=k, value=v) for k, v in status_values(
            steps, rate, wall_rate, dropped, laggards if self.with_laggards else None)]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = stamp if stamp is not None else self.node.get_clock().now().to_msg()
        self.pub.publish(msg)
        self.published += 1
        return msg


class DiagnosticsCollector:
    """The latest status of every node on ``/diagnostics``.

    :attr:`latest`: status name -> the last DiagnosticStatus of that node.
    """

    def __init__(self, node):
        from diagnostic_msgs.msg import DiagnosticArray  # lazy: ROS message package
        self.latest: dict = {}
        self.sub = node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, self._on,
                                            QOS_DEPTH)

    def _on(self, msg) -> None:
        for status in msg.status:
            self.latest[status.name] = status

    def dropped_by_robot(self) -> dict[str, int]:
        """Return {hardware_id: dropped input messages} from each robot's latest status.

        Every status with a hardware_id counts (the robots' controllers).
        """
        out: dict[str, int] = {}
        for status in self.latest.values():
            if status.hardware_id:
                total = int(values_of(status).get("dropped_total", 0))
                out[status.hardware_id] = out.get(status.hardware_id, 0) + total
        return out
