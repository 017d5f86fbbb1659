"""controller_node: one robot's Rep-Att controller as a ROS 2 node (thin).

Subscribes to the robot's sensor topics, keeps the latest of each, and on every
``odom`` message runs one control step of :class:`repatt_ros.core.robot_controller.RobotController`
(:func:`repatt_ros.core.policy.controller_step` with N = 1, the very code the fast engine runs), then publishes ``cmd_vel``, ``speaker``,
``state`` and ``requests`` (see :mod:`repatt_ros.ros.protocol`).  Positions given to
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

Virtual walls (SPEC experiment 5, a real robot in an arena drawn in odometry): with
``virtual_walls: true`` the robot treats the rectangle of ``virtual_walls_size_x`` x
``virtual_walls_size_y`` m centred on (``virtual_walls_center_x``, ``_center_y``) in
odom as walls that bump it (:mod:`repatt_ros.core.virtual_walls`); the sizes must exceed
twice robot.radius.  Off by default, and then nothing changes.
"""
from __future__ import annotations


import yaml
from geometry_msgs.msg import PoseArray, Twist
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from std_msgs.msg import Bool, Float32, Int32, String, UInt8MultiArray

from repatt_ros.ros import protocol as itf
from repatt_ros.core.params import SCHEMA, ParamError, apply_overrides, config_dir, load_params
from repatt_ros.core.robot_controller import RobotController
from repatt_ros.core.virtual_walls import PARAMETERS as WALL_PARAMETERS, walls_from_settings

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


