"""The CDR codec (repatt_ros.ros.wire.cdr) against rclpy's own serialisation, both ways."""
import math

import pytest

from repatt_ros.ros.wire import cdr
serialization = pytest.importorskip("rclpy.serialization")
geo = pytest.importorskip("geometry_msgs.msg")
std = pytest.importorskip("std_msgs.msg")
Pose, PoseArray, Twist = geo.Pose, geo.PoseArray, geo.Twist
Odometry = pytest.importorskip("nav_msgs.msg").Odometry
Clock = pytest.importorskip("rosgraph_msgs.msg").Clock
Bool, Float32, Int32, String = std.Bool, std.Float32, std.Int32, std.String
UInt8MultiArray = std.UInt8MultiArray

ser, de = serialization.serialize_message, serialization.deserialize_message


@pytest.mark.parametrize("value", [0.0, 1.5, -2.25e-3, 123.0])
def test_float32(value):
    assert de(cdr.float32(value), Float32).data == pytest.approx(value, rel=1e-7)
    assert cdr.read_float32(ser(Float32(data=value))) == pytest.approx(value, rel=1e-7)


@pytest.mark.parametrize("value", [0, 7, -3, 2**31 - 1])
def test_int32_and_bool(value):
    assert de(cdr.int32(value), Int32).data == value
    assert cdr.read_int32(ser(Int32(data=value))) == value
    for b in (True, False):
        assert de(cdr.boolean(b), Bool).data is b
        assert cdr.read_bool(ser(Bool(data=b))) is b
    assert len(cdr.boolean(True)) == len(ser(Bool(data=True)))


@pytest.mark.parametrize("text", ["", "homing", "searching", "x" * 37])
def test_string(text):
    assert de(cdr.string(text), String).data == text
    assert cdr.read_string(ser(String(data=text))) == text
    assert cdr.string(text) == ser(String(data=text))      # no padding: the same bytes


@pytest.mark.parametrize("values", [[], [1, 0], [0, 1, 1], [255] * 5])
def test_uint8_array(values):
    assert list(de(cdr.uint8_array(values), UInt8MultiArray).data) == values
    assert list(cdr.read_uint8_array(ser(UInt8MultiArray(data=values)))) == values
    assert cdr.uint8_array(values) == ser(UInt8MultiArray(data=values))


def test_uint8_array_with_layout_dims_is_read():
    MultiArrayDimension = std.MultiArrayDimension
    m = UInt8MultiArray(data=[1, 2, 3])
    m.layout.dim = [MultiArrayDimension(label="flags", size=3, stride=3)]
    m.layout.data_offset = 0
    assert list(cdr.read_uint8_array(ser(m))) == [1, 2, 3]


def test_twist_and_clock():
    t = de(cdr.twist(0.605, -1.25), Twist)
    assert (t.linear.x, t.linear.y, t.linear.z) == (0.605, 0.0, 0.0)
    assert (t.angular.x, t.angular.y, t.angular.z) == (0.0, 0.0, -1.25)
    m = Twist()
    m.linear.x, m.angular.z, m.linear.y = 0.3, 0.7, 0.1
    assert cdr.read_twist(ser(m)) == (0.3, 0.1, 0.0, 0.0, 0.0, 0.7)
    c = de(cdr.clock(12_345_000_000_007), Clock)
    assert (c.clock.sec, c.clock.nanosec) == (12345, 7)


@pytest.mark.parametrize("frame", ["odom", "robot_3/odom", "robot_123/odom"])
def test_odometry(frame):
    child = frame.replace("odom", "base_link")
    tpl = cdr.OdometryTemplate(frame, child)
    qz, qw = math.sin(0.4), math.cos(0.4)
    raw = tpl.pack(2_500_000_000, 1.25, -3.5, qz, qw, 0.6, -0.01, 0.2)
    m = de(raw, Odometry)
    assert (m.header.frame_id, m.child_frame_id) == (frame, child)
    assert (m.header.stamp.sec, m.header.stamp.nanosec) == (2, 500_000_000)
    p = m.pose.pose
    assert (p.position.x, p.position.y, p.position.z) == (1.25, -3.5, 0.0)
    assert (p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w) == (0.0, 0.0, qz, qw)
    tw = m.twist.twist
    assert (tw.linear.x, tw.linear.y, tw.angular.z) == (0.6, -0.01, 0.2)
    assert not any(m.pose.covariance) and not any(m.twist.covariance)
    assert len(raw) == len(ser(m))
    o = Odometry()
    o.header.frame_id = frame
    o.child_frame_id = child
    o.pose.pose.position.x, o.pose.pose.position.y = -7.0, 2.0
    o.pose.pose.orientation.z, o.pose.pose.orientation.w = qz, qw
    assert cdr.read_odometry(ser(o)) == (frame, -7.0, 2.0, 0.0, 0.0, 0.0, qz, qw)
    assert cdr.read_stamp(raw) == 2_500_000_000


