"""world_node: the pybullet arena (:class:`sim_world.bullet.world.BulletWorld`) as a ROS 2 node.

Every control step the node publishes, per robot i under ``/robot_<i>/`` (see
:mod:`repatt_ros.ros.protocol`): ``mic/repulsion``, ``mic/attraction``, ``bumper``,
``targets`` (base_link), ``carried``, ``processing`` and, last, ``odom`` (frame
``odom`` = the world frame, nest at the origin; child ``base_link``; stamps are sim
time); then ``/clock`` and ``/world/delivered``, and every ``markers_period`` s of sim
time ``/world/markers`` (visualization_msgs/MarkerArray in the fixed frame ``odom``:
arena, nest, static sources, ground targets, robots coloured by state; for Foxglove).  It subscribes to every robot's
``cmd_vel``, ``speaker``, ``state`` and ``requests`` and turns them into the
:class:`repatt_ros.core.policy.Command` of :meth:`BulletWorld.step`.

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

The world node is the clock: it publishes ``/clock`` (sim time = steps x 1/40 s) and
stamps every message with it, while its own timer (start-up, pacing, timeouts) runs on
the wall clock, so it must not itself run with ``use_sim_time``; every other node of a
swarm does (``repatt-swarm`` sets it).

Parameters: the node's own (config/world_node.yaml) and the world's shape
``robots``, ``targets``, ``world_size``, ``distribution``, ``variant``, ``comm``,
``queue``, ``seed`` (:data:`WORLD_KEYS`; defaults from config/params.yaml, read-only
once the node runs), applied over config/params.yaml, the partial params file
``config_file`` and the ``overrides`` ("section.key=value ..."), which reach every key
(a static sound source, the start pose, a fitted sound model).  A bad value is refused
with a message naming it.
"""
from __future__ import annotations

import math
import time
from collections import deque

import numpy as np
import yaml
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, PoseArray, Twist
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Bool, ColorRGBA, Float32, Int32, String, UInt8MultiArray
from visualization_msgs.msg import Marker, MarkerArray

from repatt_ros.ros import protocol as itf
from repatt_ros.core.params import ParamError, apply_overrides, config_dir, load_params, parse_override
from repatt_ros.core.policy import STATE_NAMES, make_command
from sim_world.bullet.world import BulletWorld

#: ROS parameter name -> Rep-Att key (config/params.yaml) it overrides
WORLD_KEYS = {
    "robots": "world.robots",
    "targets": "world.targets",
    "world_size": "world.size",
    "distribution": "world.distribution",
    "variant": "controller.variant",
    "comm": "signal.comm",
    "queue": "signal.queue",
    "seed": "run.seed",
}
OUTPUTS = (itf.MIC_REPULSION, itf.MIC_ATTRACTION, itf.BUMPER, itf.TARGETS, itf.CARRIED,
           itf.PROCESSING, itf.ODOM)
OUTPUT_TYPES = (Float32, Float32, UInt8MultiArray, PoseArray, Int32, Bool, Odometry)
INPUTS = (itf.CMD_VEL, itf.SPEAKER, itf.STATE, itf.REQUESTS)
INPUT_TYPES = (Twist, UInt8MultiArray, String, UInt8MultiArray)
CLOCK_TOPIC = "/clock"
DELIVERED_TOPIC = "/world/delivered"
MARKERS_TOPIC = "/world/markers"
#: fixed frame of the markers (the world frame: every simulated robot's odom, nest at the origin)
MARKER_FRAME = "odom"
#: RGBA of the robots' states in the markers (the paper's snapshot colours)
STATE_RGBA = {"searching": (1.0, 1.0, 1.0, 1.0), "acquiring": (0.12, 0.47, 0.71, 1.0),
              "homing": (0.17, 0.63, 0.17, 1.0), "avoiding": (0.6, 0.6, 0.6, 1.0)}


class LockstepTimeout(RuntimeError):
    """The lockstep barrier was not met within ``step_timeout`` (with ``fail_on_timeout``)."""


