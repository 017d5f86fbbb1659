"""Frames of a Rep-Att robot and the conversions between them (no ROS import).

Frames follow REP-105: ``odom`` (world-fixed, the controller's frame; the nest at the
``nest_x``, ``nest_y`` parameters of the controller) and ``base_link`` (the robot:
x forward, y left).  Units: metres, radians (counter-clockwise).

A pressed bumper becomes a bump whose obstacle lies at the bumper's bearing in
``base_link`` (:data:`BUMPER_BEARING`); the outward normal is that bearing plus pi.
Bumper codes follow the Kobuki BumperEvent: LEFT=0 CENTER=1 RIGHT=2, RELEASED=0 PRESSED=1.
"""
from __future__ import annotations

import math

BUMPER_LEFT, BUMPER_CENTER, BUMPER_RIGHT = 0, 1, 2
RELEASED, PRESSED = 0, 1
#: bearing (rad, base_link, counter-clockwise from forward) of what each bumper touches
BUMPER_BEARING = {BUMPER_LEFT: math.pi / 4, BUMPER_CENTER: 0.0, BUMPER_RIGHT: -math.pi / 4}


def yaw_from_quaternion(qz: float, qw: float) -> float:
    """Heading (rad) of a planar orientation quaternion (x = y = 0)."""
    return 2.0 * math.atan2(qz, qw)


def quaternion_from_yaw(yaw: float) -> tuple[float, float]:
    """(qz, qw) of a planar rotation by ``yaw`` radians."""
    return math.sin(0.5 * yaw), math.cos(0.5 * yaw)


def base_twist(yaw: float, velocity: tuple[float, float, float]) -> tuple[float, float, float]:
    """Rotate a velocity ``(vx, vy m/s, yaw rate rad/s)`` of the world (odom) frame into base_link.

    Returns (forward m/s, left m/s, yaw rate rad/s) of a robot heading ``yaw`` rad: the twist of its
    odometry.  The one place this rotation is written (both odometry encodings use it).
    """
    vx, vy, wz = velocity
    c, s = math.cos(yaw), math.sin(yaw)
    return c * vx + s * vy, -s * vx + c * vy, float(wz)


def bump_normal(bumper: int, heading: float) -> float:
    """Outward normal (rad, odom frame) of the obstacle that pressed ``bumper``."""
    return heading + BUMPER_BEARING[bumper] + math.pi


def to_odom(x: float, y: float, heading: float, bx: float, by: float) -> tuple[float, float]:
    """Return a point (bx, by) in base_link expressed in odom, for a robot at (x, y, heading)."""
    c, s = math.cos(heading), math.sin(heading)
    return x + c * bx - s * by, y + s * bx + c * by
