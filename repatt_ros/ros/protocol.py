"""The ROS 2 protocol of a Rep-Att swarm, once: topic names, message types and the codec.

Every node, the controller group and ``repatt-replay`` take their topic names and
encode / decode their messages here, so a topic or an encoding is changed in one place.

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

Input checks: :func:`feed` and :func:`decode_valid_pose` drop a non-finite or negative
microphone intensity, a non-finite pose and an unknown bumper code
(:mod:`repatt_ros.ros.input_checks`); the core keeps its last valid value.

Lockstep: a lockstep controller steps once it has one message of each of the seven
:data:`INPUTS` (the world publishes them in that order, ``odom`` last) and answers
with one message on each of the four :data:`OUTPUTS`; the world steps once it has
those four from every robot.  A lockstep world publishes exactly one ``bumper``
message per robot and step (:func:`bumper_events`).

The codec: ``encode_*`` build (or fill a reused) message from plain values,
``decode_*`` give the plain values back; :func:`feed` hands a decoded input message to a
:class:`repatt_ros.core.robot_controller.RobotController` (what the controller node and
``repatt-replay check`` both do), :func:`decode_commands` turns the four outputs of a
robot into its row of the world's :class:`repatt_ros.core.policy.Command`.

The ROS message classes are imported on first use (:data:`classes`, :data:`TYPES`): decoding
needs none (it reads fields, so it works on the rclpy-free objects ``repatt-replay``
decodes a log into), and importing this module loads no ROS package.

The bumper codes and frame conversions of :mod:`repatt_ros.core.frames` travel in the
messages and are re-exported here for the ROS layer (the core and the worlds import
them from :mod:`repatt_ros.core.frames`).
"""
from __future__ import annotations

import re
from typing import Iterable, TYPE_CHECKING

from repatt_ros.core.frames import (  # noqa: F401 - the bumper codes travel in messages
    base_twist, bump_normal, BUMPER_BEARING, BUMPER_CENTER, BUMPER_LEFT, BUMPER_RIGHT, PRESSED,
    quaternion_from_yaw,
    RELEASED, to_odom, yaw_from_quaternion)
from repatt_ros.core.policy import STATE_NAMES
from repatt_ros.ros import cdr
from repatt_ros.ros.input_checks import bumper_ok, mic_ok, pose_ok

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

if TYPE_CHECKING:   # the annotations only
    from builtin_interfaces.msg import Time  # noqa: I300 (the block stays by the names it annotates)
    from geometry_msgs.msg import PoseArray, Twist
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Bool, Float32, Int32, String, UInt8MultiArray


_STATE_INDEX = {name: k for k, name in enumerate(STATE_NAMES)}


class _Messages:
    """The message classes used here, as attributes (``classes.Float32`` ...), imported on first use."""

    def __getattr__(self, name: str):
        from repatt_ros.common.messages import message_class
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
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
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
    from diagnostic_msgs.msg import DiagnosticArray
    out += [(ARENA_MARKERS_TOPIC, every[MARKERS_TOPIC]), (DIAGNOSTICS_TOPIC, DiagnosticArray)]
    return out


#: recorded topics published transient-local (a recorder subscribes so, to get them late)
LATCHED_TOPICS = frozenset({ARENA_MARKERS_TOPIC})


# ---------------------------------------------------------------------------- time
def stamp(seconds: float) -> Time:
    """builtin_interfaces/Time of ``seconds`` of sim time (rounded to the nanosecond)."""
    return stamp_ns(int(round(seconds * 1e9)))


def stamp_ns(ns: int) -> Time:
    """builtin_interfaces/Time of ``ns`` nanoseconds."""
    return classes.Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def encode_clock(time: Time) -> Clock:  # noqa: D103
    return classes.Clock(clock=time)


# ---------------------------------------------------------------------------- inputs
def encode_mic(intensity: float) -> Float32:
    """One microphone reading (linear intensity units) of one signal type."""
    return classes.Float32(data=float(intensity))


