"""world_node: the pybullet arena (:class:`sim_world.bullet.world.BulletWorld`) as a ROS 2 node.

Every control step the node publishes, per robot i under ``/robot_<i>/`` (see
:mod:`repatt_ros.ros.wire.protocol`): ``mic/repulsion``, ``mic/attraction``, ``bumper``,
``targets`` (in ``robot_<i>/base_link``), ``carried``, ``processing`` and, last, ``odom``
(frame ``robot_<i>/odom``, which coincides with the world frame ``world``, nest at the
origin; child ``robot_<i>/base_link``; stamps are sim time); then ``/clock`` and
``/world/delivered``, and every ``markers_period`` s of sim time ``/world/markers``
(visualization_msgs/MarkerArray in the fixed frame ``world``: arena, nest, static sources,
ground targets, robots coloured by state, each robot's marker at its pose in ``world``; for
Foxglove; built by :mod:`repatt_ros.ros.markers`).  The static markers (arena, nest,
sources) also go out once, at construction, on ``/world/arena_markers``, transient-local,
so a viewer that connects late gets them.  It subscribes to every robot's ``cmd_vel``,
``speaker``, ``state`` and ``requests`` and turns them into the
:class:`repatt_ros.core.policy.Command` of :meth:`BulletWorld.step`.  Every message is
encoded and decoded by :mod:`repatt_ros.ros.wire.protocol`, the per-step ones as CDR bytes
(:mod:`repatt_ros.ros.wire.cdr`: published as bytes, subscribed with ``raw=True``; the same messages
on the wire, without building rclpy message objects); the node composes the world, the
barrier (:mod:`repatt_ros.ros.wire.lockstep`), the codec and the markers.

Lockstep (parameter ``lockstep``, default true)
===============================================
Step 0's observation is published once every robot is connected (each of its
output topics has a subscriber and each input topic a publisher).  The world then
advances from step k to k+1 only when it has received, for every robot, one message
of step k on each of the four command topics (a count barrier: a lockstep
controller publishes one of each per observation).  Messages are queued per robot and
topic, so their arrival order does not matter, and the run is deterministic: the same
parameters and seeds give the same poses step by step.  When the barrier (or the
connection of every robot) is not met within ``step_timeout`` s of wall time, the
node logs the laggards (robots and their missing topics), keeps them in
:attr:`WorldNode.laggards` and keeps waiting, logging again every ``step_timeout``
s; with ``fail_on_timeout`` it raises :class:`LockstepTimeout` instead.  In lockstep a
``bumper`` message is published every step, so the per-step count is fixed: ``[side,
PRESSED]`` for a bumper that went down during the last step (a press event, as
the Kobuki reports: a bumper held down is not reported again) (the highest code when several
were, the one a per-bumper stream would leave the controller with), ``[CENTER,
RELEASED]`` when none was.

``realtime: true`` paces the steps to the wall clock at ``robot.control_rate``
(40 Hz); without lockstep the world steps on that clock with the latest commands
(none yet: standing still) and publishes one ``bumper`` message per pressed bumper.
Free-running, a watchdog stops a robot whose controller went silent: a robot that got
no ``cmd_vel`` for ``cmd_vel_timeout`` s of sim time (default 0.5 s = 20 steps; 0: off)
drives on zero velocity (speaker and state as last sent) until the next ``cmd_vel``, as
the Kobuki driver does with ``cmd_vel_timeout_sec``; so a controller process that dies
and is started again mid-run leaves its robot standing meanwhile and then drives it
again (the world needs no handshake after step 0; :attr:`WorldNode.watchdog` logs the
stops and resumptions in steps).

The world node is the clock: it publishes ``/clock`` (sim time = steps x 1/40 s) and
stamps every message with it, while its own timer (start-up, pacing, timeouts) runs on
the wall clock, so it must not itself run with ``use_sim_time``; every other node of a
swarm does (``repatt-swarm`` sets it).

Start-up: the world waits until every robot is connected (free-running too: its clock stays
at 0 meanwhile); with ``wait_for_subscribers`` N (default 0: one subscriber each, two with a
recorder of repatt-swarm) until every robot output topic (``odom`` ...) has N subscribers and
``/clock``, ``/world/delivered`` and ``/world/markers`` N - 1 (a rehearsal of
``repatt-turtlebot2 --sim``: 2, the controller and the recorder, so that the log starts at
step 0 and ``repatt-replay check`` re-runs the controller from its start).  In lockstep, when no new
connection (a peer matched on one more robot topic) came for ``connect_timeout`` s of wall
time (default 60, counted from the last new one, so a slow start of many processes is not
cut off) while some are still missing, the node logs the robots that never came and
``main`` exits 1 (:attr:`WorldNode.failed` says why).  ``world_node --help`` prints the
parameters (:func:`repatt_ros.ros.node_params.help_text`) and exits 0 without building a
world.

Diagnostics (:mod:`repatt_ros.ros.diagnostics`): one status on ``/diagnostics`` per second
of sim time (every 40 steps; deterministic in lockstep), and while the world waits for
connections or commands once per second of wall time naming the laggards; the node also
collects the statuses of the controllers (:attr:`WorldNode.diagnostics_in`, the swarm
summary's ``dropped_inputs``).

Parameters: the node's own (config/world_node.yaml) and the world's shape
``robots``, ``targets``, ``world_size``, ``distribution``, ``variant``, ``comm``,
``queue``, ``seed`` (:data:`repatt_ros.ros.node_params.WORLD_FLAGS`, named as
repatt-swarm's flags of world.robots ...).  The world runs on one Params: the run's,
handed over whole by the process that starts the node (``WorldNode(params=...)``,
repatt-swarm: validated once there), else config/params.yaml then the file of
``params_file`` (config/params.yaml layout, complete or partial: a run's params file, a
fitted sound model), which reaches every key (a static sound source, the start pose);
the world's shape parameters hold its values, and a ``-p robots:=8`` goes over them.
All are declared and checked through :mod:`repatt_ros.ros.node_params` (``ros2 param
describe`` shows each one's unit and range) and read-only once the node runs.  A bad
value is refused with a message naming it (``parameter robots: world.robots: 0 is out of
range ...``).
"""
from __future__ import annotations

