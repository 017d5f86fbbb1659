"""kobuki_bridge: pure mappings, real publish / subscribe on loopback, the missing-package error.

And config/turtlebot2_real.yaml as the nodes read it.
"""
import math
import subprocess
import sys
import threading

import pytest

rclpy = pytest.importorskip("rclpy")
from geometry_msgs.msg import Twist  # noqa: E402, I100
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from std_msgs.msg import UInt8MultiArray  # noqa: E402

from helpers import SpinThread, wait_until, WallTicks  # noqa: E402
from repatt_ros.core import frames  # noqa: E402
from repatt_ros.core.params import config_dir, ParamError  # noqa: E402
from repatt_ros.ros import kobuki_bridge as kb  # noqa: E402
from repatt_ros.ros.node_params import check_values, node_defaults  # noqa: E402
from repatt_ros.ros.wire import topics  # noqa: E402

#: test-only stand-in for kobuki_ros_interfaces/msg/BumperEvent: data = [bumper, state]
STANDIN = {"bumper_type": UInt8MultiArray, "bumper_fields": lambda m: (m.data[0], m.data[1])}


# --- pure mappings ------------------------------------------------------------------
@pytest.mark.parametrize("bumper", [0, 1, 2])
@pytest.mark.parametrize("state", [0, 1])
def test_bumper_event_maps_to_the_controller_encoding(bumper, state):
    assert kb.bumper_data(bumper, state) == [bumper, state]


def test_bumper_constants_are_kobukis():
    # kobuki_ros_interfaces/msg/BumperEvent: LEFT=0 CENTER=1 RIGHT=2, RELEASED=0 PRESSED=1
    f = frames
    assert (f.BUMPER_LEFT, f.BUMPER_CENTER, f.BUMPER_RIGHT, f.RELEASED, f.PRESSED) == \
        (0, 1, 2, 0, 1)
    with pytest.raises(ValueError, match="bumper = 3 is not LEFT=0, CENTER=1 or RIGHT=2"):
        kb.bumper_data(3, 1)
    with pytest.raises(ValueError, match="state = 2 is not RELEASED=0 or PRESSED=1"):
        kb.bumper_data(0, 2)


def test_velocity_is_copied_and_non_finite_stops():
    assert kb.velocity(0.1, -1.57) == (0.1, -1.57)
    assert kb.velocity(float("nan"), 1.0) == (0.0, 0.0)
    assert kb.velocity(0.2, float("inf")) == (0.0, 0.0)


def test_parameters_are_checked_by_name():
    good = node_defaults(kb.NODE_NAME)
    assert check_values(kb.NODE_NAME, good)["odom_rate"] == 0.0
    kb.check_topics(good)
    with pytest.raises(ParamError, match=r"^odom_rate: -1.0 is out of range; expected float in "
                                         r"\[0, inf\) Hz \(0: forward every message\)$"):
        check_values(kb.NODE_NAME, {**good, "odom_rate": -1.0})
    with pytest.raises(ParamError, match=r"^kobuki_odom: '' is not allowed; expected a topic name$"):
        check_values(kb.NODE_NAME, {**good, "kobuki_odom": ""})
    with pytest.raises(ParamError, match=r"^controller_bumper: 'bad topic' is not a valid topic name"):
        kb.check_topics({**good, "controller_bumper": "bad topic"})


def test_missing_package_is_reported(monkeypatch):
    monkeypatch.setitem(sys.modules, "kobuki_ros_interfaces", None)   # import fails
    with pytest.raises(kb.KobukiInterfacesMissing, match="sudo apt install ros-jazzy-kobuki-ros-interfaces"):
        kb.load_bumper_type()


def run_main(prelude, *args):
    code = (f"import sys\n{prelude}\nfrom repatt_ros.ros.kobuki_bridge import main\n"
            f"sys.exit(main({['kobuki_bridge', *args]!r}))")
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)


def test_missing_package_one_line_and_non_zero_exit():
    res = run_main("sys.modules['kobuki_ros_interfaces'] = None")
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 1 and res.stdout == "" and len(lines) == 1, res.stderr
    assert lines[0].startswith("kobuki_bridge: the ROS 2 package kobuki_ros_interfaces ")
    assert "`sudo apt install ros-jazzy-kobuki-ros-interfaces`" in lines[0]
    assert "Traceback" not in res.stderr


def test_bad_parameter_at_start_up_one_line_exit_2():
    fake = ("import types; from std_msgs.msg import UInt8MultiArray\n"   # a fake Kobuki package
            "m = types.ModuleType('kobuki_ros_interfaces.msg'); m.BumperEvent = UInt8MultiArray\n"
            "sys.modules['kobuki_ros_interfaces'] = types.ModuleType('kobuki_ros_interfaces')\n"
            "sys.modules['kobuki_ros_interfaces.msg'] = m")
    res = run_main(fake, "--ros-args", "-p", "odom_rate:=-2.0")
    assert res.returncode == 2 and "Traceback" not in res.stderr, res.stderr
    assert res.stderr.strip().splitlines()[-1] == (
        "kobuki_bridge: error: odom_rate: -2.0 is out of range; expected float in [0, inf) Hz "
        "(0: forward every message)")


