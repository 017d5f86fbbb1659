"""The codec of a Rep-Att swarm's ROS 2 messages, once (the names: :mod:`repatt_ros.ros.wire.topics`).

Every node, the controller group and ``repatt-replay`` take their topic names and
encode / decode their messages here, so a topic or an encoding is changed in one place.

The topics, their types, namespaces and frames are in :mod:`repatt_ros.ros.wire.topics`.

Input checks: :func:`feed` and :func:`decode_valid_pose` drop a non-finite or negative
microphone intensity, a non-finite pose and an unknown bumper code
(:mod:`repatt_ros.ros.wire.input_checks`); the core keeps its last valid value.

Lockstep: a lockstep controller steps once it has one message of each of the seven
:data:`INPUTS` (the world publishes them in that order, ``odom`` last) and answers
with one message on each of the four :data:`OUTPUTS`; the world steps once it has
those four from every robot.  A lockstep world publishes exactly one ``bumper``
message per robot and step (:func:`bumper_events`).

The codec: ``encode_*`` build (or fill a reused) message of what a node publishes as a
message (state, delivered, clock; the inputs and commands travel as CDR bytes:
:func:`observation_cdr`, :func:`decision_cdr`; the tests' message builders are in
``test/helpers.py``), ``decode_*`` give the plain values back; :func:`feed` hands a decoded input message to a
:class:`repatt_ros.core.robot_controller.RobotController` (what the controller node and
``repatt-replay check`` both do), :func:`decode_commands` turns the four outputs of a
robot into its row of the world's :class:`repatt_ros.core.policy.Command`.

The ROS message classes are imported on first use (:data:`classes`, :data:`TYPES`): decoding
needs none (it reads fields, so it works on the rclpy-free objects ``repatt-replay``
decodes a log into), and importing this module loads no ROS package.

This module exports what it defines, the codec; the names it encodes under (topics, types,
frames, QoS) are imported from :mod:`repatt_ros.ros.wire.topics`, the bumper codes and frame
conversions from :mod:`repatt_ros.core.frames`.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from repatt_ros.core.frames import (base_twist, BUMPER_CENTER, PRESSED, quaternion_from_yaw, RELEASED,
                                    yaw_from_quaternion)
from repatt_ros.core.policy import STATE_NAMES
from repatt_ros.ros.wire import cdr
from repatt_ros.ros.wire.input_checks import bumper_ok, mic_ok, pose_ok
from repatt_ros.ros.wire.topics import (BUMPER, CARRIED, classes, CMD_VEL, frame_ids, MIC_ATTRACTION,
                                        MIC_REPULSION, ODOM, PROCESSING, REQUESTS,
                                        SPEAKER, STATE, TARGETS)

if TYPE_CHECKING:   # the annotations only
    from builtin_interfaces.msg import Time  # noqa: I300 (the block stays by the names it annotates)
    from geometry_msgs.msg import PoseArray, Twist
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Bool, Float32, Int32, String, UInt8MultiArray


_STATE_INDEX = {name: k for k, name in enumerate(STATE_NAMES)}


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


def decode_bumper(msg: UInt8MultiArray) -> tuple[int, int] | None:
    """(bumper, state), or None for a message of fewer than two values."""
    return _bumper_values(msg.data)


def decode_targets(msg: PoseArray) -> list[tuple[float, float]]:
    """[(x, y), ...] m in ``base_link``."""
    return [(p.position.x, p.position.y) for p in msg.poses]


def decode_carried(msg: Int32) -> int:
    return msg.data


def decode_processing(msg: Bool) -> bool:
    return msg.data


def new_odometry(prefix: str = "") -> Odometry:
    """Return an Odometry with the frames set, to fill and reuse.

    Frames: ``<prefix>odom``, child ``<prefix>base_link``.
    """
    msg = classes.Odometry()
    msg.header.frame_id, msg.child_frame_id = frame_ids(prefix)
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
    :func:`repatt_ros.ros.wire.bus_values.observation_values`).

    ``stamp_ns``: sim time (ns); ``odom``: robot i's :class:`repatt_ros.ros.wire.cdr.OdometryTemplate`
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
#: input topic -> its decoder of the message's CDR bytes (:mod:`repatt_ros.ros.wire.cdr`)
RAW_DECODERS = {MIC_REPULSION: cdr.read_float32, MIC_ATTRACTION: cdr.read_float32,
                BUMPER: lambda raw: _bumper_values(cdr.read_uint8_array(raw)),
                TARGETS: cdr.read_pose_array, CARRIED: cdr.read_int32, PROCESSING: cdr.read_bool}


def feed(robot, topic: str, msg, raw: bool = False) -> bool:
    """Hand one message of input ``topic`` to ``robot``; False when it was dropped.

    ``topic``: any of :data:`INPUTS` but odom; ``robot``: a
    :class:`repatt_ros.core.robot_controller.RobotController` (the setter the controller
    node calls); ``msg``: the message object, or with ``raw`` its CDR bytes.  False when the
    value failed its check (:mod:`repatt_ros.ros.wire.input_checks`: a non-finite or negative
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
def decode_cmd_vel(msg: Twist | None) -> tuple[float, float]:
    """(linear m/s, angular rad/s); (0, 0) for no message (standing still)."""
    return (msg.linear.x, msg.angular.z) if msg is not None else (0.0, 0.0)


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
    of the CDR wire form (the bus's values: :func:`repatt_ros.ros.wire.bus_values.decision_bus_values`).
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