import time

from builtin_interfaces.msg import Time
import numpy as np
import rclpy
from rclpy.executors import SingleThreadedExecutor
from visualization_msgs.msg import MarkerArray

from repatt_ros.core.params import ParamError, Params, state_colors
from repatt_ros.core.policy import make_command
from repatt_ros.ros.cmd_vel_watchdog import CmdVelWatchdog  # noqa: F401 - part of the node's API
from repatt_ros.ros.diagnostics import DiagnosticsCollector, Every, NodeDiagnostics
from repatt_ros.ros.markers import static_markers, world_markers
from repatt_ros.ros.node_main import run_node
from repatt_ros.ros.node_params import SchemaNode
from repatt_ros.ros.wire import bus_values, cdr, protocol, topics
from repatt_ros.ros.wire.local_bus import OutsideListeners
from repatt_ros.ros.wire.lockstep import CommandBarrier, describe_laggards, LockstepTimeout
from sim_world.bullet.world import BulletWorld

#: the world's side of the protocol: it publishes every robot's inputs and subscribes to its
#: outputs (names kept for repatt-swarm and the tests; the protocol is the source)
OUTPUTS, OUTPUT_TYPES = topics.INPUTS, topics.INPUT_TYPES
INPUTS, INPUT_TYPES = topics.OUTPUTS, topics.OUTPUT_TYPES
CLOCK_TOPIC, DELIVERED_TOPIC, MARKERS_TOPIC = topics.CLOCK_TOPIC, topics.DELIVERED_TOPIC, topics.MARKERS_TOPIC
#: timer period of a lockstep world that is not paced (s of wall time): how often it looks
#: for the start-up connections and for timeouts (a complete barrier steps at once)
LOCKSTEP_POLL_S = 0.02
#: timer ticks per control period of a paced world (realtime or free-running)
PACING_TICKS = 5
#: s of wall time between the statuses of a waiting world
WAITING_DIAGNOSTICS_S = 1.0