# --- the node on loopback --------------------------------------------------------------


class Harness:
    """The bridge in /robot_2, a 'kobuki' peer at / and a 'controller' peer in /robot_2."""

    def __init__(self, overrides=()):
        self.node = kb.KobukiBridge(namespace="/robot_2", parameter_overrides=[
            Parameter(k, value=v) for k, v in dict(overrides).items()], **STANDIN)
        self.kobuki = rclpy.create_node("kobuki_peer", namespace="/")
        self.ctrl = rclpy.create_node("controller_peer", namespace="/robot_2")
        self.cmd_pub = self.ctrl.create_publisher(Twist, topics.CMD_VEL, 10)
        self.bumper_pub = self.kobuki.create_publisher(UInt8MultiArray, "/events/bumper", 10)
        self.odom_pub = self.kobuki.create_publisher(Odometry, "/odom", 10)
        self.velocity, self.bumper, self.odom = [], [], []
        self.kobuki.create_subscription(Twist, "/commands/velocity", self.velocity.append, 10)
        self.ctrl.create_subscription(UInt8MultiArray, topics.BUMPER,
                                      lambda m: self.bumper.append(list(m.data)), 10)
        self.ctrl.create_subscription(Odometry, topics.ODOM, self.odom.append, 10)
        self.spin = SpinThread(SingleThreadedExecutor(), (self.node, self.kobuki, self.ctrl))
        pubs = (self.cmd_pub, self.bumper_pub, self.odom_pub)
        self.wait(lambda: all(p.get_subscription_count() > 0 for p in pubs))
        self.wait(lambda: all(n.count_subscribers(t) > 0 for n, t in (
            (self.node, "/commands/velocity"), (self.node, "/robot_2/bumper"),
            (self.node, "/robot_2/odom"))))

    @staticmethod
    def wait(cond, timeout=120.0):
        return wait_until(cond, timeout)

    def close(self):
        self.spin.close()                 # the spin thread done before its nodes are destroyed
        for n in (self.node, self.kobuki, self.ctrl):
            n.destroy_node()


def odom_msg(x, y, yaw):
    m = Odometry()
    m.header.frame_id, m.child_frame_id = "odom", "base_footprint"
    m.pose.pose.position.x, m.pose.pose.position.y = x, y
    m.pose.pose.orientation.z, m.pose.pose.orientation.w = frames.quaternion_from_yaw(yaw)
    m.twist.twist.linear.x = 0.1
    return m


def test_topics_are_bridged(ros):
    h = Harness()
    try:
        assert h.node.resolved == {
            "controller_cmd_vel": "/robot_2/cmd_vel", "kobuki_velocity": "/commands/velocity",
            "kobuki_bumper": "/events/bumper", "controller_bumper": "/robot_2/bumper",
            "kobuki_odom": "/odom", "controller_odom": "/robot_2/odom"}
        # cmd_vel -> commands/velocity: linear.x and angular.z, nothing else
        for lin, ang in ((0.1, 0.0), (0.0, 1.57), (0.0, -1.57)):
            t = Twist()
            t.linear.x, t.angular.z, t.linear.y, t.angular.x = lin, ang, 5.0, 5.0
            h.cmd_pub.publish(t)
        h.wait(lambda: len(h.velocity) == 3)
        assert [(m.linear.x, m.angular.z, m.linear.y, m.angular.x) for m in h.velocity] == [
            (0.1, 0.0, 0.0, 0.0), (0.0, 1.57, 0.0, 0.0), (0.0, -1.57, 0.0, 0.0)]
        t = Twist()
        t.linear.x = float("nan")
        h.cmd_pub.publish(t)
        h.wait(lambda: len(h.velocity) == 4)
        assert (h.velocity[-1].linear.x, h.velocity[-1].angular.z) == (0.0, 0.0)
        # events/bumper -> bumper [bumper, state]; a bad one is dropped
        for data in ([frames.BUMPER_LEFT, frames.PRESSED], [frames.BUMPER_LEFT, frames.RELEASED], [7, 1],
                     [frames.BUMPER_RIGHT, frames.PRESSED]):
            h.bumper_pub.publish(UInt8MultiArray(data=data))
        h.wait(lambda: [frames.BUMPER_RIGHT, frames.PRESSED] in h.bumper)   # published after the bad one
        assert h.bumper == [[0, 1], [0, 0], [2, 1]]
        # odom passes through unchanged, every message
        for k in range(5):
            h.odom_pub.publish(odom_msg(0.5 * k, -0.25 * k, 0.1 * k))
        h.wait(lambda: len(h.odom) == 5)
        for k, m in enumerate(h.odom):
            p = m.pose.pose
            assert (p.position.x, p.position.y) == (0.5 * k, -0.25 * k)
            assert frames.yaw_from_quaternion(p.orientation.z, p.orientation.w) == pytest.approx(0.1 * k)
            assert (m.header.frame_id, m.child_frame_id, m.twist.twist.linear.x) == \
                ("odom", "base_footprint", 0.1)
        assert h.node.counts == {"cmd_vel": 4, "bumper": 3, "odom": 5}
        res = h.node.set_parameters([Parameter("odom_rate", value=40.0)])[0]
        assert not res.successful and res.reason == "odom_rate: fixed at start-up (restart the node)"
    finally:
        h.close()


