"""ROS 2 interfaces of a Rep-Att robot: topic names, message types and encodings.

Topics are relative to the robot's namespace ``/robot_<i>/``.  Frames follow
REP-105: ``odom`` (world-fixed, the controller's frame; the nest at the
``nest_x``, ``nest_y`` parameters of the controller) and ``base_link`` (the robot:
x forward, y left).  Units: metres, seconds, radians.

============ ========================== ==== ===========================================
topic        type                        dir  content
============ ========================== ==== ===========================================
mic/repulsion  std_msgs/Float32         in   instantaneous repulsion intensity, one per step
mic/attraction std_msgs/Float32         in   instantaneous attraction intensity, one per step
bumper       std_msgs/UInt8MultiArray   in   Kobuki BumperEvent layout: data = [bumper, state],
                                             bumper LEFT=0 CENTER=1 RIGHT=2, state RELEASED=0 PRESSED=1
odom         nav_msgs/Odometry          in   pose in ``odom``; each message is one control step
targets      geometry_msgs/PoseArray    in   visible targets within V_r, in ``base_link``
carried      std_msgs/Int32             in   targets in the robot's load
processing   std_msgs/Bool              in   a target is being processed (off the ground, not carried)
cmd_vel      geometry_msgs/Twist        out  linear.x (m/s), angular.z (rad/s)
speaker      std_msgs/UInt8MultiArray   out  data = [repulsion on, attraction on]
state        std_msgs/String            out  searching | acquiring | homing | avoiding
requests     std_msgs/UInt8MultiArray   out  data = [pickup, finish_pickup, deposit] (0/1 each)
============ ========================== ==== ===========================================

A pressed bumper becomes a bump whose obstacle lies at the bumper's bearing in
``base_link`` (:data:`BUMPER_BEARING`); the outward normal is that bearing plus pi.
"""
from __future__ import annotations

import math

MIC_REPULSION = "mic/repulsion"
MIC_ATTRACTION = "mic/attraction"
BUMPER = "bumper"
ODOM = "odom"
TARGETS = "targets"
CARRIED = "carried"
PROCESSING = "processing"
CMD_VEL = "cmd_vel"
SPEAKER = "speaker"
STATE = "state"
REQUESTS = "requests"

BUMPER_LEFT, BUMPER_CENTER, BUMPER_RIGHT = 0, 1, 2
RELEASED, PRESSED = 0, 1
#: bearing (rad, base_link, counter-clockwise from forward) of what each bumper touches
BUMPER_BEARING = {BUMPER_LEFT: math.pi / 4, BUMPER_CENTER: 0.0, BUMPER_RIGHT: -math.pi / 4}


def robot_namespace(i: int) -> str:
    return f"/robot_{i}"


def yaw_from_quaternion(qz: float, qw: float) -> float:
    """Heading (rad) of a planar orientation quaternion (x = y = 0)."""
    return 2.0 * math.atan2(qz, qw)


def quaternion_from_yaw(yaw: float) -> tuple[float, float]:
    """(qz, qw) of a planar rotation by ``yaw`` radians."""
    return math.sin(0.5 * yaw), math.cos(0.5 * yaw)


def bump_normal(bumper: int, heading: float) -> float:
    """Outward normal (rad, odom frame) of the obstacle that pressed ``bumper``."""
    return heading + BUMPER_BEARING[bumper] + math.pi


def to_odom(x: float, y: float, heading: float, bx: float, by: float) -> tuple[float, float]:
    """A point (bx, by) in base_link expressed in odom, for a robot at (x, y, heading)."""
    c, s = math.cos(heading), math.sin(heading)
    return x + c * bx - s * by, y + s * bx + c * by