def decode_mic(msg: Float32) -> float:
    return msg.data


def bumper_events(pressed: tuple, lockstep: bool) -> list[tuple[int, int]]:
    """Return the (bumper, state) events to publish for the bumper codes ``pressed`` during a step.

    Lockstep: exactly one per step, ``(pressed[-1], PRESSED)`` (the highest code, ``pressed``
    being sorted: the one a per-bumper stream would leave the controller with) or
    ``(CENTER, RELEASED)`` when none was; free-running: one ``PRESSED`` event per code.
    """
    if lockstep:
        return [(pressed[-1], PRESSED)] if pressed else [(BUMPER_CENTER, RELEASED)]
    return [(b, PRESSED) for b in pressed]


def encode_bumper(bumper: int, state: int) -> UInt8MultiArray:
    """Return a Kobuki BumperEvent as ``data = [bumper, state]``."""
    return classes.UInt8MultiArray(data=[int(bumper), int(state)])


def decode_bumper(msg: UInt8MultiArray) -> tuple[int, int] | None:
    """(bumper, state), or None for a message of fewer than two values."""
    return _bumper_values(msg.data)


def encode_targets(points, time: Time, frame: str = BASE_FRAME) -> PoseArray:
    """Encode the visible targets as poses with identity orientation, stamped ``time``.

    ``points``: an iterable of (x, y) m in the robot's base frame ``frame``.
    """
    msg = classes.PoseArray()
    msg.header.stamp, msg.header.frame_id = time, frame
    for bx, by in points:
        pose = classes.Pose()
        pose.position.x, pose.position.y = float(bx), float(by)
        pose.orientation.w = 1.0
        msg.poses.append(pose)
    return msg


def decode_targets(msg: PoseArray) -> list[tuple[float, float]]:
    """[(x, y), ...] m in ``base_link``."""
    return [(p.position.x, p.position.y) for p in msg.poses]


def encode_carried(carried: int) -> Int32:
    return classes.Int32(data=int(carried))


def decode_carried(msg: Int32) -> int:
    return msg.data


def encode_processing(processing: bool) -> Bool:
    return classes.Bool(data=bool(processing))


def decode_processing(msg: Bool) -> bool:
    return msg.data


def new_odometry(prefix: str = "") -> Odometry:
    """Return an Odometry with the frames set, to fill and reuse.

    Frames: ``<prefix>odom``, child ``<prefix>base_link``.
    """
    msg = classes.Odometry()
    msg.header.frame_id, msg.child_frame_id = frame_ids(prefix)
    return msg


def encode_odometry(x: float, y: float, yaw: float, velocity: tuple[float, float, float],
                    time: Time, msg: Odometry | None = None) -> Odometry:
    """Encode a pose and a velocity as an Odometry whose twist is in ``base_link`` (forward, left).

    Pose: x, y m, yaw rad in ``odom``; ``velocity``: vx, vy m/s in ``odom``, yaw rate rad/s.
    Fills ``msg`` (from :func:`new_odometry`; building one costs ~45 us in rclpy) or a new one.
    """
    msg = new_odometry() if msg is None else msg
    msg.header.stamp = time
    p = msg.pose.pose
    p.position.x, p.position.y = float(x), float(y)
    p.orientation.z, p.orientation.w = quaternion_from_yaw(yaw)
    tw = msg.twist.twist                             # base_link: forward, left
    tw.linear.x, tw.linear.y, tw.angular.z = base_twist(yaw, velocity)
    return msg


def decode_pose(msg: Odometry) -> tuple[float, float, float]:
    """(x m, y m, heading rad) in ``odom`` of an Odometry (a planar orientation)."""
    p = msg.pose.pose
    return p.position.x, p.position.y, yaw_from_quaternion(p.orientation.z, p.orientation.w)


def decode_valid_pose(msg: Odometry) -> tuple[float, float, float] | None:
    """:func:`decode_pose`, or None for a non-finite pose (dropped: the core keeps its last)."""
    p = msg.pose.pose
    return valid_pose(p.position.x, p.position.y, p.orientation.z, p.orientation.w)