def node_defaults() -> dict:
    data = yaml.safe_load((config_dir() / "world_node.yaml").read_text())
    return dict(data["world_node"]["ros__parameters"])


def world_params(values: dict, config_file: str = "", overrides: str = ""):
    """Params of the world: config/params.yaml, then ``config_file`` (a partial params file,
    e.g. a fitted sound model), then ``overrides`` ("section.key=value" separated by spaces
    or semicolons), then the ROS parameters ``values`` (WORLD_KEYS names)."""
    try:
        params = load_params(config_file or None)
    except (ParamError, OSError) as exc:
        raise ParamError(f"parameter config_file: {exc}") from None
    pairs = [t for t in overrides.replace(";", " ").split() if t]
    try:
        params = apply_overrides(params, dict(parse_override(t) for t in pairs))
    except ParamError as exc:
        raise ParamError(f"parameter overrides: {exc}") from None
    for name, key in WORLD_KEYS.items():
        try:
            params = apply_overrides(params, {key: values[name]})
        except ParamError as exc:
            raise ParamError(f"parameter {name}: {exc}") from None
    return params


def check_node_params(values: dict) -> None:
    """Raise ParamError naming the first bad one of the node's own parameters."""
    for name in ("realtime", "lockstep", "fail_on_timeout"):
        if not isinstance(values[name], bool):
            raise ParamError(f"parameter {name}: {values[name]!r} is not allowed; expected true or false")
    t = values["step_timeout"]
    if isinstance(t, bool) or not isinstance(t, (int, float)) or not t > 0 or math.isinf(t):
        raise ParamError(f"parameter step_timeout: {t!r} is not allowed; expected a number > 0 s")
    mp = values["markers_period"]
    if isinstance(mp, bool) or not isinstance(mp, (int, float)) or mp < 0 or math.isinf(mp):
        raise ParamError(f"parameter markers_period: {mp!r} is not allowed; expected a number "
                         ">= 0 s (0: no markers)")
    for name in ("config_file", "overrides"):
        if not isinstance(values[name], str):
            raise ParamError(f"parameter {name}: {values[name]!r} is not allowed; expected a string")
    m = values["max_steps"]
    if isinstance(m, bool) or not isinstance(m, int) or m < 0:
        raise ParamError(f"parameter max_steps: {m!r} is not allowed; expected an integer >= 0 "
                         "(0: no limit)")