def test_odom_rate_forwards_the_latest_new_message(ros):
    h = Harness({"odom_rate": 5.0})
    try:
        # the bridge's 0.2 s timer is held while a burst of 5 comes in, so the burst lands
        # within one period however slowly a loaded machine delivers it
        timer = next(t for t in h.node.timers if t.timer_period_ns == 200_000_000)
        forward, held = timer.callback, threading.Event()
        held.set()
        timer.callback = lambda: None if held.is_set() else forward()
        for k in range(5):
            h.odom_pub.publish(odom_msg(float(k), 0.0, 0.0))
        h.wait(lambda: getattr(h.node._latest_odom, "pose", None) is not None
               and h.node._latest_odom.pose.pose.position.x == 4.0)
        held.clear()
        h.wait(lambda: h.odom and h.odom[-1].pose.pose.position.x == 4.0)
        ticks = WallTicks(h.kobuki, 0.2)   # spun with the bridge, so its 0.2 s timer is served too
        ticks.wait(3)           # two more periods without new odometry: nothing more is sent ...
        h.odom_pub.publish(odom_msg(5.0, 0.0, 0.0))   # ... before this one, the next new message
        h.wait(lambda: h.odom[-1].pose.pose.position.x == 5.0)
        assert [m.pose.pose.position.x for m in h.odom] == [4.0, 5.0]   # the burst's latest only
    finally:
        h.close()


def test_a_feedback_loop_is_refused(ros):
    with pytest.raises(ParamError, match="^kobuki_odom and controller_odom: both resolve to /odom"):
        kb.KobukiBridge(namespace="/", **STANDIN)


# --- the real robot's parameter file ------------------------------------------------
def test_turtlebot2_real_yaml_is_what_the_nodes_accept():
    from repatt_ros.ros.controller_node import ControllerNode
    from repatt_ros.core.virtual_walls import VirtualWalls

    path = config_dir() / "turtlebot2_real.yaml"
    ctx = rclpy.Context()
    rclpy.init(context=ctx, args=["--ros-args", "--params-file", str(path)])
    try:
        ctrl = ControllerNode(namespace="/robot_0", context=ctx)
        bridge = kb.KobukiBridge(namespace="/robot_0", context=ctx, **STANDIN)
        try:
            assert ctrl.robot.virtual_walls == VirtualWalls(0.0, 0.0, 5.0, 3.0, 0.177)
            core = ctrl.core
            assert (core.speed, core.queue, core.nest_radius) == (0.1, 40, 0.0)
            assert core.dt == pytest.approx(1 / 40)
            assert ctrl.params.signal.comm == "noisy_sound" and ctrl.lockstep is False
            assert ctrl.params.controller.variant == "selective_attraction"
            assert (core.repel, core.attract) == (False, True)
            assert ctrl.get_parameter("watchdog_timeout").value == 0.5
            assert bridge.settings["odom_rate"] == 40.0 and math.isclose(1 / 40.0, core.dt)
            assert bridge.resolved["kobuki_velocity"] == "/commands/velocity"
            assert bridge.resolved["controller_odom"] == "/robot_0/odom"
        finally:
            ctrl.destroy_node()
            bridge.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)


def test_turtlebot2_real_yaml_mic_section_uses_the_mic_nodes_keys():
    import yaml

    mic_defaults = config_dir() / "mic_driver_node.yaml"
    if not mic_defaults.is_file():
        pytest.skip("config/mic_driver_node.yaml not there")
    known = yaml.safe_load(mic_defaults.read_text())["mic_driver_node"]["ros__parameters"]
    real = yaml.safe_load((config_dir() / "turtlebot2_real.yaml").read_text())
    section = real["/**/mic_driver_node"]["ros__parameters"]
    assert section["source"] == "device"
    for key, value in section.items():   # same names and ROS types as the node declares
        assert key in known and type(value) is type(known[key]), key
