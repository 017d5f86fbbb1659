"""MCAP logs: ros2 profile, CDR + ros2msg, readable by mcap and rosbags, recoverable when cut."""
import os
from pathlib import Path
import signal
import subprocess
import sys
import warnings

import pytest

pytest.importorskip("rclpy")
from geometry_msgs.msg import Twist  # noqa: E402, I100
from nav_msgs.msg import Odometry  # noqa: E402
from std_msgs.msg import Float32  # noqa: E402
from visualization_msgs.msg import Marker, MarkerArray  # noqa: E402

from repatt_ros.tools.mcap.log import (McapRecorder, message_definition, read_messages,  # noqa: E402
                                       TruncatedLog)


def test_message_definition_includes_dependencies():
    text = message_definition("nav_msgs/msg/Odometry")
    root = Path(sys.prefix, "share", "nav_msgs", "msg", "Odometry.msg").read_text()
    assert text.startswith(root.rstrip("\n"))         # the root definition first, then its deps
    assert text.count("MSG: geometry_msgs/Pose\n") == 1  # each dependency once
    for dep in ("MSG: std_msgs/Header", "MSG: geometry_msgs/PoseWithCovariance",
                "MSG: geometry_msgs/Pose", "MSG: geometry_msgs/Point", "MSG: geometry_msgs/Quaternion",
                "MSG: geometry_msgs/TwistWithCovariance", "MSG: builtin_interfaces/Time"):
        assert dep in text


def _write(path, n=50):
    with McapRecorder(path) as rec:
        for k in range(n):
            t = k * 25_000_000
            tw = Twist()
            tw.linear.x, tw.angular.z = 0.605, 0.01 * k
            rec.write("/robot_0/cmd_vel", tw, t)
            od = Odometry()
            od.header.frame_id = "odom"
            od.pose.pose.position.x = 0.1 * k
            rec.write("/robot_0/odom", od, t)
            rec.write("/robot_0/mic/repulsion", Float32(data=0.5 + k), t)
        ma = MarkerArray(markers=[Marker(ns="nest", id=0, type=Marker.CYLINDER)])
        ma.markers[0].header.frame_id = "world"
        rec.write("/world/markers", ma, n * 25_000_000)
    return n


def test_mcap_reader_and_profile(tmp_path):
    from mcap.reader import make_reader
    path = tmp_path / "run.mcap"
    n = _write(path)
    with open(path, "rb") as f:
        reader = make_reader(f)
        header = reader.get_header()
        summary = reader.get_summary()
    assert header.profile == "ros2"
    assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
    assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
    assert all("offered_qos_profiles" in c.metadata for c in summary.channels.values())
    assert summary.chunk_indexes and all(ci.compression == "zstd" for ci in summary.chunk_indexes)
    msgs = list(read_messages(path))
    assert len(msgs) == 3 * n + 1
    odom = [m for topic, _, m in msgs if topic == "/robot_0/odom"]
    assert odom[7].pose.pose.position.x == pytest.approx(0.7)
    mic = [m.data for topic, _, m in msgs if topic == "/robot_0/mic/repulsion"]
    assert mic[:3] == pytest.approx([0.5, 1.5, 2.5])


def test_rosbags_anyreader_opens_it(tmp_path):
    rosbags = pytest.importorskip("rosbags.highlevel")
    path = tmp_path / "run.mcap"
    n = _write(path)
    with rosbags.AnyReader([path]) as reader:
        topics = {c.topic for c in reader.connections}
        assert topics == {"/robot_0/cmd_vel", "/robot_0/odom", "/robot_0/mic/repulsion", "/world/markers"}
        twists = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages()
                  if c.topic == "/robot_0/cmd_vel"]
    assert len(twists) == n and twists[3].angular.z == pytest.approx(0.03)


def test_killed_writer_leaves_a_recoverable_log(tmp_path):
    path = tmp_path / "killed.mcap"
    code = ("import sys, time; from std_msgs.msg import Float32\n"
            "from repatt_ros.tools.mcap.log import McapRecorder\n"
            "rec = McapRecorder(sys.argv[1], chunk_size=4096)\n"
            "k = 0\n"
            "while True:\n"
            "    rec.write('/x', Float32(data=float(k)), k * 1000); k += 1\n"
            "    if k % 500 == 0: rec._file.flush(); print(k, flush=True)\n")
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[2]))
    proc = subprocess.Popen([sys.executable, "-c", code, str(path)], stdout=subprocess.PIPE, env=env,
                            text=True)
    for line in proc.stdout:
        if int(line) >= 3000:
            break
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        values = [m.data for _, _, m in read_messages(path, topics=["/x"])]
    assert any(issubclass(w.category, TruncatedLog) for w in caught)
    assert len(values) >= 2500                            # everything up to the last complete chunk
    assert values == [float(k) for k in range(len(values))]  # in order, nothing skipped