@pytest.mark.parametrize("points", [[], [(1.0, 2.0)], [(0.5, -0.25), (3.0, 0.0), (-1.0, 1e-3)]])
def test_pose_array(points):
    raw = cdr.pose_array(7_000_000_025, "robot_1/base_link", points)
    m = de(raw, PoseArray)
    assert m.header.frame_id == "robot_1/base_link"
    assert (m.header.stamp.sec, m.header.stamp.nanosec) == (7, 25)
    assert [(p.position.x, p.position.y) for p in m.poses] == points
    assert all(p.orientation.w == 1.0 for p in m.poses)
    pa = PoseArray()
    pa.header.frame_id = "robot_12/base_link"
    for x, y in points:
        pose = Pose()
        pose.position.x, pose.position.y = x, y
        pa.poses.append(pose)
    assert cdr.read_pose_array(ser(pa)) == points


def test_truncated_or_foreign_bytes_are_refused():
    with pytest.raises(cdr.CdrError):
        cdr.read_float32(b"")
    with pytest.raises(cdr.CdrError):
        cdr.read_pose_array(cdr.pose_array(0, "f", [(1.0, 2.0)])[:-8])
    with pytest.raises(cdr.CdrError):
        cdr.read_odometry(b"\x07\x07\x00\x00" + b"\x00" * 40)


def _big_endian(raw: bytes, fmt_fields) -> bytes:
    """Return the same message in CDR_BE.

    The header's byte 1 is 0 and every field of ``fmt_fields`` ([(offset, struct format)])
    swapped; strings' bytes stay.
    """
    import struct
    out = bytearray(raw)
    out[1] = 0
    for at, fmt in fmt_fields:
        struct.pack_into(">" + fmt, out, at, *struct.unpack_from("<" + fmt, raw, at))
    return bytes(out)


@pytest.mark.parametrize("frame_len", range(1, 10))
@pytest.mark.parametrize("n", [0, 1, 3])
def test_every_string_alignment_reads_as_rclpy_writes_it(frame_len, n):
    """The little-endian fast paths against rclpy's bytes, for frame names of every length mod 8."""
    frame, child = "f" * frame_len, "c" * (10 - frame_len)
    pa = PoseArray()
    pa.header.frame_id = frame
    pts = [(0.5 * k - 1.0, 2.0 ** -k) for k in range(n)]
    for x, y in pts:
        pose = Pose()
        pose.position.x, pose.position.y = x, y
        pa.poses.append(pose)
    assert cdr.read_pose_array(ser(pa)) == pts
    assert de(cdr.pose_array(3, frame, pts), PoseArray).poses == pa.poses
    o = Odometry()
    o.header.frame_id, o.child_frame_id = frame, child
    o.pose.pose.position.x, o.pose.pose.position.y = -1.5, 2.0 + frame_len
    o.pose.pose.orientation.z, o.pose.pose.orientation.w = 0.6, 0.8
    assert cdr.read_odometry(ser(o)) == (frame, -1.5, 2.0 + frame_len, 0.0, 0.0, 0.0, 0.6, 0.8)
    s = "x" * frame_len
    assert cdr.read_string(ser(String(data=s))) == s


def test_big_endian_bytes_take_the_general_path():
    twist = cdr.twist(0.25, -1.0)
    assert cdr.read_twist(_big_endian(twist, [(4, "6d")])) == (0.25, 0.0, 0.0, 0.0, 0.0, -1.0)
    arr = cdr.uint8_array((1, 0, 1))
    assert cdr.read_uint8_array(_big_endian(arr, [(4, "III")])) == b"\x01\x00\x01"
    s = cdr.string("homing")
    assert cdr.read_string(_big_endian(s, [(4, "I")])) == "homing"
    assert cdr.read_float32(_big_endian(cdr.float32(0.5), [(4, "f")])) == 0.5


def test_a_uint8_array_with_dims_takes_the_general_path():
    m = UInt8MultiArray(data=[3, 4])
    m.layout.dim.append(std.MultiArrayDimension(label="xy", size=2, stride=2))
    assert cdr.read_uint8_array(ser(m)) == b"\x03\x04"
