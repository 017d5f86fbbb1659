"""controller_node: one robot's Rep-Att controller as a ROS 2 node (thin).

Subscribes to the robot's sensor topics, keeps the latest of each, and on every
``odom`` message runs one control step of :func:`repatt_ros.policy.controller_step`
(N = 1, the very code the fast engine runs), then publishes ``cmd_vel``, ``speaker``,
``state`` and ``requests`` (see :mod:`repatt_ros.interfaces`).  Positions given to
the core are relative to the nest (``nest_x``, ``nest_y`` in odom).  A watchdog
publishes a zero ``cmd_vel`` when no odometry arrived for ``watchdog_timeout``
seconds, as the Kobuki driver does for commands.

With the parameter ``lockstep`` (default false) the node steps instead once it has
received, since its previous step, one message on each per-step input topic
(:data:`LOCKSTEP_INPUTS`, in any order: a count barrier for the world node's lockstep
mode, whatever order DDS delivers the topics in); the watchdog is then off, since
silence means the world is paused, and an extra cmd_vel would break the world's barrier.

Parameters: the node's own (config/controller_node.yaml) and every Rep-Att key of
the sections robot, controller and signal plus world.nest_radius, named
``section.key`` with the defaults of config/params.yaml; a bad value is refused
with a message naming it.
"""
from __future__ import annotations


import numpy as np
import rclpy
import yaml
from geometry_msgs.msg import PoseArray, Twist
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from std_msgs.msg import Bool, Float32, Int32, String, UInt8MultiArray

from repatt_ros import interfaces as itf
from repatt_ros.params import SCHEMA, ParamError, apply_overrides, config_dir, load_params
from repatt_ros.policy import (STATE_NAMES, controller_step, make_command, make_controller_state,
                               make_observation)

CORE_SECTIONS = ("robot", "controller", "signal")
CORE_EXTRA = ("world.nest_radius",)
#: the per-step input topics whose messages the lockstep barrier counts
LOCKSTEP_INPUTS = (itf.MIC_REPULSION, itf.MIC_ATTRACTION, itf.BUMPER, itf.TARGETS, itf.CARRIED,
                   itf.PROCESSING, itf.ODOM)


def node_defaults() -> dict:
    data = yaml.safe_load((config_dir() / "controller_node.yaml").read_text())
    return dict(data["controller_node"]["ros__parameters"])


def core_keys() -> list[str]:
    return [f"{s}.{k}" for s in CORE_SECTIONS for k in SCHEMA[s]] + list(CORE_EXTRA)


