"""Sensor values checked at a node boundary, before they reach the core (no ROS import).

A value that fails its check is dropped and counted (:class:`DropCounts`), never handed
to :class:`repatt_ros.core.robot_controller.RobotController`, which keeps the last valid
one.  The checks are a few float comparisons per message:

* a microphone intensity (linear units) must be finite and >= 0 (:func:`mic_ok`);
* an odometry pose (x, y m; orientation quaternion z, w in ``odom``) must be finite
  (:func:`pose_ok`);
* a bumper event must carry a known Kobuki code: bumper LEFT=0 CENTER=1 RIGHT=2, state
  RELEASED=0 PRESSED=1 (:func:`bumper_ok`).

The controller node, ``repatt-replay check`` (through :func:`repatt_ros.ros.wire.protocol.feed`),
the Kobuki bridge and the microphone driver use these same functions.
"""
from __future__ import annotations

import math

from repatt_ros.core.frames import BUMPER_BEARING, PRESSED, RELEASED

_isfinite = math.isfinite
_STATES = (RELEASED, PRESSED)


def mic_ok(value: float) -> bool:
    """Tell whether an intensity is finite and >= 0 (NaN, inf and negative values are refused)."""
    return _isfinite(value) and value >= 0.0


def pose_ok(x: float, y: float, qz: float, qw: float) -> bool:
    """Tell whether the position (m) and the planar orientation quaternion are all finite."""
    return _isfinite(x) and _isfinite(y) and _isfinite(qz) and _isfinite(qw)


def bumper_ok(bumper: int, state: int) -> bool:
    """Tell whether a Kobuki BumperEvent has a known bumper (0, 1, 2) and state (0, 1)."""
    return bumper in BUMPER_BEARING and state in _STATES


class DropCounts:
    """Dropped input messages per topic (``counts``: topic -> number) and their ``total``."""

    def __init__(self, topics=()):
        self.counts = dict.fromkeys(topics, 0)
        self.total = 0

    def drop(self, topic: str) -> None:
        """Count one dropped message of ``topic``."""
        self.counts[topic] = self.counts.get(topic, 0) + 1
        self.total += 1

    def as_dict(self) -> dict:
        """``{topic: count}`` (a copy)."""
        return dict(self.counts)
