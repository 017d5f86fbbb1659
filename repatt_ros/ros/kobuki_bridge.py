"""kobuki_bridge: the real Kobuki driver's topics as the controller's (thin ROS 2 node).

On a Turtlebot2 the Kobuki driver (``kobuki_node``, executable ``kobuki_ros_node``)
listens on ``commands/velocity`` and publishes ``events/bumper``
(``kobuki_ros_interfaces/msg/BumperEvent``) and ``odom``.  This node connects
them to one controller_node (see :mod:`repatt_ros.ros.wire.protocol`):

============================ ============================ ===================================
from                         to                           how
============================ ============================ ===================================
``cmd_vel`` (Twist)          ``/commands/velocity``       linear.x and angular.z copied, the
                                                          rest zero; a non-finite one -> stop
``/events/bumper``           ``bumper`` (UInt8MultiArray) data = [bumper, state], LEFT=0
(BumperEvent)                                             CENTER=1 RIGHT=2, RELEASED=0 PRESSED=1
``/odom`` (Odometry)         ``odom`` (Odometry)          as it comes, or (``odom_rate`` > 0)
                                                          the latest new one at that rate
============================ ============================ ===================================

Every topic name is a parameter (config/kobuki_bridge.yaml, declared and checked
through :mod:`repatt_ros.ros.node_params`); the controller-side ones are relative, so
the bridge runs in the robot's namespace.  Parameters are validated at start-up (a bad
one: one line naming it, exit status 2) and read-only afterwards.
``kobuki_ros_interfaces`` is imported only by :func:`main`; without it the node says so
in one line and exits with status 1.

Input checks (:mod:`repatt_ros.ros.wire.input_checks`): a BumperEvent with an unknown code and
an odometry message with a non-finite pose are dropped and counted (:attr:`KobukiBridge.drops`,
per input topic parameter ``kobuki_bumper`` / ``kobuki_odom``), and the counts go out on
``/diagnostics`` once a second of the node's clock (:mod:`repatt_ros.ros.diagnostics`).

The mappings are the pure functions :func:`bumper_data` and :func:`velocity`.
:class:`KobukiBridge` takes the bumper message type as an argument (``bumper_type``,
``bumper_fields``) only so that tests can run it without the Kobuki package; on the
robot :func:`main` passes the real BumperEvent.
"""
from __future__ import annotations

import math
from operator import attrgetter
import sys
from typing import Callable, Mapping

from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.exceptions import InvalidTopicNameException
from rclpy.validate_topic_name import validate_topic_name
from std_msgs.msg import UInt8MultiArray

from repatt_ros.common.messages import message_class
from repatt_ros.core import frames
from repatt_ros.core.params import ParamError
from repatt_ros.ros.diagnostics import NodeDiagnostics
from repatt_ros.ros.node_main import print_help, run_node
from repatt_ros.ros.node_params import SchemaNode
from repatt_ros.ros.wire.input_checks import bumper_ok, DropCounts, pose_ok

NODE_NAME = "kobuki_bridge"
KOBUKI_PACKAGE = "kobuki_ros_interfaces"
INSTALL_HINT = "sudo apt install ros-jazzy-kobuki-ros-interfaces"
#: (input parameter, output parameter) of each bridged topic
TOPIC_PAIRS = (("controller_cmd_vel", "kobuki_velocity"), ("kobuki_bumper", "controller_bumper"),
               ("kobuki_odom", "controller_odom"))
TOPIC_PARAMETERS = tuple(name for pair in TOPIC_PAIRS for name in pair)


class KobukiInterfacesMissing(ImportError):
    """kobuki_ros_interfaces cannot be imported; the message says how to install it."""


# --- pure mappings ---------------------------------------------------------------
def bumper_data(bumper: int, state: int) -> list[int]:
    """Return the controller's ``bumper`` data of a Kobuki BumperEvent: ``[bumper, state]``.

    Kobuki's constants are the controller's (LEFT=0 CENTER=1 RIGHT=2, RELEASED=0
    PRESSED=1); anything else raises ValueError.
    """
    if not bumper_ok(bumper, state):
        if bumper not in frames.BUMPER_BEARING:
            raise ValueError(f"BumperEvent.bumper = {bumper!r} is not LEFT=0, CENTER=1 or RIGHT=2")
        raise ValueError(f"BumperEvent.state = {state!r} is not RELEASED=0 or PRESSED=1")
    return [int(bumper), int(state)]


def velocity(linear_x: float, angular_z: float) -> tuple[float, float]:
    """Return the Kobuki's (linear.x, angular.z) for a controller command; non-finite -> (0, 0)."""
    if not (math.isfinite(linear_x) and math.isfinite(angular_z)):
        return 0.0, 0.0
    return float(linear_x), float(angular_z)


def check_topics(values: Mapping) -> None:
    """Raise ParamError naming the first topic parameter that is not a valid ROS topic name.

    The parameters are each already checked.
    """
    for key in TOPIC_PARAMETERS:
        try:
            validate_topic_name(values[key])
        except InvalidTopicNameException as exc:   # its message spans lines: keep the reason
            reason = str(exc).splitlines()[0].removeprefix("Invalid topic name: ").rstrip(":")
            raise ParamError(f"{key}: {values[key]!r} is not a valid topic name ({reason})") from None


