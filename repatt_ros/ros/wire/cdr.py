"""CDR bytes of the protocol's message types, packed and read with :mod:`struct` (no rclpy).

Why: building an rclpy message object and converting it to C costs more than the DDS write
itself (an ``Odometry`` ~34 us to publish, ~150 us published, taken and handed to a
callback as an object; its CDR bytes ~20 us), and the lockstep swarm sends ~11 messages
per robot and step.  So the world node and the lockstep controllers publish these bytes
(``Publisher.publish(bytes)``) and subscribe with ``raw=True``; on the wire nothing
changes: any ROS 2 node, ``ros2 topic echo`` and the recorder see the same messages
(test/ros/test_cdr.py checks every type both ways against ``rclpy.serialization``).

The encoding: XCDR1, little endian, the 4-byte encapsulation header ``00 01 00 00``;
each primitive aligned to its size counted from the end of that header; strings are a
uint32 length (with the terminating NUL), the bytes and the NUL; sequences a uint32
count and the elements.  Padding is written as zeros.  Readers accept either byte order.

Only the layouts used by :mod:`repatt_ros.ros.wire.protocol` are here: ``std_msgs`` Float32,
Int32, Bool, String, UInt8MultiArray (with an empty layout); ``geometry_msgs`` Twist,
PoseArray; ``nav_msgs/Odometry`` (zero covariances); ``rosgraph_msgs/Clock``.  Units as in
the messages: m, rad, m/s, rad/s; stamps in integer ns.
"""
from __future__ import annotations

import struct

HEADER = b"\x00\x01\x00\x00"           # CDR_LE encapsulation, options 0

_F32 = struct.Struct("<4sf")
_I32 = struct.Struct("<4si")
_BOOL = struct.Struct("<4s?3x")
_TWIST = struct.Struct("<4s6d")
_TIME = struct.Struct("<4siI")
_POSE = struct.Struct("<7d")
_U32 = struct.Struct("<I")
_XY = struct.Struct("<2d")
_U8A = struct.Struct("<III")           # UInt8MultiArray: dims, data_offset, data length
_U32_BY_ORDER = {"<": _U32.unpack_from, ">": struct.Struct(">I").unpack_from}
_UNPACK_LE = {"f": struct.Struct("<f").unpack_from, "i": struct.Struct("<i").unpack_from,
              "6d": struct.Struct("<6d").unpack_from, "iI": struct.Struct("<iI").unpack_from}
# Readers take the little-endian bytes every rmw here writes (HEADER) by a path of
# precompiled structs, and anything else (big endian, a layout with dims) by the general one.


class CdrError(ValueError):
    """Bytes too short or not CDR for the layout asked for."""


def _order(buf: bytes) -> str:
    if len(buf) < 4 or buf[0] != 0 or buf[1] not in (0, 1):
        raise CdrError(f"not a CDR message: {bytes(buf[:4]).hex() or 'empty'}")
    return "<" if buf[1] == 1 else ">"


def _align(pos: int, n: int) -> int:
    """``pos`` (absolute, header included) moved up to a multiple of ``n`` past the header."""
    return 4 + (pos - 4 + n - 1) // n * n


def _string(text: str) -> bytes:
    raw = text.encode() + b"\x00"
    return struct.pack("<I", len(raw)) + raw


def _read_string(buf: bytes, pos: int, order: str) -> tuple[str, int]:
    pos = 4 + (pos - 1) // 4 * 4                      # _align(pos, 4)
    (n,) = _U32_BY_ORDER[order](buf, pos)
    end = pos + 4 + n
    if n < 1 or end > len(buf):
        raise CdrError("string runs past the end of the message")
    return bytes(buf[pos + 4:end - 1]).decode(), end


def _pad(body: bytearray, n: int) -> None:
    body.extend(b"\x00" * (_align(len(body), n) - len(body)))


# ---------------------------------------------------------------------------- std_msgs
def float32(value: float) -> bytes:
    """std_msgs/Float32."""
    return _F32.pack(HEADER, value)


def int32(value: int) -> bytes:
    """std_msgs/Int32."""
    return _I32.pack(HEADER, value)


def boolean(value: bool) -> bytes:
    """std_msgs/Bool (padded to 8 bytes, as rmw_fastrtps writes it)."""
    return _BOOL.pack(HEADER, bool(value))