def observation_cdr(obs, i: int, stamp_ns: int, velocity: tuple[float, float, float],
                    odom: cdr.OdometryTemplate, lockstep: bool = True) -> list[tuple[str, bytes]]:
    """Robot ``i``'s messages of one observation as CDR bytes: [(topic, bytes), ...].

    In :data:`INPUTS` order (odom last; :func:`bumper_events` decides the number of bumper
    messages).  ``obs``: a :class:`sim_world.bullet.world.BulletObservation` (x, y, yaw [n] in
    the world frame = robot i's odom; intensity [n, 2]; bumpers; targets [k_i, 2] in
    base_link; carried; processing); ``velocity``: robot i's (vx, vy m/s world frame, yaw rate
    rad/s).  The one observation encoding of the CDR wire form (the bus's values:
    :func:`repatt_ros.ros.bus_values.observation_values`).

    ``stamp_ns``: sim time (ns); ``odom``: robot i's :class:`repatt_ros.ros.cdr.OdometryTemplate`
    (its frames; the targets go out in its child frame, ``base_link``).
    """
    x, y, yaw = float(obs.x[i]), float(obs.y[i]), float(obs.yaw[i])
    qz, qw = quaternion_from_yaw(yaw)
    out = [(MIC_REPULSION, cdr.float32(obs.intensity[i, 0])),
           (MIC_ATTRACTION, cdr.float32(obs.intensity[i, 1]))]
    out += [(BUMPER, cdr.uint8_array((side, state)))
            for side, state in bumper_events(obs.bumpers[i], lockstep)]
    out += [(TARGETS, cdr.pose_array(stamp_ns, odom.child_frame_id, obs.targets[i].tolist())),
            (CARRIED, cdr.int32(int(obs.carried[i]))),
            (PROCESSING, cdr.boolean(bool(obs.processing[i]))),
            (ODOM, odom.pack(stamp_ns, x, y, qz, qw, *base_twist(yaw, velocity)))]
    return out


def encode_delivered(delivered: int) -> Int32:
    return classes.Int32(data=int(delivered))


def decode_delivered(msg: Int32) -> int:
    return int(msg.data)


def delivered_from_cdr(cdr: bytes) -> int:
    """Return the value of a ``/world/delivered`` std_msgs/Int32 from its CDR bytes.

    4 bytes of encapsulation header, then the int32; read without deserialising (fast, for
    summaries).
    """
    order = "little" if cdr[1] & 1 else "big"
    return int.from_bytes(cdr[4:8], order, signed=True)


def _feed_repulsion(robot, value: float) -> bool:
    if not mic_ok(value):
        return False
    robot.set_mic(value, None)
    return True


def _feed_attraction(robot, value: float) -> bool:
    if not mic_ok(value):
        return False
    robot.set_mic(None, value)
    return True


def _feed_bumper(robot, event) -> bool:
    if event is None or not bumper_ok(*event):
        return False
    robot.bumper_event(*event)
    return True


def _feed_targets(robot, points) -> bool:
    robot.set_targets(points)
    return True


def _feed_carried(robot, carried: int) -> bool:
    robot.set_carried(carried)
    return True


def _feed_processing(robot, processing: bool) -> bool:
    robot.set_processing(processing)
    return True


def _bumper_values(data) -> tuple[int, int] | None:
    """(bumper, state) of a bumper message's data; None for fewer than two values."""
    return (int(data[0]), int(data[1])) if len(data) >= 2 else None


#: input topic (odom aside: it is the step, :func:`decode_valid_pose`) -> f(robot, value)
#: handing a decoded value to a RobotController; False: the value was dropped
FEEDERS = {MIC_REPULSION: _feed_repulsion, MIC_ATTRACTION: _feed_attraction,
           BUMPER: _feed_bumper, TARGETS: _feed_targets, CARRIED: _feed_carried,
           PROCESSING: _feed_processing}