def coerce_parameters(values: dict) -> dict:
    """Check ``values`` (name -> value) against the node's parameters and give each the
    type of its default (an int for a float parameter becomes a float); a ParamError
    names an unknown parameter or a value of the wrong type."""
    params = load_params()
    defaults = {**node_defaults(), **{k: params.get(k) for k in core_keys()},
                "use_sim_time": False}
    out = {}
    for key, value in values.items():
        if key not in defaults:
            raise ParamError(f"{key}: not a controller parameter; they are "
                             f"{', '.join(sorted(defaults))}")
        d = defaults[key]
        if isinstance(d, bool) or d is None:
            ok = isinstance(value, bool) or d is None
        elif isinstance(d, float):
            ok = isinstance(value, (int, float)) and not isinstance(value, bool)
            value = float(value) if ok else value
        elif isinstance(d, int):
            ok = isinstance(value, int) and not isinstance(value, bool)
        else:
            ok = isinstance(value, type(d))
        if not ok:
            raise ParamError(f"{key}: {value!r} is not a {type(d).__name__}")
        out[key] = value
    return out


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
        self.walls = walls_from_settings({k: self.get_parameter(k).value for k in WALL_PARAMETERS},
                                         self.params.robot.radius)
        self._reset_core()
        self.lockstep = bool(self.get_parameter("lockstep").value)
        self.pending = dict.fromkeys(LOCKSTEP_INPUTS, 0)   # lockstep: messages since the last step
        self._odom = None
        qos = 10
        self.create_subscription(
            Float32, itf.MIC_REPULSION,
            lambda m: self._set(self.robot.set_mic, m.data, None, topic=itf.MIC_REPULSION), qos)
        self.create_subscription(
            Float32, itf.MIC_ATTRACTION,
            lambda m: self._set(self.robot.set_mic, None, m.data, topic=itf.MIC_ATTRACTION), qos)
        self.create_subscription(UInt8MultiArray, itf.BUMPER, self._on_bumper, qos)
        self.create_subscription(PoseArray, itf.TARGETS, self._on_targets, qos)
        self.create_subscription(Int32, itf.CARRIED,
                                 lambda m: self._set(self.robot.set_carried, m.data, topic=itf.CARRIED),
                                 qos)
        self.create_subscription(Bool, itf.PROCESSING,
                                 lambda m: self._set(self.robot.set_processing, m.data,
                                                     topic=itf.PROCESSING), qos)
        self.create_subscription(Odometry, itf.ODOM, self._on_odom, qos)   # last: the step trigger
        self.cmd_pub = self.create_publisher(Twist, itf.CMD_VEL, qos)
        self.speaker_pub = self.create_publisher(UInt8MultiArray, itf.SPEAKER, qos)
        self.state_pub = self.create_publisher(String, itf.STATE, qos)
        self.requests_pub = self.create_publisher(UInt8MultiArray, itf.REQUESTS, qos)
        self._twist, self._state = Twist(), String()
        self._speaker, self._requests = UInt8MultiArray(), UInt8MultiArray()
        self.last_odom = self.get_clock().now()
        self.stopped = False
        self.create_timer(0.1, self._watchdog)

    @property
    def steps(self) -> int:
        """Control steps run so far."""
        return self.robot.steps

    # --- parameters --------------------------------------------------------
    def _check_parameters(self, changes):
        updates, walls = {}, {}
        for change in changes:
            if change.name in WALL_PARAMETERS:
                walls[change.name] = change.value
            elif change.name in core_keys():
                updates[change.name] = change.value
            elif change.name == "watchdog_timeout" and not (change.value > 0):
                return SetParametersResult(successful=False,
                                           reason="watchdog_timeout: must be > 0 s")
            elif change.name == "lockstep" and hasattr(self, "core"):
                return SetParametersResult(successful=False,
                                           reason="lockstep: fixed at start-up (restart the node)")
        try:
            new = apply_overrides(self.params, updates) if updates else None
            radius = (new if new is not None else self.params).robot.radius
            new_walls = walls_from_settings(
                {k: walls.get(k, self.get_parameter(k).value) for k in WALL_PARAMETERS}, radius)
        except (ParamError, ValueError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        if hasattr(self, "core"):
            self.walls = new_walls
            if new is not None:
                self.params = new
                self._reset_core()
            else:
                self.robot.virtual_walls = new_walls   # stateless: the run goes on
        return SetParametersResult(successful=True)

    def _reset_core(self):
        self.robot = RobotController(
            self.params, seed=int(self.get_parameter("seed").value),
            robot_id=int(self.get_parameter("robot_id").value),
            nest_x=float(self.get_parameter("nest_x").value),
            nest_y=float(self.get_parameter("nest_y").value), virtual_walls=self.walls)
        self.core = self.robot.core

    # --- inputs ------------------------------------------------------------
    def _set(self, setter, *values, topic=None):
        setter(*values)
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
        if len(msg.data) >= 2:
            try:
                self.robot.bumper_event(int(msg.data[0]), int(msg.data[1]))
            except ValueError as exc:
                self.get_logger().warn(str(exc))
        self._arrived(itf.BUMPER)

    def _on_targets(self, msg):
        self.robot.set_targets((p.position.x, p.position.y) for p in msg.poses)
        self._arrived(itf.TARGETS)

    def _on_odom(self, msg):
        if self.lockstep:
            self._odom = msg
            self._arrived(itf.ODOM)
        else:
            self._step(msg)

    def _step(self, msg):
        p = msg.pose.pose
        heading = itf.yaw_from_quaternion(p.orientation.z, p.orientation.w)
        self._publish(self.robot.step(p.position.x, p.position.y, heading))
        self.last_odom = self.get_clock().now()
        self.stopped = False

    # --- outputs -----------------------------------------------------------
    def _publish(self, d):
        twist = self._twist              # reused message objects (rclpy serialises on publish)
        twist.linear.x = d.linear
        twist.angular.z = d.angular
        self.cmd_pub.publish(twist)
        self._speaker.data = list(d.speaker)
        self.speaker_pub.publish(self._speaker)
        self._state.data = d.state
        self.state_pub.publish(self._state)
        self._requests.data = list(d.requests)
        self.requests_pub.publish(self._requests)

    def _watchdog(self):
        if self.lockstep:   # the world waits for our commands: silence is a pause, not a fault
            return
        timeout = float(self.get_parameter("watchdog_timeout").value)
        silent = (self.get_clock().now() - self.last_odom).nanoseconds * 1e-9
        if silent > timeout and not self.stopped:
            self.cmd_pub.publish(Twist())
            self.stopped = True
            self.get_logger().warn(f"no odometry for {silent:.2f} s: stopping (zero cmd_vel)")


def main(args=None) -> int:
    from repatt_ros.ros.node_main import run_node
    return run_node("controller_node", ControllerNode, args, {ParamError: 2})



if __name__ == "__main__":
    raise SystemExit(main())