def _unpack(fmt: str, buf: bytes, pos: int) -> tuple:
    """Unpack struct ``fmt`` at ``pos`` in the message's byte order."""
    if buf[:4] == HEADER:
        return _UNPACK_LE[fmt](buf, pos)
    return struct.unpack_from(_order(buf) + fmt, buf, pos)


def read_float32(buf: bytes) -> float:
    return _unpack("f", buf, 4)[0]


def read_int32(buf: bytes) -> int:
    return _unpack("i", buf, 4)[0]


def read_bool(buf: bytes) -> bool:
    if buf[:4] != HEADER:
        _order(buf)
    if len(buf) < 5:
        raise CdrError("Bool: 5 bytes at least")
    return buf[4] != 0


def string(text: str) -> bytes:
    """std_msgs/String."""
    return HEADER + _string(text)


def read_string(buf: bytes) -> str:
    if buf[:4] == HEADER and len(buf) >= 8:
        n = _U32.unpack_from(buf, 4)[0]
        if 1 <= n and 8 + n <= len(buf):
            return buf[8:7 + n].decode()
    return _read_string(buf, 4, _order(buf))[0]


def uint8_array(values) -> bytes:
    """std_msgs/UInt8MultiArray with an empty layout (no dims, data_offset 0) and ``values``."""
    data = bytes(values)
    return HEADER + struct.pack("<III", 0, 0, len(data)) + data


def read_uint8_array(buf: bytes) -> bytes:
    """Return the data of a std_msgs/UInt8MultiArray (the layout's dims are skipped)."""
    if buf[:4] == HEADER and len(buf) >= 16:
        ndim, _, n = _U8A.unpack_from(buf, 4)
        if ndim == 0 and 16 + n <= len(buf):           # no dims: the data follows at once
            return bytes(buf[16:16 + n])
    order = _order(buf)
    (ndim,) = struct.unpack_from(order + "I", buf, 4)
    pos = 8
    for _ in range(ndim):                   # MultiArrayDimension: label, size, stride
        _, pos = _read_string(buf, pos, order)
        pos = _align(pos, 4) + 8
    pos = _align(pos, 4) + 4                # data_offset
    (n,) = struct.unpack_from(order + "I", buf, pos)
    if pos + 4 + n > len(buf):
        raise CdrError("UInt8MultiArray: data runs past the end of the message")
    return bytes(buf[pos + 4:pos + 4 + n])


# ---------------------------------------------------------------------------- geometry / nav
def twist(linear_x: float, angular_z: float) -> bytes:
    """geometry_msgs/Twist with only linear.x (m/s) and angular.z (rad/s) set."""
    return _TWIST.pack(HEADER, linear_x, 0.0, 0.0, 0.0, 0.0, angular_z)


def read_twist(buf: bytes) -> tuple[float, float, float, float, float, float]:
    """(linear x, y, z, angular x, y, z) of a geometry_msgs/Twist."""
    return _unpack("6d", buf, 4)


def clock(stamp_ns: int) -> bytes:
    """rosgraph_msgs/Clock of ``stamp_ns`` ns."""
    return _TIME.pack(HEADER, stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000)


def _header(frame_id: str) -> tuple[bytearray, int]:
    """Return a std_msgs/Header with a zero stamp and ``frame_id``: (bytes, offset of the stamp)."""
    body = bytearray(HEADER + b"\x00" * 8)
    body += _string(frame_id)
    return body, 4


def read_stamp(buf: bytes) -> int:
    """Stamp (ns) of a message that starts with a std_msgs/Header."""
    sec, nsec = _unpack("iI", buf, 4)
    return sec * 1_000_000_000 + nsec


class OdometryTemplate:
    """nav_msgs/Odometry of one robot's frames, filled per step (covariances zero).

    ``frame_id`` / ``child_frame_id``: e.g. ``robot_3/odom`` / ``robot_3/base_link``.
    :meth:`pack` gives the bytes of a pose (x, y m; orientation z, w of a yaw) and a twist
    in base_link (forward, left m/s; yaw rate rad/s) at ``stamp_ns``.
    """

    def __init__(self, frame_id: str, child_frame_id: str):
        self.frame_id, self.child_frame_id = frame_id, child_frame_id
        body, _ = _header(frame_id)
        _pad(body, 4)
        body += _string(child_frame_id)
        _pad(body, 8)
        self.pose_at = len(body)
        body += b"\x00" * (8 * (7 + 36 + 6 + 36))
        self.twist_at = self.pose_at + 8 * (7 + 36)
        self.buf = body

    def pack(self, stamp_ns: int, x: float, y: float, qz: float, qw: float,
             forward: float, left: float, yaw_rate: float) -> bytes:
        b = self.buf
        struct.pack_into("<iI", b, 4, stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000)
        struct.pack_into("<7d", b, self.pose_at, x, y, 0.0, 0.0, 0.0, qz, qw)
        struct.pack_into("<6d", b, self.twist_at, forward, left, 0.0, 0.0, 0.0, yaw_rate)
        return bytes(b)


