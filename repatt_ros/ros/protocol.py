"""The ROS 2 protocol of a Rep-Att robot: topic names, message types and encodings.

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

from repatt_ros.core.frames import (  # noqa: F401 - the bumper codes travel in messages
    BUMPER_BEARING, BUMPER_CENTER, BUMPER_LEFT, BUMPER_RIGHT, PRESSED, RELEASED, bump_normal,
    quaternion_from_yaw, to_odom, yaw_from_quaternion)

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


def robot_namespace(i: int) -> str:
    return f"/robot_{i}"