class WorldNode(Node):
    def __init__(self, name: str = "world_node", **kwargs):
        super().__init__(name, **kwargs)
        defaults = load_params()
        any_type = ParameterDescriptor(dynamic_typing=True, read_only=True)
        for key, value in node_defaults().items():
            self.declare_parameter(key, value, ParameterDescriptor(dynamic_typing=True,
                                                                    read_only=True))
        for name, key in WORLD_KEYS.items():
            self.declare_parameter(name, defaults.get(key), any_type)
        own = {k: self.get_parameter(k).value for k in node_defaults()}
        check_node_params(own)
        self.params = world_params({k: self.get_parameter(k).value for k in WORLD_KEYS},
                                   own["config_file"], own["overrides"])
        self.step_timeout = float(own["step_timeout"])
        self.realtime = own["realtime"]
        self.lockstep = own["lockstep"]
        self.fail_on_timeout = own["fail_on_timeout"]
        self.max_steps = int(own["max_steps"])
        self.world = BulletWorld(self.params, seed=self.params.run.seed)
        self.dt = self.world.p.dt
        n = self.world.n_robots
        qos = 10
        self.pubs, self.subs = [], []
        for i in range(n):
            ns = itf.robot_namespace(i)
            self.pubs.append({t: self.create_publisher(m, f"{ns}/{t}", qos)
                              for t, m in zip(OUTPUTS, OUTPUT_TYPES)})
            self.subs.append({t: self.create_subscription(
                m, f"{ns}/{t}", lambda msg, i=i, t=t: self._on_command(i, t, msg), qos)
                for t, m in zip(INPUTS, INPUT_TYPES)})
        self.clock_pub = self.create_publisher(Clock, CLOCK_TOPIC, qos)
        self.delivered_pub = self.create_publisher(Int32, DELIVERED_TOPIC, qos)
        self.markers_pub = self.create_publisher(MarkerArray, MARKERS_TOPIC, qos)
        self.markers_every = (max(1, int(round(own["markers_period"] / self.dt)))
                              if own["markers_period"] > 0 else 0)   # steps between markers
        self.inbox = [{t: deque() for t in INPUTS} for _ in range(n)]   # lockstep queues
        self._odom_msgs = []
        for _ in range(n):
            m = Odometry()
            m.header.frame_id, m.child_frame_id = "odom", "base_link"
            self._odom_msgs.append(m)
        self._filled = [0] * n     # per robot: command topics with a queued message
        self._ready = 0            # robots with a message queued on every command topic
        self.latest = [dict.fromkeys(INPUTS) for _ in range(n)]         # free-running
        self.cmd = make_command(n)
        self.started = False
        self.done = False
        #: subscribers every robot output needs before step 0 (2 with a recorder listening)
        self.expected_subscribers = 1
        self.delivered_series: list[tuple[float, int]] = []   # (sim time s, delivered) at changes
        self.sent = 0          # messages published
        self.received = 0      # command messages consumed by steps
        self.laggards: dict[int, list[str]] = {}   # robot -> missing topics, at the last report
        self.failed: str | None = None
        self._wait_since = time.monotonic()
        self._next_report = self._wait_since + self.step_timeout
        self._due = 0.0
        period = self.dt / 5.0 if (self.realtime or not self.lockstep) else 0.02
        self.timer = self.create_timer(period, self.try_advance)

    # ------------------------------------------------------------------ inputs
    def _on_command(self, i: int, topic: str, msg) -> None:
        if self.lockstep:
            box = self.inbox[i][topic]
            box.append(msg)
            if len(box) == 1:                 # one more topic of robot i has its message
                self._filled[i] += 1
                if self._filled[i] == len(INPUTS):
                    self._ready += 1
                    if self._ready == len(self.inbox):
                        self.try_advance()
        else:
            self.latest[i][topic] = msg

    def unconnected(self) -> dict[int, list[str]]:
        """Robot -> topics without a peer yet (outputs without subscriber, inputs without publisher)."""
        out = {}
        k = self.expected_subscribers
        if k > 1:    # a recorder: the world topics need it too
            miss = [p.topic_name for p in (self.clock_pub, self.delivered_pub, self.markers_pub)
                    if p.get_subscription_count() < k - 1]
            if miss:
                out[-1] = miss
        for i in range(self.world.n_robots):
            miss = [t for t, p in self.pubs[i].items() if p.get_subscription_count() < k]
            miss += [t for t, s in self.subs[i].items() if s.get_publisher_count() < 1]
            if miss:
                out[i] = miss
        return out

    def missing(self) -> dict[int, list[str]]:
        """Lockstep: robot -> command topics of the current step not received yet."""
        out = {}
        for i, box in enumerate(self.inbox):
            miss = [t for t in INPUTS if not box[t]]
            if miss:
                out[i] = miss
        return out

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
                return False
            self.started = True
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
            if self._ready < len(self.inbox):
                self._waiting(self.missing, now, "no commands")
                return False
            commands = [{t: box[t].popleft() for t in INPUTS} for box in self.inbox]
            self._filled = [sum(1 for t in INPUTS if box[t]) for box in self.inbox]
            self._ready = sum(1 for f in self._filled if f == len(INPUTS))
        else:
            commands = self.latest
        self._step(commands)
        self._restart_wait(now)
        return True

    def _restart_wait(self, now: float) -> None:
        self.laggards = {}
        self._wait_since = now
        self._next_report = now + self.step_timeout
        self._due = (self._due if self.started and self._due else now) + self.dt
        if self._due < now - self.dt:      # fell behind by more than a step: do not rush to catch up
            self._due = now + self.dt

    def _waiting(self, waiting, now: float, what: str) -> None:
        """Report (or with fail_on_timeout raise) once per step_timeout; ``waiting`` is the
        {robot: topics} dict or a function giving it."""
        if now < self._next_report:
            return
        if callable(waiting):
            waiting = waiting()
        self.laggards = waiting
        text = "; ".join(f"{'robot_%d' % i if i >= 0 else 'recorder'}: {', '.join(ts)}"
                         for i, ts in sorted(waiting.items()))
        msg = (f"step {self.world.steps}: {what} after {now - self._wait_since:.1f} s "
               f"(step_timeout {self.step_timeout:g} s) from {text}")
        self._next_report = now + self.step_timeout
        if self.fail_on_timeout:
            self.failed = msg
            self.timer.cancel()
            self.get_logger().error(msg + "; stopping (fail_on_timeout)")
            raise LockstepTimeout(msg)
        self.get_logger().warn(msg + "; still waiting")

    def _step(self, commands) -> None:
        c = self.cmd
        for i, got in enumerate(commands):
            tw, sp, st, rq = (got[t] for t in INPUTS)
            c.linear[i] = tw.linear.x if tw is not None else 0.0
            c.angular[i] = tw.angular.z if tw is not None else 0.0
            if sp is not None and len(sp.data) >= 2:
                c.speaker[i] = (bool(sp.data[0]), bool(sp.data[1]))
            c.state[i] = STATE_NAMES.index(st.data) if st is not None and st.data in STATE_NAMES else 0
            req = list(rq.data) if rq is not None else []
            req += [0] * (3 - len(req))
            c.pickup[i], c.finish_pickup[i], c.deposit[i] = (bool(v) for v in req[:3])
            if not self.lockstep:   # requests are one-shot
                self.latest[i][itf.REQUESTS] = None
        before = self.world.delivered
        self.world.step(c)
        self.world.check_conservation()
        if self.world.delivered != before:
            self.delivered_series.append((round(self.world.time, 9), int(self.world.delivered)))
        self.received += len(commands) * len(INPUTS)
        self._publish_observation()

    # ------------------------------------------------------------------ outputs
    def stamp(self) -> Time:
        ns = int(round(self.world.steps * self.dt * 1e9))
        return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    def _publish_observation(self) -> None:
        w = self.world
        obs = w.observe()
        stamp = self.stamp()
        self.clock_pub.publish(Clock(clock=stamp))
        for i, pubs in enumerate(self.pubs):
            pubs[itf.MIC_REPULSION].publish(Float32(data=float(obs.intensity[i, 0])))
            pubs[itf.MIC_ATTRACTION].publish(Float32(data=float(obs.intensity[i, 1])))
            pressed = obs.bumpers[i]
            if self.lockstep:
                events = ([(pressed[-1], itf.PRESSED)] if pressed
                          else [(itf.BUMPER_CENTER, itf.RELEASED)])
            else:
                events = [(b, itf.PRESSED) for b in pressed]
            for side, state in events:
                pubs[itf.BUMPER].publish(UInt8MultiArray(data=[int(side), int(state)]))
            seen = PoseArray()
            seen.header.stamp, seen.header.frame_id = stamp, "base_link"
            for bx, by in obs.targets[i]:
                pose = Pose()
                pose.position.x, pose.position.y = float(bx), float(by)
                pose.orientation.w = 1.0
                seen.poses.append(pose)
            pubs[itf.TARGETS].publish(seen)
            pubs[itf.CARRIED].publish(Int32(data=int(obs.carried[i])))
            pubs[itf.PROCESSING].publish(Bool(data=bool(obs.processing[i])))
            pubs[itf.ODOM].publish(self._odometry(i, obs, stamp))
        self.delivered_pub.publish(Int32(data=int(w.delivered)))
        self.sent += 2 + sum(len(OUTPUTS) - 1 + max(1, len(b)) for b in obs.bumpers)
        if self.markers_every and w.steps % self.markers_every == 0:
            self.markers_pub.publish(self.markers(obs, stamp))
            self.sent += 1

    def markers(self, obs, stamp: Time) -> MarkerArray:
        """/world/markers in :data:`MARKER_FRAME`: ns arena (LINE_STRIP of the walls), nest
        (CYLINDER), sources (CYLINDER per static speaker), targets (one SPHERE_LIST of the
        ground targets) and robots (CYLINDER per robot, id = index, coloured by state)."""
        w, scn = self.world, self.world.scenario
        out = MarkerArray()

        def marker(ns, mid, kind, rgba, x=0.0, y=0.0, z=0.0, sx=1.0, sy=1.0, sz=1.0):
            m = Marker()
            m.header.stamp, m.header.frame_id = stamp, MARKER_FRAME
            m.ns, m.id, m.type, m.action = ns, mid, kind, Marker.ADD
            m.pose.position.x, m.pose.position.y, m.pose.position.z = float(x), float(y), float(z)
            m.pose.orientation.w = 1.0
            m.scale.x, m.scale.y, m.scale.z = float(sx), float(sy), float(sz)
            m.color = ColorRGBA(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])
            out.markers.append(m)
            return m

        arena = marker("arena", 0, Marker.LINE_STRIP, (0.0, 0.0, 0.0, 1.0), sx=0.1)
        hx, hy = scn.half_x, scn.half_y
        arena.points = [Point(x=float(px), y=float(py)) for px, py in
                        ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy), (-hx, -hy))]
        if scn.nest_radius > 0:
            marker("nest", 0, Marker.CYLINDER, (0.0, 0.0, 0.0, 1.0), z=0.01,
                   sx=2 * scn.nest_radius, sy=2 * scn.nest_radius, sz=0.02)
        for q, (ox, oy, r) in enumerate(scn.obstacle_xyr):
            marker("sources", q, Marker.CYLINDER, (1.0, 0.5, 0.0, 1.0), ox, oy, 0.15,
                   2 * r, 2 * r, 0.3)
        targets = marker("targets", 0, Marker.SPHERE_LIST, (0.84, 0.15, 0.16, 1.0), z=0.05,
                         sx=0.1, sy=0.1, sz=0.1)
        targets.points = [Point(x=float(tx), y=float(ty))
                          for tx, ty in w.target_xy[w.on_ground]]
        r = w.p.radius
        for i in range(w.n_robots):
            rgba = STATE_RGBA[STATE_NAMES[int(self.cmd.state[i])]]
            marker("robots", i, Marker.CYLINDER, rgba, obs.x[i], obs.y[i], 0.06, 2 * r, 2 * r, 0.12)
        return out

    def _odometry(self, i: int, obs, stamp: Time) -> Odometry:
        msg = self._odom_msgs[i]      # reused: building an Odometry costs ~45 us in rclpy
        msg.header.stamp = stamp
        yaw = float(obs.yaw[i])
        p = msg.pose.pose
        p.position.x, p.position.y = float(obs.x[i]), float(obs.y[i])
        p.orientation.z, p.orientation.w = itf.quaternion_from_yaw(yaw)
        robot = self.world.robots[i]
        (vx, vy, _), (_, _, wz) = robot.client.getBaseVelocity(robot.body)
        c, s = math.cos(yaw), math.sin(yaw)
        msg.twist.twist.linear.x = c * vx + s * vy      # base_link: forward, left
        msg.twist.twist.linear.y = -s * vx + c * vy
        msg.twist.twist.angular.z = float(wz)
        return msg

    def poses(self) -> np.ndarray:
        return self.world.poses()

    def destroy_node(self):
        try:
            self.world.close()
        finally:
            super().destroy_node()


def main(args=None) -> int:
    from repatt_ros.ros.node_main import run_node
    # LockstepTimeout: the node has already logged the laggards
    return run_node("world_node", WorldNode, args, {ParamError: 2, LockstepTimeout: 1})



if __name__ == "__main__":
    raise SystemExit(main())
