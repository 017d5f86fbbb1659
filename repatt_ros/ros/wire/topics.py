"""The ROS 2 names of a Rep-Att swarm, once: topics, message types, namespaces, frames, QoS.

The codec of these messages is :mod:`repatt_ros.ros.wire.protocol`; every module imports the
names from here.

Per-robot topics are relative to the robot's namespace ``/robot_<i>/``
(:func:`robot_namespace`).  Frames follow REP-105: ``odom`` (:data:`ODOM_FRAME`:
world-fixed, the controller's frame; a controller's nest is at its ``nest_x``, ``nest_y``
parameters) and ``base_link`` (:data:`BASE_FRAME`: the robot, x forward, y left), each
behind the robot's frame prefix (:func:`frame_ids`): a swarm robot's frames are
``robot_<i>/odom`` and ``robot_<i>/base_link`` (:func:`robot_frame_prefix`), a single real
robot keeps the driver's ``odom`` and ``base_link`` (prefix "").  In simulation every
``robot_<i>/odom`` coincides with the fixed frame ``world`` (:data:`WORLD_FRAME`, nest at
the origin), the frame of the markers.  Units: metres, seconds, radians.  "in" and "out"
are seen from the controller.

============== ========================== ==== ==========================================
topic          type                       dir  content
============== ========================== ==== ==========================================
mic/repulsion  std_msgs/Float32           in   instantaneous repulsion intensity, one per step
mic/attraction std_msgs/Float32           in   instantaneous attraction intensity, one per step
bumper         std_msgs/UInt8MultiArray   in   Kobuki BumperEvent layout: data = [bumper, state],
                                               bumper LEFT=0 CENTER=1 RIGHT=2, state RELEASED=0 PRESSED=1
targets        geometry_msgs/PoseArray    in   visible targets within V_r, in ``base_link``
carried        std_msgs/Int32             in   targets in the robot's load
processing     std_msgs/Bool              in   a target is being processed (off the ground, not carried)
odom           nav_msgs/Odometry          in   pose in ``odom``, twist in ``base_link``; the step trigger
cmd_vel        geometry_msgs/Twist        out  linear.x (m/s), angular.z (rad/s)
speaker        std_msgs/UInt8MultiArray   out  data = [repulsion on, attraction on]
state          std_msgs/String            out  searching | acquiring | homing | avoiding
requests       std_msgs/UInt8MultiArray   out  data = [pickup, finish_pickup, deposit] (0/1 each)
============== ========================== ==== ==========================================

World topics (absolute): ``/clock`` (rosgraph_msgs/Clock, sim time), ``/world/delivered``
(std_msgs/Int32, targets delivered so far) and ``/world/markers``
(visualization_msgs/MarkerArray in ``world``); ``/world/arena_markers``
(:data:`ARENA_MARKERS_TOPIC`, the static markers: arena, nest, sources) is published once,
transient-local (:func:`latched_qos`), so a viewer that connects late still gets it.
Every node publishes its status on ``/diagnostics`` (:mod:`repatt_ros.ros.diagnostics`).

Lockstep: a lockstep controller steps once it has one message of each of the seven
:data:`INPUTS` (the world publishes them in that order, ``odom`` last) and answers
with one message on each of the four :data:`OUTPUTS`; the world steps once it has
those four from every robot.

The ROS message classes are imported on first use (:data:`classes`, :data:`TYPES`):
importing this module loads no ROS package.
"""
from __future__ import annotations

import re

from repatt_ros.common.messages import message_class

# ---------------------------------------------------------------------------- names
MIC_REPULSION = "mic/repulsion"
MIC_ATTRACTION = "mic/attraction"
BUMPER = "bumper"
TARGETS = "targets"
CARRIED = "carried"
PROCESSING = "processing"
ODOM = "odom"
CMD_VEL = "cmd_vel"
SPEAKER = "speaker"
STATE = "state"
REQUESTS = "requests"

CLOCK_TOPIC = "/clock"
DELIVERED_TOPIC = "/world/delivered"
MARKERS_TOPIC = "/world/markers"
#: the static markers (arena, nest, sources), published once, transient-local
ARENA_MARKERS_TOPIC = "/world/arena_markers"
#: diagnostic_msgs/DiagnosticArray, one status per node (REP-107's topic)
DIAGNOSTICS_TOPIC = "/diagnostics"

#: frame of a robot's poses and of the robot itself (behind its frame prefix, :func:`frame_ids`)
ODOM_FRAME = "odom"
BASE_FRAME = "base_link"
#: the fixed frame of the markers; in simulation every robot's odom coincides with it
WORLD_FRAME = "world"
#: history depth of the transient-local publishers (one MarkerArray holds every static marker)
LATCHED_DEPTH = 1
#: history depth (keep-last, messages) of the nodes' publishers and subscriptions
QOS_DEPTH = 10

#: a controller's per-step inputs, in the order the world publishes them (odom last, the
#: step trigger): the set a lockstep controller counts before it steps
INPUTS = (MIC_REPULSION, MIC_ATTRACTION, BUMPER, TARGETS, CARRIED, PROCESSING, ODOM)
LOCKSTEP_INPUTS = INPUTS
#: a controller's decisions, one message each per step: the set a lockstep world counts
OUTPUTS = (CMD_VEL, SPEAKER, STATE, REQUESTS)