class ConnectTimeout(LockstepTimeout):
    """No new controller connected for ``connect_timeout`` s while some robots are missing."""


class WorldNode(SchemaNode):
    """The world; ``params``: the run's Params (None: ``params_file``'s, see the module doc)."""

    def __init__(self, name: str = "world_node", params: Params | None = None, **kwargs):
        super().__init__(name, **kwargs)
        own, _ = self.declare_schema("world_node", params=params)   # all read-only; self.params
        self.step_timeout = float(own["step_timeout"])
        self.realtime = own["realtime"]
        self.lockstep = own["lockstep"]
        self.fail_on_timeout = own["fail_on_timeout"]
        self.max_steps = int(own["max_steps"])
        #: subscribers every robot output needs before step 0, at least (0: as expected_subscribers)
        self.wait_for_subscribers = int(own["wait_for_subscribers"])
        self.world = BulletWorld(self.params, seed=self.params.run.seed)
        self.dt = self.world.p.dt
        self.watchdog = CmdVelWatchdog(self.world.n_robots, own["cmd_vel_timeout"], self.dt)
        self.colors = state_colors(self.params)     # of the robots in the markers
        n = self.world.n_robots
        qos = topics.QOS_DEPTH
        self.pubs, self.subs = [], []
        for i in range(n):
            self.pubs.append({t: self.create_publisher(m, topics.robot_topic(i, t), qos)
                              for t, m in zip(OUTPUTS, OUTPUT_TYPES)})
            self.subs.append({t: self.create_subscription(      # CDR bytes (repatt_ros.ros.wire.cdr)
                m, topics.robot_topic(i, t), lambda msg, i=i, t=t: self._on_command(i, t, msg), qos,
                raw=True) for t, m in zip(INPUTS, INPUT_TYPES)})
        types = topics.WORLD_TYPES
        self.clock_pub = self.create_publisher(types[CLOCK_TOPIC], CLOCK_TOPIC, qos)
        self.delivered_pub = self.create_publisher(types[DELIVERED_TOPIC], DELIVERED_TOPIC, qos)
        self.markers_pub = self.create_publisher(types[MARKERS_TOPIC], MARKERS_TOPIC, qos)
        self.markers_every = (max(1, int(round(own["markers_period"] / self.dt)))
                              if own["markers_period"] > 0 else 0)   # steps between markers
        self.arena_pub = self.create_publisher(types[MARKERS_TOPIC], topics.ARENA_MARKERS_TOPIC,
                                               topics.latched_qos())
        self.arena_pub.publish(static_markers(self.world, protocol.stamp(0.0)))   # kept for late viewers
        self.connect_timeout = float(own["connect_timeout"])
        self._connect_missing: int | None = None   # robot topics without a peer at the last look
        self._connect_since = time.monotonic()     # the last new connection
        self.diagnostics = NodeDiagnostics(self, laggards=True, t0_s=0.0)   # sim time
        self.diagnostics_in = DiagnosticsCollector(self)       # the controllers' statuses
        self._diag_due = Every()
        self._diag_wall = 0.0                       # wall time of the last waiting status
        self.barrier = CommandBarrier(n, INPUTS)                        # lockstep queues
        #: wall time (s) of the node's parts of the steps so far: "observe" (the world's
        #: observation), "messages_out" (encoding and publishing it), "messages_in" (queueing
        #: and decoding the commands); the physics' own are in ``world.timing``
        self.timing = {"observe": 0.0, "messages_out": 0.0, "messages_in": 0.0}
        self._odom_cdr = [cdr.OdometryTemplate(*topics.frame_ids(topics.robot_frame_prefix(i)))
                          for i in range(n)]                            # filled per step
        self._topic_names = [{t: topics.robot_topic(i, t) for t in OUTPUTS} for i in range(n)]
        #: with a bus: the robot outputs (i, topic) a subscriber outside the process listens to
        self.outside = OutsideListeners({(i, t): p for i, pubs in enumerate(self.pubs)
                                         for t, p in pubs.items()})
        #: f(topic, cdr bytes) called with every per-step message as it is published (a
        #: recorder in this process: :mod:`repatt_ros.tools.swarm.recording`), or None
        self.tap = None
        self.bus = None                  # a LocalBus to robots of this process (attach_local)
        self.local_robots: set[int] = set()
        # a step whose last command came by the bus starts from the executor, at once: a
        # timer re-armed then (rclpy's EventsExecutor has no guard conditions)
        self._advance_timer = self.create_timer(1e-6, self._advance_now)
        self._advance_timer.cancel()
        self.latest = [dict.fromkeys(INPUTS) for _ in range(n)]         # free-running
        self.cmd = make_command(n)
        self.started = False
        self.done = False
        #: subscribers every robot output needs before step 0 (2 with a recorder listening)
        self.expected_subscribers = 1
        self.delivered_series: list[tuple[float, int]] = []   # (sim time s, delivered) at changes
        self.sent = 0          # messages published
        #: messages published per topic (full names; the observations counted once per robot
        #: and topic whichever way they went: DDS, the local bus)
        self.published: dict[str, int] = {topics.ARENA_MARKERS_TOPIC: 1}
        self.received = 0      # command messages consumed by steps
        self.laggards: dict[int, list[str]] = {}   # robot -> missing topics, at the last report
        self.failed: str | None = None
        self._wait_since = time.monotonic()
        self._next_report = self._wait_since + self.step_timeout
        self._due = 0.0
        period = (self.dt / PACING_TICKS if (self.realtime or not self.lockstep)
                  else LOCKSTEP_POLL_S)
        self.timer = self.create_timer(period, self.try_advance)

    # ------------------------------------------------------------------ inputs
    def _on_command(self, i: int, topic: str, msg) -> None:
        if self.lockstep:
            t0 = time.perf_counter()
            ready = self.barrier.put(i, topic, msg)
            self.timing["messages_in"] += time.perf_counter() - t0
            if ready:                              # the last missing message of the step
                self.try_advance()
        else:
            self.latest[i][topic] = msg
            if topic == topics.CMD_VEL and self.watchdog.heard(i, self.world.steps):
                self.get_logger().info(f"robot_{i}: cmd_vel again at step {self.world.steps}")

    def unconnected(self) -> dict[int, list[str]]:
        """Robot -> topics without a peer yet (outputs without subscriber, inputs without publisher)."""
        out = {}
        k = max(self.expected_subscribers, self.wait_for_subscribers)
        tapped = self.tap is not None      # a recorder in this process takes them at publish
        if k > 1:    # a recorder: the world topics it subscribes to need it too
            world_pubs = (self.markers_pub,) if tapped else (self.clock_pub, self.delivered_pub,
                                                             self.markers_pub)
            miss = [p.topic_name for p in world_pubs if p.get_subscription_count() < k - 1]
            if miss:
                out[-1] = miss
        k_robot = 1 if tapped else k
        for i in range(self.world.n_robots):
            if i in self.local_robots:       # its controller takes and sends by the bus
                continue
            miss = [t for t, p in self.pubs[i].items() if p.get_subscription_count() < k_robot]
            miss += [t for t, s in self.subs[i].items() if s.get_publisher_count() < 1]
            if miss:
                out[i] = miss
        return out

    def attach_local(self, i: int, controller, bus) -> None:
        """Exchange robot ``i``'s messages with ``controller`` (a node of this process) through ``bus``.

        ``bus``: a :class:`repatt_ros.ros.wire.local_bus.LocalBus`.  The world's DDS subscriptions
        to robot i's commands and the controller's to its inputs are replaced by the bus's
        deliveries; each side still publishes on DDS whenever a subscriber outside the
        process listens.  A step whose commands came by the bus is started from the
        executor (a one-shot timer), not from inside the delivery.
        """
        self.bus = bus
        self.local_robots.add(i)
        for sub in self.subs[i].values():
            self.destroy_subscription(sub)
        self.subs[i] = {}
        for t in INPUTS:
            bus.subscribe(topics.robot_topic(i, t), lambda raw, t=t: self._on_local_command(i, t, raw))
        controller.attach_bus(bus)

    def _on_local_command(self, i: int, topic: str, raw: bytes) -> None:
        t0 = time.perf_counter()
        ready = self.barrier.put(i, topic, raw)
        self.timing["messages_in"] += time.perf_counter() - t0
        if ready:                     # step from the executor, not inside the bus's delivery
            self._advance_timer.reset()

    def _advance_now(self) -> None:
        self._advance_timer.cancel()
        self.try_advance()

    def tapped_topics(self) -> list[str]:
        """Return the topics whose every message goes to :attr:`tap` (per step, /clock, delivered)."""
        return [CLOCK_TOPIC, DELIVERED_TOPIC] + [name for names in self._topic_names
                                                 for name in names.values()]

    def missing(self) -> dict[int, list[str]]:
        """Lockstep: robot -> command topics of the current step not received yet."""
        return self.barrier.missing()

    # ------------------------------------------------------------------ the loop
    def try_advance(self) -> bool:
        """Start, or advance one step if the barrier (and the wall clock) allows; True if it did."""
        if self.done or self.failed:
            return False
        now = time.monotonic()
        if not self.started:
            waiting = self.unconnected()
            if waiting:
                self._waiting(waiting, now, "not connected")
                if self.lockstep:
                    self._check_connect_timeout(waiting, now)
                return False
            self.started = True
            if self.wait_for_subscribers:          # a rehearsal: say when its clock starts
                self.get_logger().info(f"every robot topic has {self.wait_for_subscribers} "
                                       "subscribers: the clock starts (step 0)")
            self._publish_observation()
            self._restart_wait(now)
            return True
        if self.max_steps and self.world.steps >= self.max_steps:
            self.done = True
            return False
        if self.realtime or not self.lockstep:
            if now < self._due:
                return False
        if self.lockstep:
            if not self.barrier.ready:
                self._waiting(self.missing, now, "no commands")
                return False
            commands = self.barrier.pop()
        else:
            for i in self.watchdog.expired(self.world.steps):
                self.latest[i][topics.CMD_VEL] = None      # stand still until the next cmd_vel
                self.get_logger().warn(
                    f"robot_{i}: no cmd_vel for {self.watchdog.timeout_steps} steps "
                    f"(cmd_vel_timeout {self.watchdog.timeout_s:g} s) at step {self.world.steps}: "
                    "stopping its wheels")
            commands = self.latest
        self._step(commands)
        self._restart_wait(now)
        return True

    def _check_connect_timeout(self, waiting: dict, now: float) -> None:
        """Fail when no robot topic found a peer for ``connect_timeout`` s.

        Only while ``waiting`` ({robot: topics}) is not empty; sets :attr:`failed`, which
        ``main`` turns into a :class:`ConnectTimeout` (exit 1).
        """
        missing = sum(len(v) for v in waiting.values())
        if self._connect_missing is None or missing < self._connect_missing:
            self._connect_since = now              # a new connection: the clock starts again
        self._connect_missing = missing
        if now - self._connect_since < self.connect_timeout:
            return
        per_robot = len(OUTPUTS) + len(INPUTS)
        never = [i for i, ts in waiting.items() if i >= 0 and len(ts) == per_robot]
        partial = {i: ts for i, ts in waiting.items() if i not in never}
        msg = (f"no new controller connected for {self.connect_timeout:g} s (connect_timeout); "
               f"{len(never)} of {self.world.n_robots} robots never came: "
               f"{', '.join(f'robot_{i}' for i in never) or 'none'}")
        if partial:
            msg += f"; partly connected: {describe_laggards(partial)}"
        self.failed = msg
        self.timer.cancel()
        self.get_logger().error(msg)

    def _restart_wait(self, now: float) -> None:
        self.laggards = {}
        self._wait_since = now
        self._next_report = now + self.step_timeout
        self._due = (self._due if self.started and self._due else now) + self.dt
        if self._due < now - self.dt:      # fell behind by more than a step: do not rush to catch up
            self._due = now + self.dt

    def _waiting(self, waiting, now: float, what: str) -> None:
        """Report (or with fail_on_timeout raise) once per step_timeout.

        ``waiting`` is the {robot: topics} dict or a function giving it; a status on /diagnostics once per
        :data:`WAITING_DIAGNOSTICS_S` of waiting.
        """
        if now - self._wait_since >= WAITING_DIAGNOSTICS_S <= now - self._diag_wall:
            waiting = waiting() if callable(waiting) else waiting
            self._diag_wall = now
            self._publish_diagnostics(describe_laggards(waiting))
        if now < self._next_report:
            return
        if callable(waiting):
            waiting = waiting()
        self.laggards = waiting
        msg = (f"step {self.world.steps}: {what} after {now - self._wait_since:.1f} s "
               f"(step_timeout {self.step_timeout:g} s) from {describe_laggards(waiting)}")
        self._next_report = now + self.step_timeout
        if self.fail_on_timeout:
            self.failed = msg
            self.timer.cancel()
            self.get_logger().error(msg + "; stopping (fail_on_timeout)")
            raise LockstepTimeout(msg)
        self.get_logger().warn(msg + "; still waiting")

    def _step(self, commands) -> None:
        """One world step with ``commands`` ([{topic: msg or None}] per robot, :data:`INPUTS`)."""
        c = self.cmd
        t0 = time.perf_counter()
        for i, got in enumerate(commands):
            bus_values.decode_commands_any(c, i, got)       # CDR bytes or, by the bus, values
            if not self.lockstep:   # requests are one-shot
                self.latest[i][topics.REQUESTS] = None
        self.timing["messages_in"] += time.perf_counter() - t0
        before = self.world.delivered
        self.world.step(c)
        self.world.check_conservation()
        if self.world.delivered != before:
            self.delivered_series.append((round(self.world.time, 9), int(self.world.delivered)))
        self.received += len(commands) * len(INPUTS)
        self._publish_observation()
        if self._diag_due.due(self._sim_ns()):     # once per s of sim time: deterministic
            self._publish_diagnostics("")

    def _sim_ns(self) -> int:
        return int(round(self.world.steps * self.dt * 1e9))

    def _count(self, topic: str, n: int = 1) -> None:
        self.published[topic] = self.published.get(topic, 0) + n

    def _publish_diagnostics(self, laggards: str) -> None:
        """Publish the world's status: its steps, rates and ``laggards`` (robots it waits for)."""
        self._count("/diagnostics")
        self.diagnostics.publish(self._sim_ns() * 1e-9, self.world.steps, {}, laggards,
                                 stamp=self.stamp())

    def dropped_inputs(self) -> dict[str, int]:
        """Return {robot_<i>: input messages its controller dropped}.

        From the controllers' latest /diagnostics statuses; every robot of the world listed,
        0 without a status.
        """
        got = self.diagnostics_in.dropped_by_robot()
        return {f"robot_{i}": got.get(f"robot_{i}", 0) for i in range(self.world.n_robots)}

    # ------------------------------------------------------------------ outputs
    def stamp(self) -> Time:
        """Sim time of the current step (steps x dt)."""
        return protocol.stamp(self.world.steps * self.dt)

    def _publish_observation(self) -> None:
        """Every robot's observation (:func:`repatt_ros.ros.wire.protocol.observation_messages`).

        Then /world/delivered; /clock first; the markers every ``markers_every`` steps while a
        subscriber listens (a MarkerArray of every target and robot takes ms to build in Python;
        with no subscriber DDS would deliver it to nobody).
        """
        w = self.world
        t0 = time.perf_counter()
        obs = w.observe()
        t1 = time.perf_counter()
        stamp_ns = self._sim_ns()
        tap = self.tap
        clock = cdr.clock(stamp_ns)
        self.clock_pub.publish(clock)
        count = self._count
        count(CLOCK_TOPIC)
        if tap is not None:
            tap(CLOCK_TOPIC, clock)
        sent = 2
        bus, local = self.bus, self.local_robots
        outside = self.outside.listened() if bus is not None else frozenset()
        heard = {i for i, _ in outside}                  # robots with a topic listened from outside
        for i, pubs in enumerate(self.pubs):
            names = self._topic_names[i]
            if i in local:                   # its controller takes the decoded values by the bus
                values = bus_values.observation_values(obs, i, stamp_ns, self._odom_cdr[i].frame_id,
                                                       self.lockstep)
                for topic, value in values:
                    bus.publish(names[topic], value)
                    count(names[topic])
                sent += len(values)
                if tap is None and i not in heard:
                    continue                 # nobody needs this robot's bytes
            msgs = protocol.observation_cdr(obs, i, stamp_ns, w.velocity(i), self._odom_cdr[i], self.lockstep)
            for topic, raw in msgs:          # the bytes: a recorder, DDS (outside listeners)
                if i not in local:
                    count(names[topic])
                if i not in local or (i, topic) in outside:
                    pubs[topic].publish(raw)
                if tap is not None:
                    tap(names[topic], raw)
            if i not in local:
                sent += len(msgs)
        delivered = cdr.int32(int(w.delivered))
        self.delivered_pub.publish(delivered)
        count(DELIVERED_TOPIC)
        if tap is not None:
            tap(DELIVERED_TOPIC, delivered)
        self.timing["observe"] += t1 - t0
        self.timing["messages_out"] += time.perf_counter() - t1
        self.sent += sent
        if self.markers_every and w.steps % self.markers_every == 0 and \
                self.markers_pub.get_subscription_count():       # built only for a viewer or recorder
            self.markers_pub.publish(self.markers(obs, self.stamp()))
            count(MARKERS_TOPIC)
            self.sent += 1
        if bus is not None:              # the robots of this process take their observations now
            bus.pump()

    def markers(self, obs, stamp: Time) -> MarkerArray:
        """/world/markers of the world now.

        Robots at ``obs`` in their commanded state (:func:`repatt_ros.ros.markers.world_markers`).
        """
        return world_markers(self.world, obs.x, obs.y, self.cmd.state, self.colors, stamp, obs.yaw)

    def poses(self) -> np.ndarray:
        """Return float [n, 3]: x m, y m, yaw rad of every robot (world frame = odom)."""
        return self.world.poses()

    def destroy_node(self):
        try:
            self.world.close()
        finally:
            super().destroy_node()


def spin_until_failed(node: WorldNode) -> None:
    """Spin ``node`` until shutdown; raise :class:`ConnectTimeout` once it failed to connect."""
    executor = SingleThreadedExecutor()     # what rclpy.spin uses, kept across calls
    executor.add_node(node)
    while rclpy.ok() and not node.failed:
        executor.spin_once(timeout_sec=0.1)
    if node.failed:
        raise ConnectTimeout(node.failed)


def main(args=None) -> int:
    # LockstepTimeout: the node has already logged the laggards or the robots that never came
    return run_node("world_node", WorldNode, args, {ParamError: 2, LockstepTimeout: 1},
                    spin=spin_until_failed)


if __name__ == "__main__":
    raise SystemExit(main())