#: input topic -> its decoder of a message object (the value :data:`FEEDERS` take)
DECODERS = {MIC_REPULSION: decode_mic, MIC_ATTRACTION: decode_mic, BUMPER: decode_bumper,
            TARGETS: decode_targets, CARRIED: decode_carried, PROCESSING: decode_processing}
#: input topic -> its decoder of the message's CDR bytes (:mod:`repatt_ros.ros.cdr`)
RAW_DECODERS = {MIC_REPULSION: cdr.read_float32, MIC_ATTRACTION: cdr.read_float32,
                BUMPER: lambda raw: _bumper_values(cdr.read_uint8_array(raw)),
                TARGETS: cdr.read_pose_array, CARRIED: cdr.read_int32, PROCESSING: cdr.read_bool}


def feed(robot, topic: str, msg, raw: bool = False) -> bool:
    """Hand one message of input ``topic`` to ``robot``; False when it was dropped.

    ``topic``: any of :data:`INPUTS` but odom; ``robot``: a
    :class:`repatt_ros.core.robot_controller.RobotController` (the setter the controller
    node calls); ``msg``: the message object, or with ``raw`` its CDR bytes.  False when the
    value failed its check (:mod:`repatt_ros.ros.input_checks`: a non-finite or negative
    intensity, an unknown bumper code, a bumper message of fewer than two values) and was
    dropped: the robot keeps its last valid value.
    """
    return FEEDERS[topic](robot, (RAW_DECODERS if raw else DECODERS)[topic](msg))


def decode_valid_pose_raw(raw: bytes) -> tuple[str, tuple[float, float, float] | None]:
    """(frame_id, :func:`decode_valid_pose` of them) of an Odometry's CDR bytes."""
    frame, x, y, _, _, _, qz, qw = cdr.read_odometry(raw)
    return frame, valid_pose(x, y, qz, qw)


def valid_pose(x: float, y: float, qz: float, qw: float) -> tuple[float, float, float] | None:
    """(x, y m, heading rad) of a position and planar quaternion; None unless all are finite."""
    return (x, y, yaw_from_quaternion(qz, qw)) if pose_ok(x, y, qz, qw) else None


# ---------------------------------------------------------------------------- outputs
def encode_cmd_vel(linear: float, angular: float, msg: Twist | None = None) -> Twist:
    """linear.x m/s, angular.z rad/s (fills ``msg`` or a new Twist)."""
    msg = classes.Twist() if msg is None else msg
    msg.linear.x = linear
    msg.angular.z = angular
    return msg


def decode_cmd_vel(msg: Twist | None) -> tuple[float, float]:
    """(linear m/s, angular rad/s); (0, 0) for no message (standing still)."""
    return (msg.linear.x, msg.angular.z) if msg is not None else (0.0, 0.0)


def encode_flags(flags: Iterable, msg: UInt8MultiArray | None = None) -> UInt8MultiArray:
    """Encode ``speaker`` or ``requests`` flags as 0/1 values (fills ``msg`` or a new one).

    ``speaker``: [repulsion on, attraction on]; ``requests``: [pickup, finish_pickup, deposit].
    """
    msg = classes.UInt8MultiArray() if msg is None else msg
    msg.data = list(flags)
    return msg


def _speaker_values(data) -> tuple[bool, bool] | None:
    return (bool(data[0]), bool(data[1])) if len(data) >= 2 else None


def _request_values(data) -> tuple[bool, bool, bool]:
    n = len(data)
    return (n > 0 and data[0] != 0, n > 1 and data[1] != 0, n > 2 and data[2] != 0)


def decode_speaker(msg: UInt8MultiArray | None) -> tuple[bool, bool] | None:
    """(repulsion on, attraction on).

    None for no message or fewer than two values (the speakers keep their setting).
    """
    return None if msg is None else _speaker_values(msg.data)


def decode_requests(msg: UInt8MultiArray | None) -> tuple[bool, bool, bool]:
    """(pickup, finish_pickup, deposit); missing values are False."""
    return _request_values(msg.data if msg is not None else [])


