"""controller_node with virtual walls, by real publish / subscribe on loopback."""
import math

import pytest

from helpers import SpinThread, wait_until  # noqa: E402
from repatt_ros.core.virtual_walls import VirtualWalls

PI = math.pi
R = 0.177
ARENA = VirtualWalls(0.0, 0.0, 5.0, 3.0, R)       # touch lines x = +-2.323, y = +-1.323


# --- controller_node --------------------------------------------------------------
rclpy = pytest.importorskip("rclpy")
from nav_msgs.msg import Odometry  # noqa: E402, I100
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from repatt_ros.ros.controller_node import ControllerNode  # noqa: E402
from repatt_ros.ros.wire import topics  # noqa: E402


def wait(cond, timeout=120.0, what=None):
    return wait_until(cond, timeout, what)


def test_node_defaults_have_no_walls(ros):
    node = ControllerNode(namespace="/robot_8")
    try:
        assert node.robot.virtual_walls is None and node.get_parameter("virtual_walls").value is False
        res = node.set_parameters([Parameter("virtual_walls_size_x", value=0.3)])[0]
        assert not res.successful and res.reason.startswith("virtual_walls_size_x: 0.3 is out of range")
        res = node.set_parameters([Parameter("robot.radius", value=2.0)])[0]   # 2 r > 3 m
        assert not res.successful and "virtual_walls_size_y" in res.reason
        res = node.set_parameters([Parameter("virtual_walls", value=True)])[0]
        assert res.successful and node.robot.virtual_walls == ARENA
    finally:
        node.destroy_node()


def test_node_bumps_on_the_virtual_wall(ros):
    ns = "/robot_9"
    node = ControllerNode(namespace=ns, parameter_overrides=[
        Parameter("virtual_walls", value=True), Parameter("virtual_walls_center_x", value=1.0),
        Parameter("watchdog_timeout", value=3600.0), Parameter("controller.p_base", value=0.0)])
    peer = rclpy.create_node("wall_peer", namespace=ns)
    odom = peer.create_publisher(Odometry, topics.ODOM, 10)
    states = []
    peer.create_subscription(String, topics.STATE, lambda m: states.append(m.data), 10)
    spin = SpinThread(SingleThreadedExecutor(), (node, peer))
    try:
        assert node.robot.virtual_walls == VirtualWalls(1.0, 0.0, 5.0, 3.0, R)
        # both directions: a state published before the peer's subscription matched is lost
        wait(lambda: odom.get_subscription_count() > 0
             and node.pubs[topics.STATE].get_subscription_count() > 0, what="discovery")
        for x in (3.0, 3.2, 3.4):     # east touch line at 1 + 2.5 - 0.177 = 3.323
            msg = Odometry()
            msg.pose.pose.position.x = x
            msg.pose.pose.orientation.w = 1.0
            n = len(states)
            odom.publish(msg)
            wait(lambda: len(states) > n)
        assert states == ["searching", "searching", "avoiding"] and node.robot.wall_bumps == 1
    finally:
        spin.close()                      # the spin thread done before its nodes are destroyed
        node.destroy_node()
        peer.destroy_node()
