"""controller_node: one robot's Rep-Att controller as a ROS 2 node (thin).

Subscribes to the robot's sensor topics, keeps the latest of each, and on every
``odom`` message runs one control step of :class:`repatt_ros.core.robot_controller.RobotController`
(:func:`repatt_ros.core.policy.controller_step` with N = 1, the very code the fast engine runs;
lockstep nodes composed in one process step their cores in one call instead,
:mod:`repatt_ros.ros.controller_batch`, with the same decisions),
then publishes ``cmd_vel``, ``speaker``,
``state`` and ``requests`` (see :mod:`repatt_ros.ros.wire.protocol`).  Positions given to
the core are relative to the nest (``nest_x``, ``nest_y`` in odom).  A watchdog
publishes a zero ``cmd_vel`` when no odometry arrived for ``watchdog_timeout``
seconds, as the Kobuki driver does for commands.

With the parameter ``lockstep`` (default false) the node steps instead once it has
received, since its previous step, one message on each per-step input topic
(:data:`repatt_ros.ros.wire.topics.INPUTS`, in any order: a count barrier,
:class:`repatt_ros.ros.wire.lockstep.InputCounter`, for the world node's lockstep mode, whatever
order DDS delivers the topics in); the watchdog is then off, since silence means the
world is paused, and an extra cmd_vel would break the world's barrier.  Messages are
decoded and encoded by :mod:`repatt_ros.ros.wire.protocol` (the functions ``repatt-replay
check`` decodes a log with), as CDR bytes (:mod:`repatt_ros.ros.wire.cdr`: subscriptions with
``raw=True``, bytes published; the same messages on the wire as any driver's, at a
fraction of the cost of rclpy message objects).  Bytes that are not the topic's type
are dropped and counted like a bad value.

Free-running with ``wait_for_subscribers`` N (default 0: at once) the node subscribes to its
inputs only once each of its outputs has N subscribers (``repatt-turtlebot2 --sim``: 2, the
world and the recorder): a world that waits for its subscribers then starts its clock only
once the controller's every decision is heard, so the log holds them all from step 0.
Free-running, the node steps a throwaway core once before it subscribes: the first step
loads the compiled code (~0.3 s), which would otherwise overflow the input queues.

Parameters: the node's own (config/controller_node.yaml) and every Rep-Att key of
the sections robot, controller and signal plus world.nest_radius, named
``section.key``, declared and checked through :mod:`repatt_ros.ros.node_params`
(``ros2 param describe`` shows each one's unit and range).  The Rep-Att keys hold the
values of the run's Params: ``ControllerNode(params=...)`` in a process that composes
nodes (repatt-swarm, controller_group: validated once there), else the file of
``params_file`` (config/params.yaml layout, as repatt-swarm ``--processes`` writes it),
else config/params.yaml; a ``-p section.key:=value`` (a real robot's parameter file) is
checked and goes over them.  A bad value is refused with a message naming it.  robot_id,
seed, nest_x, nest_y, lockstep and params_file are read-only; a change of a Rep-Att key
restarts the controller on the new values, a change of the walls or the watchdog
applies at once.

Input checks (:mod:`repatt_ros.ros.wire.input_checks`, through :func:`repatt_ros.ros.wire.protocol.feed`):
a non-finite or negative microphone intensity, a non-finite odometry pose and an unknown
bumper code are dropped and counted, never handed to the core, which keeps its last valid
value.  In lockstep a dropped message still counts for the barrier, so the step goes on
(on a bad odometry: with the last valid pose, the odom origin before any); free-running,
a bad odometry runs no step.  The counts go out on ``/diagnostics``
(:mod:`repatt_ros.ros.diagnostics`, hardware_id ``robot_<robot_id>``): in lockstep after
the step whose odometry stamp (sim time) reaches the next whole second, so the statuses
are deterministic; free-running once a second of the node's clock.

Frames: ``frame_prefix`` (read-only, default "": a single real robot keeps the driver's
``odom`` / ``base_link``; ``repatt-swarm`` sets ``robot_<i>/``) names the frame the
odometry should come in (``<frame_prefix>odom``); a message in another frame is used all
the same, with one warning per frame.

Virtual walls (SPEC experiment 5, a real robot in an arena drawn in odometry): with
``virtual_walls: true`` the robot treats the rectangle of ``virtual_walls_size_x`` x
``virtual_walls_size_y`` m centred on (``virtual_walls_center_x``, ``_center_y``) in
odom as walls that bump it (:mod:`repatt_ros.core.virtual_walls`); the sizes must exceed
twice robot.radius.  Off by default, and then nothing changes.
"""
from __future__ import annotations

