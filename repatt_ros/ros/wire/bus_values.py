"""What the in-process bus carries when no bytes are needed: the messages' decoded values.

Between nodes composed in one process (:mod:`repatt_ros.ros.wire.local_bus`), a message that
nobody records and nobody outside the process listens to need not be serialised at all,
as rclcpp's intra-process manager hands over the message itself.  The world node and
the lockstep controllers then put on the bus, instead of a message's CDR bytes, the very
value its receiver would decode from those bytes (:data:`repatt_ros.ros.wire.protocol.RAW_DECODERS`
for the inputs, :data:`OUTPUT_DECODERS` for the outputs): the same numbers bit for bit
(a float32 reading rounded as the wire rounds it; a pose's heading through its
quaternion), so a run gives the same result either way (test/ros/test_bus_values.py).
A receiver tells the two apart by type: ``bytes`` are decoded, anything else is the value
(so no value is ``bytes``: a UInt8MultiArray's data goes as a tuple of ints).

A message that is recorded (a recorder in the process taps every message) or listened to
from outside (:class:`repatt_ros.ros.wire.local_bus.OutsideListeners`) goes as CDR bytes, as before.
"""
from __future__ import annotations

import struct
from typing import NamedTuple

from repatt_ros.core.frames import quaternion_from_yaw
from repatt_ros.ros.wire import cdr, protocol, topics

_F32 = struct.Struct("<f")


class OdomValue(NamedTuple):
    """An Odometry as the controller reads it: frame, position (m), orientation z, w, stamp (ns)."""

    frame: str
    x: float
    y: float
    qz: float
    qw: float
    stamp_ns: int


def as_float32(value: float) -> float:
    """``value`` rounded to float32 and back, as a std_msgs/Float32 carries it."""
    return _F32.unpack(_F32.pack(value))[0]


def observation_values(obs, i: int, stamp_ns: int, odom_frame: str, lockstep: bool = True) -> list:
    """:func:`repatt_ros.ros.wire.protocol.observation_cdr` as decoded values: [(topic, value)].

    The same topics in the same order; each value is what the controller decodes from the
    message's bytes (odom: an :class:`OdomValue`; the twist is not read).
    """
    x, y = float(obs.x[i]), float(obs.y[i])
    qz, qw = quaternion_from_yaw(float(obs.yaw[i]))
    out = [(topics.MIC_REPULSION, as_float32(obs.intensity[i, 0])),
           (topics.MIC_ATTRACTION, as_float32(obs.intensity[i, 1]))]
    out += [(topics.BUMPER, (int(side), int(state)))
            for side, state in protocol.bumper_events(obs.bumpers[i], lockstep)]
    out += [(topics.TARGETS, [(x_, y_) for x_, y_ in obs.targets[i].tolist()]),
            (topics.CARRIED, int(obs.carried[i])),
            (topics.PROCESSING, bool(obs.processing[i])),
            (topics.ODOM, OdomValue(odom_frame, x, y, qz, qw, int(stamp_ns)))]
    return out


def odom_pose(msg) -> tuple[str, tuple[float, float, float] | None]:
    """(frame_id, checked pose or None) of an odom message: CDR bytes or an :class:`OdomValue`."""
    if type(msg) is bytes:
        return protocol.decode_valid_pose_raw(msg)
    return msg.frame, protocol.valid_pose(msg.x, msg.y, msg.qz, msg.qw)


def odom_stamp_ns(msg) -> int:
    """Stamp (ns) of an odom message: CDR bytes or an :class:`OdomValue`."""
    return cdr.read_stamp(msg) if type(msg) is bytes else msg.stamp_ns


def feed_any(robot, topic: str, msg) -> bool:
    """:func:`repatt_ros.ros.wire.protocol.feed` of CDR bytes or of their decoded value."""
    if type(msg) is bytes:
        return protocol.feed(robot, topic, msg, raw=True)
    return protocol.FEEDERS[topic](robot, msg)


#: output topic -> its decoder of the message's CDR bytes (the value the world reads)
OUTPUT_DECODERS = {topics.CMD_VEL: cdr.read_twist, topics.SPEAKER: cdr.read_uint8_array,
                   topics.STATE: cdr.read_string, topics.REQUESTS: cdr.read_uint8_array}


def decision_bus_values(d) -> list:
    """:func:`repatt_ros.ros.wire.protocol.decision_cdr` as decoded values: [(topic, value)], in order.

    The flags as tuples of ints (a value is never ``bytes``, which a receiver would decode).
    """
    return [(topics.CMD_VEL, (float(d.linear), 0.0, 0.0, 0.0, 0.0, float(d.angular))),
            (topics.SPEAKER, tuple(d.speaker)), (topics.STATE, d.state), (topics.REQUESTS, tuple(d.requests))]


def decode_commands_any(cmd, i: int, msgs: dict) -> None:
    """Write robot ``i``'s outputs into row ``i`` of ``cmd`` (a ``policy.Command``).

    ``msgs``: {topic: CDR bytes, decoded value or None} of :data:`repatt_ros.ros.wire.topics.OUTPUTS`
    (a missing cmd_vel: stand still; a missing speaker: unchanged; a missing state:
    searching; missing requests: none), as :func:`repatt_ros.ros.wire.protocol.decode_commands`.
    """
    v = {t: OUTPUT_DECODERS[t](m) if type(m) is bytes else m for t, m in msgs.items()}
    protocol.decode_command_values(cmd, i, v[topics.CMD_VEL], v[topics.SPEAKER], v[topics.STATE],
                                   v[topics.REQUESTS])