def load_bumper_type():
    """kobuki_ros_interfaces.msg.BumperEvent, or KobukiInterfacesMissing saying how to install it."""
    try:
        return message_class(f"{KOBUKI_PACKAGE}/msg/BumperEvent")
    except (ImportError, AttributeError):
        raise KobukiInterfacesMissing(
            f"the ROS 2 package {KOBUKI_PACKAGE} (message {KOBUKI_PACKAGE}/msg/BumperEvent) is not "
            f"installed; install it with `{INSTALL_HINT}` and source /opt/ros/jazzy/setup.bash") from None


# --- the node --------------------------------------------------------------------
class KobukiBridge(SchemaNode):
    """The bridge.

    ``bumper_type`` is the Kobuki BumperEvent class (tests: a stand-in), ``bumper_fields(msg) -> (bumper,
    state)`` reads one (default: its two fields).
    """

    def __init__(self, bumper_type, bumper_fields: Callable | None = None,
                 name: str = NODE_NAME, **kwargs):
        super().__init__(name, **kwargs)
        try:
            self.settings, self.resolved = self.declare_schema(NODE_NAME, self._resolve)
        except ParamError:
            self.destroy_node()
            raise
        self.bumper_fields = bumper_fields or attrgetter("bumper", "state")
        s, qos = self.settings, 10
        self.velocity_pub = self.create_publisher(Twist, s["kobuki_velocity"], qos)
        self.bumper_pub = self.create_publisher(UInt8MultiArray, s["controller_bumper"], qos)
        self.odom_pub = self.create_publisher(Odometry, s["controller_odom"], qos)
        self.create_subscription(Twist, s["controller_cmd_vel"], self._on_cmd_vel, qos)
        self.create_subscription(bumper_type, s["kobuki_bumper"], self._on_bumper, qos)
        self.create_subscription(Odometry, s["kobuki_odom"], self._on_odom, qos)
        self._latest_odom = None
        if s["odom_rate"] > 0.0:
            self.create_timer(1.0 / s["odom_rate"], self._forward_latest_odom)
        self.counts = dict.fromkeys(("cmd_vel", "bumper", "odom"), 0)
        self.drops = DropCounts(("kobuki_bumper", "kobuki_odom"))
        ns = self.get_namespace().strip("/")
        self.diagnostics = NodeDiagnostics(self, ns)
        self.create_timer(1.0, self._publish_diagnostics)
        r = self.resolved
        self.get_logger().info(
            f"{r['controller_cmd_vel']} -> {r['kobuki_velocity']}, {r['kobuki_bumper']} -> "
            f"{r['controller_bumper']}, {r['kobuki_odom']} -> {r['controller_odom']} "
            + (f"(at {s['odom_rate']:g} Hz)" if s["odom_rate"] > 0 else "(every message)"))

    def _resolve(self, values: Mapping) -> dict:
        """Return the topic names resolved in the node's namespace.

        ParamError for an invalid one or an input that resolves to its own output.
        """
        check_topics(values)
        resolved = {k: self.resolve_topic_name(values[k]) for k in TOPIC_PARAMETERS}
        for a, b in TOPIC_PAIRS:
            if resolved[a] == resolved[b]:
                raise ParamError(f"{a} and {b}: both resolve to {resolved[a]}; the bridge would "
                                 "feed its own output back (run it in the robot's namespace, "
                                 "e.g. -r __ns:=/robot_0, or rename one)")
        return resolved

    def _on_cmd_vel(self, msg):
        out = Twist()
        out.linear.x, out.angular.z = velocity(msg.linear.x, msg.angular.z)
        if (out.linear.x, out.angular.z) != (msg.linear.x, msg.angular.z):   # NaN != NaN too
            self.get_logger().warn(f"non-finite cmd_vel ({msg.linear.x}, {msg.angular.z}): stopping")
        self.velocity_pub.publish(out)
        self.counts["cmd_vel"] += 1

    def _on_bumper(self, msg):
        try:
            data = bumper_data(*self.bumper_fields(msg))
        except (ValueError, TypeError, IndexError) as exc:
            self.drops.drop("kobuki_bumper")
            self.get_logger().warn(f"bumper event dropped: {exc} ({self.drops.counts['kobuki_bumper']} "
                                   "so far)", throttle_duration_sec=5.0)
            return
        self.bumper_pub.publish(UInt8MultiArray(data=data))
        self.counts["bumper"] += 1

    def _on_odom(self, msg):
        p = msg.pose.pose
        if not pose_ok(p.position.x, p.position.y, p.orientation.z, p.orientation.w):
            self.drops.drop("kobuki_odom")
            self.get_logger().warn(f"odometry with a non-finite pose dropped "
                                   f"({self.drops.counts['kobuki_odom']} so far)",
                                   throttle_duration_sec=5.0)
            return
        if self.settings["odom_rate"] > 0.0:
            self._latest_odom = msg
        else:
            self.odom_pub.publish(msg)
            self.counts["odom"] += 1

    def _publish_diagnostics(self):
        self.diagnostics.publish(self.get_clock().now().nanoseconds * 1e-9, self.counts["odom"],
                                 self.drops.counts)

    def _forward_latest_odom(self):
        msg, self._latest_odom = self._latest_odom, None
        if msg is not None:   # nothing new: nothing sent (the controller's watchdog stops the robot)
            self.odom_pub.publish(msg)
            self.counts["odom"] += 1


def main(args=None) -> int:
    if print_help(NODE_NAME, args):
        return 0
    try:
        bumper_type = load_bumper_type()
    except KobukiInterfacesMissing as exc:
        print(f"{NODE_NAME}: {exc}", file=sys.stderr)
        return 1
    return run_node(NODE_NAME, lambda: KobukiBridge(bumper_type), args, {ParamError: 2})


if __name__ == "__main__":
    sys.exit(main())