#: ``pkg/msg/Name`` of every per-robot topic (:data:`TYPES`: the classes)
TYPE_NAMES = {MIC_REPULSION: "std_msgs/msg/Float32", MIC_ATTRACTION: "std_msgs/msg/Float32",
              BUMPER: "std_msgs/msg/UInt8MultiArray", TARGETS: "geometry_msgs/msg/PoseArray",
              CARRIED: "std_msgs/msg/Int32", PROCESSING: "std_msgs/msg/Bool",
              ODOM: "nav_msgs/msg/Odometry", CMD_VEL: "geometry_msgs/msg/Twist",
              SPEAKER: "std_msgs/msg/UInt8MultiArray", STATE: "std_msgs/msg/String",
              REQUESTS: "std_msgs/msg/UInt8MultiArray"}
#: ``pkg/msg/Name`` of every world topic (:data:`WORLD_TYPES`: the classes)
WORLD_TYPE_NAMES = {CLOCK_TOPIC: "rosgraph_msgs/msg/Clock", DELIVERED_TOPIC: "std_msgs/msg/Int32",
                    MARKERS_TOPIC: "visualization_msgs/msg/MarkerArray"}
_MESSAGE_NAMES = ("builtin_interfaces/msg/Time", "geometry_msgs/msg/Pose",
                  *TYPE_NAMES.values(), *WORLD_TYPE_NAMES.values())


class _Messages:
    """The message classes used here, as attributes (``classes.Float32`` ...), imported on first use."""

    def __getattr__(self, name: str):
        for full in _MESSAGE_NAMES:
            setattr(self, full.split("/")[-1], message_class(full))
        return object.__getattribute__(self, name)


#: the message classes (``classes.Odometry`` ...), imported on first attribute access
classes = _Messages()


def message_types() -> dict:
    """Topic -> message class of every per-robot topic and world topic (imports them)."""
    return {t: getattr(classes, n.rsplit("/", 1)[1])
            for t, n in {**TYPE_NAMES, **WORLD_TYPE_NAMES}.items()}


def __getattr__(name: str):
    """``TYPES`` (topic -> class of every per-robot topic), ``INPUT_TYPES``.

    ``OUTPUT_TYPES`` (in :data:`INPUTS` / :data:`OUTPUTS` order) and ``WORLD_TYPES`` (world topic -> class):
    module attributes built on first use (they import the ROS message packages).
    """
    if name not in ("TYPES", "WORLD_TYPES", "INPUT_TYPES", "OUTPUT_TYPES"):
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    every = message_types()
    lazy = {"TYPES": {t: every[t] for t in TYPE_NAMES},
            "WORLD_TYPES": {t: every[t] for t in WORLD_TYPE_NAMES},
            "INPUT_TYPES": tuple(every[t] for t in INPUTS),
            "OUTPUT_TYPES": tuple(every[t] for t in OUTPUTS)}
    globals().update(lazy)
    return lazy[name]


_ROBOT_TOPIC = re.compile(r"^/robot_(\d+)/(.+)$")


def robot_namespace(i: int) -> str:
    """``/robot_<i>``."""
    return f"/robot_{i}"


def robot_topic(i: int, topic: str) -> str:
    """Return the absolute name of robot ``i``'s ``topic`` (one of :data:`TYPES`)."""
    return f"/robot_{i}/{topic}"


def split_robot_topic(name: str) -> tuple[int, str] | None:
    """``/robot_<i>/<topic>`` -> (i, topic); None for any other name."""
    m = _ROBOT_TOPIC.match(name)
    return (int(m.group(1)), m.group(2)) if m else None


def robot_frame_prefix(i: int) -> str:
    """``robot_<i>/``: the frame prefix of swarm robot ``i``."""
    return f"robot_{i}/"


def frame_ids(prefix: str = "") -> tuple[str, str]:
    """(odom frame, base frame) behind ``prefix`` ("" = the driver's ``odom``, ``base_link``)."""
    return prefix + ODOM_FRAME, prefix + BASE_FRAME


def latched_qos():
    """Return the rclpy QoSProfile of the static markers.

    Reliable, transient-local, depth :data:`LATCHED_DEPTH`: a late subscriber asking for
    transient-local gets the last one.
    """
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # lazy: rclpy (see the module doc)
    return QoSProfile(depth=LATCHED_DEPTH, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                      reliability=ReliabilityPolicy.RELIABLE)


def record_topics(n_robots: int) -> list[tuple[str, type]]:
    """(name, type) of every topic of a swarm of ``n_robots``.

    The world topics, then per robot its inputs and outputs, then the static markers
    (:data:`ARENA_MARKERS_TOPIC`, see :data:`LATCHED_TOPICS`) and ``/diagnostics``: what
    ``repatt-swarm --record`` logs.
    """
    every = message_types()
    out = [(t, every[t]) for t in WORLD_TYPE_NAMES]
    for i in range(n_robots):
        out += [(robot_topic(i, t), every[t]) for t in INPUTS + OUTPUTS]
    from diagnostic_msgs.msg import DiagnosticArray  # lazy: ROS message package (see the module doc)
    out += [(ARENA_MARKERS_TOPIC, every[MARKERS_TOPIC]), (DIAGNOSTICS_TOPIC, DiagnosticArray)]
    return out


#: recorded topics published transient-local (a recorder subscribes so, to get them late)
LATCHED_TOPICS = frozenset({ARENA_MARKERS_TOPIC})