import struct
import time

from rclpy.clock import Clock, ClockType

from repatt_ros.core.params import ParamError, Params
from repatt_ros.core.robot_controller import RobotController
from repatt_ros.core.virtual_walls import PARAMETERS as WALL_PARAMETERS, walls_from_settings
from repatt_ros.ros.diagnostics import Every, NodeDiagnostics
from repatt_ros.ros.node_main import run_node
from repatt_ros.ros.node_params import CONTROLLER_KEYS, SchemaNode
from repatt_ros.ros.wire import bus_values, cdr, protocol, topics
from repatt_ros.ros.wire.cdr import CdrError
from repatt_ros.ros.wire.input_checks import DropCounts
from repatt_ros.ros.wire.local_bus import OutsideListeners
from repatt_ros.ros.wire.lockstep import InputCounter

#: the per-step input topics whose messages the lockstep barrier counts (the protocol's)
LOCKSTEP_INPUTS = topics.LOCKSTEP_INPUTS
#: period of the watchdog's check for silent odometry, s (wall or sim time, as the node's clock)
WATCHDOG_PERIOD_S = 0.1
#: s of wall time between the looks for subscribers of a node that waits for them
SUBSCRIBE_POLL_S = 0.02


class ControllerNode(SchemaNode):
    """One robot's controller; ``params``: the run's Params (None: ``params_file``'s, see the module doc)."""

    def __init__(self, name: str = "controller_node", params: Params | None = None, **kwargs):
        super().__init__(name, **kwargs)
        values, self.walls = self.declare_schema("controller_node", self._derive, self._apply,
                                                 params=params)
        self._reset_core()
        self.lockstep = values["lockstep"]
        self.counter = InputCounter(LOCKSTEP_INPUTS)   # lockstep: messages since the last step
        #: wall time (s) so far in decoding inputs ("messages_in"), the core's steps
        #: ("controllers") and publishing the decisions ("messages_out")
        self.timing = {"messages_in": 0.0, "controllers": 0.0, "messages_out": 0.0}
        self._odom = None
        self._pose = None                              # the last valid (x, y, heading) in odom
        self.drops = DropCounts(LOCKSTEP_INPUTS)       # inputs dropped by the checks
        self.odom_frame = topics.frame_ids(values["frame_prefix"])[0]
        self._warned_frames: set[str] = set()
        self.diagnostics = NodeDiagnostics(self, f"robot_{values['robot_id']}",
                                           t0_s=0.0 if self.lockstep else None)
        self._diag_due = Every()
        if not self.lockstep:
            self._warm_up()
        qos = topics.QOS_DEPTH
        self.pubs = {t: self.create_publisher(topics.TYPES[t], t, qos) for t in topics.OUTPUTS}
        self._input_subs = {}
        #: free-running: subscribers each output needs before the node subscribes to its inputs
        self.wait_for_subscribers = 0 if self.lockstep else int(values["wait_for_subscribers"])
        self._subscribe_timer = None
        if self.wait_for_subscribers:           # steady: a sim clock stands still until the world starts
            self._subscribe_timer = self.create_timer(
                SUBSCRIBE_POLL_S, self._subscribe_once_heard, clock=Clock(clock_type=ClockType.STEADY_TIME))
        else:
            self._subscribe()
        self.cmd_pub = self.pubs[topics.CMD_VEL]
        self._names = {t: p.topic_name for t, p in self.pubs.items()}   # absolute topic names
        #: with a bus: which outputs a subscriber outside the process listens to (refreshed)
        self.outside = OutsideListeners(self.pubs)
        self.batch = None                # a LockstepBatch of this process's nodes, or None
        #: f(topic, cdr bytes) called with every decision message as it is published (a
        #: recorder in this process, :mod:`repatt_ros.tools.swarm.recording`), or None
        self.tap = None
        self.bus = None                  # a LocalBus to the world of this process (attach_bus)
        self.last_odom = self.get_clock().now()
        self.stopped = False
        self.create_timer(WATCHDOG_PERIOD_S, self._watchdog)
        if not self.lockstep:      # a robot or its rehearsal: one line saying it is up
            self.get_logger().info(
                f"robot_{values['robot_id']}: {self.params.controller.variant}, free-running (a step "
                f"per odom), virtual walls {'off' if self.walls is None else 'on'}; waiting for "
                + (f"{self.wait_for_subscribers} subscribers on each output, then " if
                   self.wait_for_subscribers else "") + "odom")

    @property
    def steps(self) -> int:
        """Control steps run so far."""
        return self.robot.steps

    def _subscribe(self) -> None:
        """Subscribe to the inputs (CDR bytes), in the world's order: odom, the trigger, last."""
        qos = topics.QOS_DEPTH
        for topic in LOCKSTEP_INPUTS:
            callback = self._on_odom if topic == topics.ODOM else \
                (lambda m, t=topic: self._on_input(t, m))
            self._input_subs[topic] = self.create_subscription(
                topics.TYPES[topic], topic, callback, qos, raw=True)

    def _subscribe_once_heard(self) -> None:
        """Subscribe once every output has :attr:`wait_for_subscribers` subscribers (polled).

        A world that waits for its subscribers (``wait_for_subscribers``) then starts only
        once this controller's every decision is heard (by the world and a recorder).
        """
        if all(p.get_subscription_count() >= self.wait_for_subscribers for p in self.pubs.values()):
            self.destroy_timer(self._subscribe_timer)
            self._subscribe_timer = None
            self._subscribe()

    def _warm_up(self) -> None:
        """Step a throwaway core once, before subscribing: the first step loads the compiled code.

        That takes ~0.3 s; free-running, the odometry meanwhile would overflow the input
        queues (depth :data:`repatt_ros.ros.wire.topics.QOS_DEPTH`) and the controller would
        start by dropping steps.  The node's own core and random stream are untouched.
        """
        RobotController(self.params).step(0.0, 0.0, 0.0)

    # --- parameters --------------------------------------------------------
    def _derive(self, values: dict):
        """Return the virtual walls or None.

        ValueError names a wall size not above 2 * robot.radius.  Run on every change
        (repatt_ros.ros.node_params, which keeps :attr:`params` up to date).
        """
        return walls_from_settings({k: values[k] for k in WALL_PARAMETERS}, values["robot.radius"])

    def _apply(self, values: dict, derived, changed: set) -> None:
        self.walls = derived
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
        """Check and decode a sensor message (any input but odom) into the controller.

        A bad value is dropped and counted; the lockstep barrier counts the message either way.
        """
        t0 = time.perf_counter()
        try:
            ok = bus_values.feed_any(self.robot, topic, msg)     # CDR bytes, or a value by the bus
        except (CdrError, struct.error):            # not the message type's bytes
            ok = False
        self.timing["messages_in"] += time.perf_counter() - t0
        if not ok:
            self._dropped(topic)
        self._arrived(topic)

    def _dropped(self, topic):
        self.drops.drop(topic)
        self.get_logger().warn(f"{topic}: dropped a non-finite or out-of-range value "
                               f"({self.drops.counts[topic]} so far)", throttle_duration_sec=5.0)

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
            self._arrived(topics.ODOM)
        else:
            self._step(msg)

    def _step(self, msg):
        """One control step on odometry ``msg`` (CDR bytes; lockstep: also when its pose was dropped)."""
        try:
            frame, pose = bus_values.odom_pose(msg)
        except (CdrError, struct.error):            # not an Odometry's bytes
            frame, pose = self.odom_frame, None
        if pose is None:
            self._dropped(topics.ODOM)
            if not self.lockstep:
                return                      # free-running: no step; the watchdog keeps count
            pose = self._pose or (0.0, 0.0, 0.0)
        else:
            self._pose = pose
        if frame != self.odom_frame and frame not in self._warned_frames:
            self._warned_frames.add(frame)
            self.get_logger().warn(f"odom in frame {frame!r}, expected "
                                   f"{self.odom_frame!r} (parameter frame_prefix); using it")
        t0 = time.perf_counter()
        batch = self.batch
        if batch is not None and batch.takes(self):     # the core steps once for the batch
            self.robot.prepare(*pose)
            self.timing["controllers"] += time.perf_counter() - t0
            batch.ready(self, msg, pose)                # may finish every node's step
            return
        d = self.robot.step(*pose)
        self.timing["controllers"] += time.perf_counter() - t0
        self.finish_step(d, msg)

    def finish_step(self, d, msg) -> None:
        """Publish decision ``d`` of the step on odometry ``msg`` (CDR bytes); the step's status."""
        t1 = time.perf_counter()
        self._publish(d)
        self.timing["messages_out"] += time.perf_counter() - t1
        self.stopped = False
        if not self.lockstep:               # the watchdog's (lockstep: off)
            self.last_odom = self.get_clock().now()
        if self.lockstep:                   # sim time of the step: deterministic statuses
            t_ns = bus_values.odom_stamp_ns(msg)
            if self._diag_due.due(t_ns):
                self.diagnostics.publish(t_ns * 1e-9, self.steps, self.drops.counts,
                                         stamp=protocol.stamp_ns(t_ns))

    # --- outputs -----------------------------------------------------------
    def _publish(self, d):
        """Publish the four outputs of decision ``d``, in :data:`topics.OUTPUTS` order."""
        tap, bus, names = self.tap, self.bus, self._names
        outside = self.outside.listened() if bus is not None else None
        if bus is not None:                         # the world takes the decoded values by the bus
            for topic, value in bus_values.decision_bus_values(d):
                bus.publish(names[topic], value)
            if tap is None and not outside:
                return                              # nobody needs the bytes
        for topic, raw in protocol.decision_cdr(d):      # a recorder, DDS (outside listeners or no bus)
            if bus is None or topic in outside:
                self.pubs[topic].publish(raw)
            if tap is not None:
                tap(names[topic], raw)

    def attach_bus(self, bus) -> None:
        """Take the inputs from ``bus`` (a LocalBus of this process) instead of DDS, and send there.

        See :meth:`repatt_ros.ros.world_node.WorldNode.attach_local`; the outputs still go
        out on DDS whenever a subscriber outside the process listens.
        """
        self.bus = bus
        for sub in self._input_subs.values():
            name, callback = sub.topic_name, sub.callback
            self.destroy_subscription(sub)
            bus.subscribe(name, callback)
        self._input_subs = {}

    def tapped_topics(self) -> list[str]:
        """Return the topics whose every message goes to :attr:`tap` (the four decisions; absolute names)."""
        return [self._names[t] for t in topics.OUTPUTS]

    def _watchdog(self):
        if self.lockstep:   # the world waits for our commands: silence is a pause, not a fault
            return
        now_ns = self.get_clock().now().nanoseconds
        if self._diag_due.due(now_ns):     # free-running: once a second of the node's clock
            self.diagnostics.publish(now_ns * 1e-9, self.steps, self.drops.counts)
        timeout = float(self.get_parameter("watchdog_timeout").value)
        silent = (self.get_clock().now() - self.last_odom).nanoseconds * 1e-9
        if silent > timeout and not self.stopped:
            self.cmd_pub.publish(cdr.twist(0.0, 0.0))
            self.stopped = True
            self.get_logger().warn(f"no odometry for {silent:.2f} s: stopping (zero cmd_vel)")


def main(args=None) -> int:
    return run_node("controller_node", ControllerNode, args, {ParamError: 2})


if __name__ == "__main__":
    raise SystemExit(main())