def encode_state(name: str, msg: String | None = None) -> String:
    """One of :data:`repatt_ros.core.policy.STATE_NAMES` (fills ``msg`` or a new String)."""
    msg = classes.String() if msg is None else msg
    msg.data = name
    return msg


def decode_state_name(msg: String) -> str:
    """Return the state's name as sent (one of STATE_NAMES from a controller)."""
    return msg.data


def _state_index(name: str | None) -> int:
    return _STATE_INDEX.get(name, 0)        # {name: index in STATE_NAMES}, below


def decode_state(msg: String | None) -> int:
    """Index in STATE_NAMES of the state; 0 (searching) for no message or an unknown name."""
    return _state_index(decode_state_name(msg) if msg is not None else None)


def decision_cdr(d) -> list[tuple[str, bytes]]:
    """Return the four output messages of ``d`` as CDR bytes: [(topic, bytes)] in :data:`OUTPUTS` order.

    ``d``: a :class:`repatt_ros.core.robot_controller.Decision`.  The one decision encoding
    of the CDR wire form (the bus's values: :func:`repatt_ros.ros.bus_values.decision_bus_values`).
    """
    return [(CMD_VEL, cdr.twist(d.linear, d.angular)), (SPEAKER, cdr.uint8_array(d.speaker)),
            (STATE, cdr.string(d.state)), (REQUESTS, cdr.uint8_array(d.requests))]


def decode_command_values(cmd, i: int, twist, speaker, state, requests) -> None:
    """Write robot ``i``'s decoded outputs (None: missing) into row ``i`` of ``cmd``: :mod:`.bus_values`."""
    cmd.linear[i], cmd.angular[i] = (0.0, 0.0) if twist is None else (twist[0], twist[5])
    speaker = None if speaker is None else _speaker_values(speaker)
    if speaker is not None:
        cmd.speaker[i] = speaker
    cmd.state[i] = _state_index(state)
    cmd.pickup[i], cmd.finish_pickup[i], cmd.deposit[i] = _request_values(requests or b"")


def decode_commands(cmd, i: int, msgs: dict) -> None:
    """Write robot ``i``'s outputs ``msgs`` ({topic: msg or None}, :data:`OUTPUTS`) into ``cmd``.

    Row ``i`` of ``cmd``, a :class:`repatt_ros.core.policy.Command` (a missing cmd_vel: stand
    still; a missing speaker: unchanged; a missing state: searching; missing requests: none).
    """
    cmd.linear[i], cmd.angular[i] = decode_cmd_vel(msgs[CMD_VEL])
    speaker = decode_speaker(msgs[SPEAKER])
    if speaker is not None:
        cmd.speaker[i] = speaker
    cmd.state[i] = decode_state(msgs[STATE])
    cmd.pickup[i], cmd.finish_pickup[i], cmd.deposit[i] = decode_requests(msgs[REQUESTS])


def output_value(topic: str, msg):
    """Return the whole content of an output message as JSON values, for comparing decisions.

    cmd_vel ``{"linear": [x, y, z], "angular": [x, y, z]}`` (m/s, rad/s), state its name, speaker and requests
    a list of ints.
    """
    if topic == CMD_VEL:
        return {"linear": [msg.linear.x, msg.linear.y, msg.linear.z],
                "angular": [msg.angular.x, msg.angular.y, msg.angular.z]}
    if topic == STATE:
        return decode_state_name(msg)
    return [int(v) for v in msg.data]


def decision_values(d) -> dict:
    """Return {topic: :func:`output_value` of its message} for the four messages of ``d``.

    The content of the messages :func:`decision_cdr` encodes, computed without building them (no ROS
    import: ``repatt-replay check`` compares a log's decisions with these).
    """
    return {CMD_VEL: {"linear": [d.linear, 0.0, 0.0], "angular": [0.0, 0.0, d.angular]},
            SPEAKER: [int(v) for v in d.speaker], STATE: d.state,
            REQUESTS: [int(v) for v in d.requests]}
