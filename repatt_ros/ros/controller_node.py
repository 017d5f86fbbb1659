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
(:data:`repatt_ros.ros.protocol.INPUTS`, in any order: a count barrier,
:class:`repatt_ros.ros.lockstep.InputCounter`, for the world node's lockstep mode, whatever
order DDS delivers the topics in); the watchdog is then off, since silence means the
world is paused, and an extra cmd_vel would break the world's barrier.  Messages are
decoded and encoded by :mod:`repatt_ros.ros.protocol` (the functions ``repatt-replay
check`` decodes a log with).

Parameters: the node's own (config/controller_node.yaml) and every Rep-Att key of
the sections robot, controller and signal plus world.nest_radius, named
``section.key`` with the defaults of config/params.yaml, declared and checked through
:mod:`repatt_ros.ros.node_params` (``ros2 param describe`` shows each one's unit and
range); a bad value is refused with a message naming it.  robot_id, seed, nest_x,
nest_y and lockstep are read-only; a change of a Rep-Att key restarts the controller
on the new values, a change of the walls or the watchdog applies at once.

Virtual walls (SPEC experiment 5, a real robot in an arena drawn in odometry): with
``virtual_walls: true`` the robot treats the rectangle of ``virtual_walls_size_x`` x
``virtual_walls_size_y`` m centred on (``virtual_walls_center_x``, ``_center_y``) in
odom as walls that bump it (:mod:`repatt_ros.core.virtual_walls`); the sizes must exceed
twice robot.radius.  Off by default, and then nothing changes.
"""
from __future__ import annotations


from repatt_ros.ros import protocol as itf
from repatt_ros.ros.node_params import CONTROLLER_KEYS, SchemaNode
from repatt_ros.ros.lockstep import InputCounter
from repatt_ros.core.params import ParamError, apply_overrides, load_params
from repatt_ros.core.robot_controller import RobotController
from repatt_ros.core.virtual_walls import PARAMETERS as WALL_PARAMETERS, walls_from_settings

#: the per-step input topics whose messages the lockstep barrier counts (the protocol's)
LOCKSTEP_INPUTS = itf.LOCKSTEP_INPUTS
#: period of the watchdog's check for silent odometry, s (wall or sim time, as the node's clock)
WATCHDOG_PERIOD_S = 0.1


class ControllerNode(SchemaNode):
    def __init__(self, name: str = "controller_node", **kwargs):
        super().__init__(name, **kwargs)
        values, (self.params, self.walls) = self.declare_schema("controller_node", self._derive,
                                                                self._apply)
        self._reset_core()
        self.lockstep = values["lockstep"]
        self.counter = InputCounter(LOCKSTEP_INPUTS)   # lockstep: messages since the last step
        self._odom = None
        qos = itf.QOS_DEPTH
        for topic in LOCKSTEP_INPUTS:                  # in the world's order: odom, the trigger, last
            callback = self._on_odom if topic == itf.ODOM else \
                (lambda m, t=topic: self._on_input(t, m))
            self.create_subscription(itf.TYPES[topic], topic, callback, qos)
        self.pubs = {t: self.create_publisher(itf.TYPES[t], t, qos) for t in itf.OUTPUTS}
        self.cmd_pub = self.pubs[itf.CMD_VEL]
        self._out = itf.new_outputs()                  # reused (rclpy serialises on publish)
        self.last_odom = self.get_clock().now()
        self.stopped = False
        self.create_timer(WATCHDOG_PERIOD_S, self._watchdog)

    @property
    def steps(self) -> int:
        """Control steps run so far."""
        return self.robot.steps

    # --- parameters --------------------------------------------------------
    def _derive(self, values: dict):
        """(Params of the core keys, the virtual walls or None); ValueError names a wall size
        not above 2 * robot.radius.  Run on every change (repatt_ros.ros.node_params)."""
        params = apply_overrides(getattr(self, "params", None) or load_params(),
                                 {k: values[k] for k in CONTROLLER_KEYS})
        walls = walls_from_settings({k: values[k] for k in WALL_PARAMETERS}, params.robot.radius)
        return params, walls

    def _apply(self, values: dict, derived, changed: set) -> None:
        self.params, self.walls = derived
        if changed.intersection(CONTROLLER_KEYS):
            self._reset_core()                       # a fresh controller on the new parameters
        else:
            self.robot.virtual_walls = self.walls    # stateless: the run goes on

    def _reset_core(self):
        self.robot = RobotController(
            self.params, seed=int(self.get_parameter("seed").value),
            robot_id=int(self.get_parameter("robot_id").value),
            nest_x=float(self.get_parameter("nest_x").value),
            nest_y=float(self.get_parameter("nest_y").value), virtual_walls=self.walls)
        self.core = self.robot.core

    # --- inputs ------------------------------------------------------------
    def _on_input(self, topic, msg):
        """A sensor message (any input but odom): decoded into the controller."""
        try:
            itf.feed(self.robot, topic, msg)
        except ValueError as exc:       # a bad bumper code: logged and ignored
            self.get_logger().warn(str(exc))
        self._arrived(topic)

    def _arrived(self, topic):
        """Lockstep: count a message of ``topic``; step once every input has one."""
        if not self.lockstep:
            return
        extra = self.counter.arrived(topic)
        if extra is None:
            return
        if extra:
            self.get_logger().warn(f"lockstep: more than one message since the last step on "
                                   f"{', '.join(extra)}; using the latest")
        self._step(self._odom)

    def _on_odom(self, msg):
        if self.lockstep:
            self._odom = msg
            self._arrived(itf.ODOM)
        else:
            self._step(msg)

    def _step(self, msg):
        self._publish(self.robot.step(*itf.decode_pose(msg)))
        self.last_odom = self.get_clock().now()
        self.stopped = False

    # --- outputs -----------------------------------------------------------
    def _publish(self, d):
        """The four outputs of decision ``d``, in :data:`repatt_ros.ros.protocol.OUTPUTS` order."""
        for topic, msg in itf.encode_decision(d, self._out).items():
            self.pubs[topic].publish(msg)

    def _watchdog(self):
        if self.lockstep:   # the world waits for our commands: silence is a pause, not a fault
            return
        timeout = float(self.get_parameter("watchdog_timeout").value)
        silent = (self.get_clock().now() - self.last_odom).nanoseconds * 1e-9
        if silent > timeout and not self.stopped:
            self.cmd_pub.publish(itf.encode_cmd_vel(0.0, 0.0))
            self.stopped = True
            self.get_logger().warn(f"no odometry for {silent:.2f} s: stopping (zero cmd_vel)")


def main(args=None) -> int:
    from repatt_ros.ros.node_main import run_node
    return run_node("controller_node", ControllerNode, args, {ParamError: 2})



if __name__ == "__main__":
    raise SystemExit(main())