class ControllerNode(Node):
    def __init__(self, name: str = "controller_node", **kwargs):
        super().__init__(name, **kwargs)
        defaults = load_params()
        for key, value in node_defaults().items():
            self.declare_parameter(key, value)
        for key in core_keys():
            self.declare_parameter(key, defaults.get(key))
        self.add_on_set_parameters_callback(self._check_parameters)
        self.params = apply_overrides(defaults, {k: self.get_parameter(k).value for k in core_keys()})
        self._reset_core()
        self.latest = {"rep": 0.0, "att": 0.0, "bumper": None, "targets": [], "carried": 0,
                       "processing": False}
        self.lockstep = bool(self.get_parameter("lockstep").value)
        self.pending = dict.fromkeys(LOCKSTEP_INPUTS, 0)   # lockstep: messages since the last step
        self._odom = None
        qos = 10
        self.create_subscription(Float32, itf.MIC_REPULSION,
                                 lambda m: self._set("rep", m.data, itf.MIC_REPULSION), qos)
        self.create_subscription(Float32, itf.MIC_ATTRACTION,
                                 lambda m: self._set("att", m.data, itf.MIC_ATTRACTION), qos)
        self.create_subscription(UInt8MultiArray, itf.BUMPER, self._on_bumper, qos)
        self.create_subscription(PoseArray, itf.TARGETS, self._on_targets, qos)
        self.create_subscription(Int32, itf.CARRIED,
                                 lambda m: self._set("carried", m.data, itf.CARRIED), qos)
        self.create_subscription(Bool, itf.PROCESSING,
                                 lambda m: self._set("processing", m.data, itf.PROCESSING), qos)
        self.create_subscription(Odometry, itf.ODOM, self._on_odom, qos)   # last: the step trigger
        self.cmd_pub = self.create_publisher(Twist, itf.CMD_VEL, qos)
        self.speaker_pub = self.create_publisher(UInt8MultiArray, itf.SPEAKER, qos)
        self.state_pub = self.create_publisher(String, itf.STATE, qos)
        self.requests_pub = self.create_publisher(UInt8MultiArray, itf.REQUESTS, qos)
        self.last_odom = self.get_clock().now()
        self.stopped = False
        self.steps = 0
        self.create_timer(0.1, self._watchdog)

    # --- parameters --------------------------------------------------------
    def _check_parameters(self, changes):
        updates = {}
        for change in changes:
            if change.name in core_keys():
                updates[change.name] = change.value
            elif change.name == "watchdog_timeout" and not (change.value > 0):
                return SetParametersResult(successful=False,
                                           reason="watchdog_timeout: must be > 0 s")
            elif change.name == "lockstep" and hasattr(self, "core"):
                return SetParametersResult(successful=False,
                                           reason="lockstep: fixed at start-up (restart the node)")
        try:
            new = apply_overrides(self.params, updates) if updates else None
        except ParamError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        if new is not None and hasattr(self, "core"):
            self.params = new
            self._reset_core()
        return SetParametersResult(successful=True)

    def _reset_core(self):
        self.core = self.params.core()
        self.state = make_controller_state(1, self.core.queue)
        self.obs = make_observation(1)
        self.cmd = make_command(1)
        seed = int(self.get_parameter("seed").value)
        rid = int(self.get_parameter("robot_id").value)
        self.rng = np.random.default_rng([seed, rid])

    # --- inputs ------------------------------------------------------------
    def _set(self, key, value, topic=None):
        self.latest[key] = value
        self._arrived(topic)

    def _arrived(self, topic):
        """Lockstep: count a message of ``topic``; step once every input has one."""
        if not self.lockstep or topic is None:
            return
        self.pending[topic] += 1
        if all(self.pending.values()):
            extra = [t for t, k in self.pending.items() if k > 1]
            if extra:
                self.get_logger().warn(f"lockstep: more than one message since the last step on "
                                       f"{', '.join(extra)}; using the latest")
            self.pending = dict.fromkeys(LOCKSTEP_INPUTS, 0)
            self._step(self._odom)

    def _on_bumper(self, msg):
        if len(msg.data) >= 2 and msg.data[1] == itf.PRESSED:
            self.latest["bumper"] = int(msg.data[0])
        self._arrived(itf.BUMPER)

    def _on_targets(self, msg):
        self.latest["targets"] = [(p.position.x, p.position.y) for p in msg.poses]
        self._arrived(itf.TARGETS)

    def _on_odom(self, msg):
        if self.lockstep:
            self._odom = msg
            self._arrived(itf.ODOM)
        else:
            self._step(msg)

    def _step(self, msg):
        p = msg.pose.pose
        nx = float(self.get_parameter("nest_x").value)
        ny = float(self.get_parameter("nest_y").value)
        x, y = p.position.x - nx, p.position.y - ny
        heading = itf.yaw_from_quaternion(p.orientation.z, p.orientation.w)
        o, lt = self.obs, self.latest
        o.x[0], o.y[0], o.heading[0] = x, y, heading
        o.intensity[0, 0], o.intensity[0, 1] = lt["rep"], lt["att"]
        bumper, lt["bumper"] = lt["bumper"], None
        o.bumped[0] = bumper is not None
        o.bump_normal[0] = itf.bump_normal(bumper, heading) if bumper is not None else 0.0
        seen = lt["targets"]
        o.n_seen[0] = len(seen)
        if seen:
            bx, by = min(seen, key=lambda t: t[0] * t[0] + t[1] * t[1])
            o.target_x[0], o.target_y[0] = itf.to_odom(x, y, heading, bx, by)
        o.carried[0] = lt["carried"]
        o.processing[0] = lt["processing"]
        controller_step(self.state, o, self.cmd, self.core, self.rng)
        self.steps += 1
        self.last_odom = self.get_clock().now()
        self.stopped = False
        self._publish()

    # --- outputs -----------------------------------------------------------
    def _publish(self):
        c = self.cmd
        twist = Twist()
        twist.linear.x = float(c.linear[0])
        twist.angular.z = float(c.angular[0])
        self.cmd_pub.publish(twist)
        self.speaker_pub.publish(UInt8MultiArray(data=[int(c.speaker[0, 0]), int(c.speaker[0, 1])]))
        self.state_pub.publish(String(data=STATE_NAMES[int(c.state[0])]))
        self.requests_pub.publish(UInt8MultiArray(
            data=[int(c.pickup[0]), int(c.finish_pickup[0]), int(c.deposit[0])]))

    def _watchdog(self):
        if self.lockstep:   # the world waits for our commands: silence is a pause, not a fault
            return
        timeout = float(self.get_parameter("watchdog_timeout").value)
        silent = (self.get_clock().now() - self.last_odom).nanoseconds * 1e-9
        if silent > timeout and not self.stopped:
            self.cmd_pub.publish(Twist())
            self.stopped = True
            self.get_logger().warn(f"no odometry for {silent:.2f} s: stopping (zero cmd_vel)")


def main(args=None):
    rclpy.init(args=args)
    node = None
    try:
        node = ControllerNode()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()


if __name__ == "__main__":
    main()