def read_odometry(buf: bytes) -> tuple[str, float, float, float, float, float, float, float, float]:
    """(frame_id, position x, y, z, orientation x, y, z, w) of a nav_msgs/Odometry; m, unit quaternion."""
    if buf[:4] == HEADER and len(buf) >= 20:         # two strings, then the pose (8-aligned)
        n1 = _U32.unpack_from(buf, 12)[0]
        at = 4 + (15 + n1) // 4 * 4                   # _align(16 + n1, 4)
        if n1 >= 1 and at + 4 <= len(buf):
            n2 = _U32.unpack_from(buf, at)[0]
            pos = 4 + (at + n2 + 7) // 8 * 8          # _align(at + 4 + n2, 8)
            if n2 >= 1 and pos + 56 <= len(buf):
                return (buf[16:15 + n1].decode(), *_POSE.unpack_from(buf, pos))
    order = _order(buf)
    frame, pos = _read_string(buf, 12, order)
    _, pos = _read_string(buf, pos, order)
    pos = _align(pos, 8)
    if pos + 56 > len(buf):
        raise CdrError("Odometry: pose runs past the end of the message")
    return (frame, *struct.unpack_from(order + "7d", buf, pos))


_POSE_ARRAY_HEADS: dict[str, tuple[bytes, bytes]] = {}   # frame_id -> (after stamp to count, pad)


def _pose_array_head(frame_id: str) -> tuple[bytes, bytes]:
    """Return the bytes of a PoseArray after its stamp up to the pose count, and the padding after it."""
    head = _POSE_ARRAY_HEADS.get(frame_id)
    if head is None:
        body, _ = _header(frame_id)
        _pad(body, 4)
        pad = _align(len(body) + 4, 8) - (len(body) + 4)
        head = _POSE_ARRAY_HEADS[frame_id] = (bytes(body[12:]), b"\x00" * pad)
    return head


def pose_array(stamp_ns: int, frame_id: str, points) -> bytes:
    """geometry_msgs/PoseArray of ``points`` ((x, y) m in ``frame_id``), identity orientations."""
    head, pad = _pose_array_head(frame_id)
    pts = list(points)
    stamp = _TIME.pack(HEADER, stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000)
    if not pts:
        return stamp + head + _U32.pack(0) + pad
    return b"".join([stamp, head, _U32.pack(len(pts)), pad,
                     *(_POSE.pack(float(x), float(y), 0.0, 0.0, 0.0, 0.0, 1.0) for x, y in pts)])


def read_pose_array(buf: bytes) -> list[tuple[float, float]]:
    """[(position x, y), ...] m of a geometry_msgs/PoseArray."""
    if buf[:4] == HEADER and len(buf) >= 16:
        n1 = _U32.unpack_from(buf, 12)[0]
        at = 4 + (15 + n1) // 4 * 4                   # _align(16 + n1, 4): the pose count
        if n1 >= 1 and at + 4 <= len(buf):
            n = _U32.unpack_from(buf, at)[0]
            if n == 0:
                return []
            pos = 4 + (at + 7) // 8 * 8               # _align(at + 4, 8)
            if pos + 56 * n <= len(buf):
                return [_XY.unpack_from(buf, pos + 56 * k) for k in range(n)]
    order = _order(buf)
    _, pos = _read_string(buf, 12, order)
    pos = _align(pos, 4)
    (n,) = struct.unpack_from(order + "I", buf, pos)
    pos = _align(pos + 4, 8) if n else pos + 4
    if pos + 56 * n > len(buf):
        raise CdrError("PoseArray: poses run past the end of the message")
    return [struct.unpack_from(order + "2d", buf, pos + 56 * k) for k in range(n)]
