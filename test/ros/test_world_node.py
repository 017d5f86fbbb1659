"""world_node by real publish / subscribe on loopback (own ROS_DOMAIN_ID, see conftest)."""
import math
import re
import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
pytest.importorskip("pybullet")
from geometry_msgs.msg import Twist  # noqa: E402, I100
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from std_msgs.msg import String, UInt8MultiArray  # noqa: E402

from helpers import SpinThread, wait_until  # noqa: E402
from repatt_ros.core import frames  # noqa: E402
from repatt_ros.core.params import ParamError  # noqa: E402
from repatt_ros.ros.controller_node import ControllerNode  # noqa: E402
from repatt_ros.ros.wire import topics  # noqa: E402
from repatt_ros.ros.world_node import INPUTS, OUTPUT_TYPES, OUTPUTS, WorldNode  # noqa: E402


def overrides(**kw):
    return [Parameter(k, value=v) for k, v in kw.items()]


def wait(cond, timeout=120.0, what=None):
    return wait_until(cond, timeout, what)


class Spinner(SpinThread):
    """Nodes spun by one executor in a thread (:class:`helpers.SpinThread`), destroyed by :meth:`close`.

    No callback blocks, so one thread serves all: rclpy's MultiThreadedExecutor is several
    times slower here.
    """

    def __init__(self, *nodes):
        self.nodes = list(nodes)
        super().__init__(SingleThreadedExecutor(), nodes)

    def add(self, node):
        self.nodes.append(node)
        self.ex.add_node(node)

    def close(self):
        super().close()
        for n in self.nodes:
            n.destroy_node()


class Peer:
    """Plays the controllers' part: answers every odom of robot i with one command set."""

    def __init__(self, n, speaker, answer=None, linear=0.0, state="searching"):
        self.node = rclpy.create_node("world_test_peer")
        self.linear, self.state = linear, state
        self.rep = [[] for _ in range(n)]
        self.att = [[] for _ in range(n)]
        self.bumper = [[] for _ in range(n)]
        self.odom = [[] for _ in range(n)]
        self.pubs = []
        answer = range(n) if answer is None else answer
        for i in range(n):
            ns = topics.robot_namespace(i)
            self.pubs.append({
                topics.CMD_VEL: self.node.create_publisher(Twist, f"{ns}/{topics.CMD_VEL}", 10),
                topics.SPEAKER: self.node.create_publisher(UInt8MultiArray, f"{ns}/{topics.SPEAKER}", 10),
                topics.STATE: self.node.create_publisher(String, f"{ns}/{topics.STATE}", 10),
                topics.REQUESTS: self.node.create_publisher(UInt8MultiArray, f"{ns}/{topics.REQUESTS}", 10),
            })
            for t, m in zip(OUTPUTS, OUTPUT_TYPES):   # hold every output topic
                cb = (lambda msg: None)
                if t == topics.MIC_REPULSION:
                    cb = (lambda msg, i=i: self.rep[i].append(msg.data))
                elif t == topics.MIC_ATTRACTION:
                    cb = (lambda msg, i=i: self.att[i].append(msg.data))
                elif t == topics.BUMPER:
                    cb = (lambda msg, i=i: self.bumper[i].append(list(msg.data)))
                elif t == topics.ODOM:
                    cb = ((lambda msg, i=i: self._answer(i, msg, speaker[i])) if i in answer
                          else (lambda msg, i=i: self.odom[i].append(msg)))
                self.node.create_subscription(m, f"{ns}/{t}", cb, 10)

    def _answer(self, i, msg, speaker):
        self.odom[i].append(msg)
        p = self.pubs[i]
        twist = Twist()
        twist.linear.x = self.linear
        p[topics.CMD_VEL].publish(twist)
        p[topics.SPEAKER].publish(UInt8MultiArray(data=list(speaker)))
        p[topics.STATE].publish(String(data=self.state))
        p[topics.REQUESTS].publish(UInt8MultiArray(data=[0, 0, 0]))


def test_acoustics_by_pub_sub(ros):
    world = WorldNode(parameter_overrides=overrides(robots=2, targets=0, world_size=20.0,
                                                    comm="ideal", max_steps=1))
    world.world.place_robot(0, -3.0, 4.0, 0.0)
    world.world.place_robot(1, 3.0, 4.0, math.pi)
    peer = Peer(2, speaker=[(1, 0), (0, 0)])
    sp = Spinner(peer.node, world)
    try:
        wait(lambda: world.world.steps == 1 and len(peer.rep[1]) == 2 and len(peer.odom[1]) == 2,
             what="one step")
        x0, x1 = (peer.odom[i][1].pose.pose.position.x for i in (0, 1))
        assert abs((x1 - x0) - 6.0) < 1e-2            # bodies at rest stay 6 m apart
        assert peer.rep[1][0] == 0.0                  # nobody spoke before step 0
        assert peer.rep[1][1] == pytest.approx((15.0 - 6.0) / 15.0, abs=1e-3)
        assert peer.rep[0][1] == 0.0                  # robot 1 stayed silent
    finally:
        sp.close()


def run_lockstep(seed, steps=200):
    """World (2 robots, 6 targets, 10 m) and two lockstep controllers: odom poses per step."""
    world = WorldNode(parameter_overrides=overrides(
        robots=2, targets=6, world_size=10.0, distribution="uniform", seed=seed, max_steps=steps))
    ctrls = [ControllerNode(namespace=topics.robot_namespace(i), parameter_overrides=overrides(
        robot_id=i, seed=seed, lockstep=True)) for i in range(2)]
    rec = rclpy.create_node("world_test_recorder")
    poses = [[], []]
    subs = [rec.create_subscription(
        Odometry, f"{topics.robot_namespace(i)}/{topics.ODOM}",
        lambda m, i=i: poses[i].append((m.header.stamp.sec, m.header.stamp.nanosec,
                                        m.pose.pose.position.x, m.pose.pose.position.y,
                                        m.pose.pose.orientation.z, m.pose.pose.orientation.w)), 10)
            for i in range(2)]
    sp = Spinner(rec, *ctrls)
    try:
        # every peer matched before the world starts publishing step 0
        wait(lambda: all(s.get_publisher_count() >= 1 for s in subs) and not world.unconnected()
             and all(p[topics.ODOM].get_subscription_count() >= 2 for p in world.pubs),
             what="discovery")
        sp.add(world)
        # the controllers' last step (on observation `steps`) may come after the recorder has
        # seen it: wait for it too, then check it is exactly one control step per observation
        wait(lambda: world.world.steps == steps and all(len(p) == steps + 1 for p in poses)
             and all(c.steps >= steps + 1 for c in ctrls), what=f"{steps} lockstep steps")
        assert all(c.steps == steps + 1 for c in ctrls)   # one control step per observation
        assert world.world.counts()["total"] == 6
        return np.array(poses)
    finally:
        sp.close()


def test_lockstep_runs_are_deterministic(ros):
    a = run_lockstep(seed=3)
    b = run_lockstep(seed=3)
    assert a.shape == (2, 201, 6)
    assert np.array_equal(a, b)
    assert np.abs(np.diff(a[:, :, 2:4], axis=1)).sum() > 0.5      # the robots drove
    c = run_lockstep(seed=4)
    assert not np.array_equal(a[:, :, 2:], c[:, :, 2:])


def test_laggard_is_reported(ros):
    world = WorldNode(parameter_overrides=overrides(robots=2, targets=0, world_size=10.0,
                                                    step_timeout=0.5))
    ctrl = ControllerNode(namespace=topics.robot_namespace(0), parameter_overrides=overrides(
        robot_id=0, lockstep=True))
    peer = Peer(2, speaker=[(0, 0), (0, 0)], answer=())   # holds robot_1's topics, never answers
    sp = Spinner(ctrl, peer.node, world)
    try:
        wait(lambda: world.started, what="start")
        # a report every step_timeout names the robots missing then: robot 0 too while its
        # controller has not yet answered (a loaded machine), robot 1 alone once it has
        wait(lambda: world.laggards == {1: list(INPUTS)}, what="a laggard report of robot 1 alone")
        # robot 0's controller answered observation 0 (it may do so after the report comes)
        wait(lambda: ctrl.steps == 1 and len(peer.odom[1]) == 1, what="robot 0's step 0")
        assert world.world.steps == 0 and ctrl.steps == 1 and len(peer.odom[1]) == 1
    finally:
        sp.close()


def test_unconnected_robot_is_reported(ros):
    world = WorldNode(parameter_overrides=overrides(robots=2, targets=0, world_size=10.0,
                                                    step_timeout=0.3))
    ctrl = ControllerNode(namespace=topics.robot_namespace(0), parameter_overrides=overrides(
        robot_id=0, lockstep=True))
    sp = Spinner(ctrl, world)
    try:
        # robot 0 is named too in the reports before its controller is discovered
        wait(lambda: list(world.laggards) == [1], what="a laggard report of robot 1 alone")
        assert not world.started and world.world.steps == 0
    finally:
        sp.close()


@pytest.mark.parametrize("name, value, text", [
    ("robots", 0, "parameter robots: world.robots: 0 is out of range"),
    ("comm", "loud", "parameter comm: signal.comm: 'loud' is not allowed"),
    ("step_timeout", -1.0, "parameter step_timeout"),
])
def test_bad_parameter_is_refused_with_its_name(ros, name, value, text):
    with pytest.raises(ParamError, match=text):
        WorldNode(parameter_overrides=overrides(**{name: value}))


def test_fail_on_timeout_raises(ros):
    from repatt_ros.ros.world_node import LockstepTimeout
    world = WorldNode(parameter_overrides=overrides(robots=1, targets=0, world_size=10.0,
                                                    step_timeout=0.2, fail_on_timeout=True))
    try:
        t0 = time.time()
        with pytest.raises(LockstepTimeout):
            while time.time() - t0 < 60.0:      # raises once 0.2 s have passed without commands
                world.try_advance()
                time.sleep(0.01)
        # not before the timeout (no upper bound: a loaded machine only makes it later)
        assert 0.2 <= time.time() - t0 and world.world.steps == 0
    finally:
        world.destroy_node()


def test_realtime_paces_steps_to_the_wall_clock(ros):
    world = WorldNode(parameter_overrides=overrides(robots=1, targets=0, world_size=10.0,
                                                    realtime=True, max_steps=20))
    ctrl = ControllerNode(namespace=topics.robot_namespace(0), parameter_overrides=overrides(
        robot_id=0, lockstep=True))
    t0 = time.time()                         # before the world can start: a lower bound only
    sp = Spinner(ctrl, world)
    try:
        wait(lambda: world.done, what="20 steps")
        elapsed = time.time() - t0
        assert world.world.steps == 20
        assert 0.45 <= elapsed               # 20 steps at 40 Hz = 0.5 s, not as fast as possible
    finally:
        sp.close()


def test_bumper_reports_the_side_by_pub_sub(ros):
    # heading 0.6 rad towards the east wall: the wall lies at -0.6 rad in base_link, the right
    # bumper's sector; the lockstep stream says [CENTER, RELEASED] until then
    world = WorldNode(parameter_overrides=overrides(robots=1, targets=0, world_size=10.0,
                                                    max_steps=80))
    world.world.place_robot(0, 4.5, 0.0, 0.6)
    peer = Peer(1, speaker=[(0, 0)], linear=0.3)
    sp = Spinner(peer.node, world)
    try:
        wait(lambda: world.done, what="80 steps")
        events = peer.bumper[0]
        assert events[0] == [frames.BUMPER_CENTER, frames.RELEASED]
        pressed = [e for e in events if e[1] == frames.PRESSED]
        # the press when it touches (pushing on for a second, the wall's friction turns the
        # robot towards it until the centre bumper takes over: test_bullet_world.py)
        assert pressed and pressed[0] == [frames.BUMPER_RIGHT, frames.PRESSED]
    finally:
        sp.close()


def test_markers_show_arena_targets_and_robots_by_state(ros):
    from visualization_msgs.msg import Marker, MarkerArray
    from repatt_ros.core.params import state_colors
    from repatt_ros.ros.wire.topics import MARKERS_TOPIC
    world = WorldNode(parameter_overrides=overrides(robots=2, targets=5, world_size=10.0,
                                                    distribution="uniform", max_steps=4,
                                                    markers_period=0.05))
    peer = Peer(2, speaker=[(0, 0), (0, 0)], state="homing")
    got = []
    peer.node.create_subscription(MarkerArray, MARKERS_TOPIC, got.append, 10)
    # the world waits for the robot topics only: the markers' listener matched before it runs
    wait(lambda: world.markers_pub.get_subscription_count() >= 1, what="the markers' listener")
    sp = Spinner(peer.node, world)
    try:
        wait(lambda: world.done and len(got) == 3, what="markers of steps 0, 2, 4")
        by = {(m.ns, m.id): m for m in got[-1].markers}
        assert all(m.header.frame_id == "world" for m in got[-1].markers)
        arena = by[("arena", 0)]
        assert arena.type == Marker.LINE_STRIP
        assert [(p.x, p.y) for p in arena.points] == [(-5, -5), (5, -5), (5, 5), (-5, 5), (-5, -5)]
        assert by[("nest", 0)].scale.x == pytest.approx(2 * world.params.world.nest_radius)
        targets = by[("targets", 0)]
        assert len(targets.points) == 5
        assert np.allclose([(p.x, p.y) for p in targets.points], world.world.target_xy)
        x, y = world.world.poses()[:, 0], world.world.poses()[:, 1]
        for i in range(2):
            m = by[("robots", i)]
            assert (m.pose.position.x, m.pose.position.y) == pytest.approx((x[i], y[i]), abs=1e-6)
            assert (m.color.r, m.color.g, m.color.b) == pytest.approx(
                state_colors(world.params)["homing"][:3])
        assert by[("robots", 0)].scale.x == pytest.approx(2 * world.world.p.radius)
    finally:
        sp.close()


def test_markers_are_built_only_while_someone_subscribes(ros):
    world = WorldNode(parameter_overrides=overrides(robots=2, targets=5, world_size=10.0,
                                                    distribution="uniform", max_steps=6,
                                                    markers_period=0.025))   # every step
    built = []
    draw = world.markers
    world.markers = lambda obs, stamp: built.append(world.world.steps) or draw(obs, stamp)
    peer = Peer(2, speaker=[(0, 0), (0, 0)])
    sp = Spinner(peer.node, world)
    try:
        wait(lambda: world.done, what="6 steps")
        assert built == [] and world.world.steps == 6        # nobody listened: none built
    finally:
        sp.close()


def test_a_params_file_reaches_every_key_static_source(ros, tmp_path):
    # one robot at (0, 0) facing +x, an attraction speaker at (-1.5, 0): eq 1 reads (15 - 1.5) / 15
    path = tmp_path / "world.yaml"         # a partial params file over config/params.yaml
    path.write_text("world:\n  start_mode: pose\n  source_signal: attraction\n  arena_height: 6\n")
    world = WorldNode(parameter_overrides=overrides(
        robots=1, targets=0, world_size=10.0, max_steps=2, comm="ideal", params_file=str(path)))
    peer = Peer(1, speaker=[(0, 0)])
    sp = Spinner(peer.node, world)
    try:
        wait(lambda: world.done and len(peer.att[0]) == 3, what="2 steps")
        assert world.world.scenario.half_y == pytest.approx(3.0)
        assert peer.att[0][0] == pytest.approx((15.0 - 1.5) / 15.0, abs=1e-3)
        assert peer.rep[0][0] == 0.0
        assert peer.odom[0][0].pose.pose.position.x == pytest.approx(0.0, abs=1e-6)
    finally:
        sp.close()


@pytest.mark.parametrize("params, text", [
    ({"params_file": "/nowhere.yaml"}, "parameter params_file: cannot read config file /nowhere.yaml"),
    ({"markers_period": -1.0}, "parameter markers_period"),
    ({"queue": 0}, "parameter queue: signal.queue: 0 is out of range"),
    # the parameters it no longer has: refused by name (rclpy would ignore them without a word)
    ({"overrides": "world.start_mode=pose"}, "parameter overrides: no longer a world_node parameter; "
                                             "use a params_file"),
    ({"config_file": "sound.yaml"}, "parameter config_file: no longer a world_node parameter; "
                                    "use params_file"),
])
def test_bad_overrides_are_refused_with_their_name(ros, params, text):
    with pytest.raises(ParamError, match=re.escape(text)):
        WorldNode(parameter_overrides=overrides(**params))


def test_a_bad_params_file_value_is_refused_naming_the_file_and_key(ros, tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("world:\n  source_signal: loud\n")
    with pytest.raises(ParamError, match=r"^parameter params_file: world.source_signal: 'loud' is not "
                                         r"allowed"):
        WorldNode(parameter_overrides=overrides(params_file=str(path)))


def test_free_running_world_steps_on_its_clock_with_the_latest_command(ros):
    # lockstep false: the world steps at 40 Hz of wall time whether or not commands come;
    # the robot drives with the last cmd_vel it got
    world = WorldNode(parameter_overrides=overrides(robots=1, targets=0, world_size=10.0,
                                                    lockstep=False, max_steps=40))
    world.world.place_robot(0, -3.0, 0.0, 0.0)
    peer = Peer(1, speaker=[(0, 0)], linear=0.3)
    sp = Spinner(peer.node)
    try:
        wait(lambda: not world.unconnected() and peer.pubs[0][topics.CMD_VEL].get_subscription_count() >= 1,
             what="the peer matched")
        # a first cmd_vel queued before the world runs: it drives from step 1 on, however late
        # the peer's answers come on a loaded machine (the answers only repeat it)
        twist = Twist()
        twist.linear.x = 0.3
        peer.pubs[0][topics.CMD_VEL].publish(twist)
        t0 = time.time()                         # before the world can start: a lower bound only
        sp.add(world)
        wait(lambda: world.done, what="40 steps")
        assert 0.8 <= time.time() - t0                      # 40 steps at 40 Hz: not faster than 1 s
        x = world.world.poses()[0, 0]
        assert 0.0 < x + 3.0 < 0.3              # driven by the last cmd_vel, at most 1 s at 0.3 m/s
        assert not any(e[1] == frames.RELEASED for e in peer.bumper[0])  # only pressed events
    finally:
        sp.close()


def test_world_loads_a_fitted_sound_model_file(ros, tmp_path):
    # the YAML repatt-fit-sound writes (signal: a0, alpha, ambient, noise_std) is the world's
    # sound model; one robot 3 m from a static attraction speaker reads eq 4 with those values
    import subprocess
    import sys
    from repatt_ros.core.params import load_params
    csv_path, yaml_path = tmp_path / "log.csv", tmp_path / "sound.yaml"
    common = [sys.executable, "-m", "repatt_ros.tools.sound_fit.cli"]
    subprocess.run([*common, "--synthesize", str(csv_path), "--a0", "90", "--alpha", "0.25",
                    "--ae", "20", "--noise", "0.0", "--runs", "1", "--seed", "1"], check=True)
    subprocess.run([*common, str(csv_path), "--out", str(yaml_path)], check=True,
                   capture_output=True)
    fitted = load_params(yaml_path).signal
    with open(yaml_path, "a") as f:        # the pose and the speaker in the same partial file
        f.write("world:\n  start_mode: pose\n  start_x: 1.5\n  source_signal: attraction\n")
    world = WorldNode(parameter_overrides=overrides(
        robots=1, targets=0, world_size=10.0, max_steps=1, comm="sound", params_file=str(yaml_path)))
    peer = Peer(1, speaker=[(0, 0)])
    sp = Spinner(peer.node, world)
    try:
        assert world.params.signal.a0 == pytest.approx(fitted.a0) == pytest.approx(90, rel=1e-6)
        wait(lambda: world.done and len(peer.att[0]) == 2, what="1 step")
        assert peer.att[0][0] == pytest.approx(90 * math.exp(-0.25 * 3.0) + 20, rel=1e-5)
    finally:
        sp.close()


def test_local_bus_robots_step_in_process_and_outside_subscribers_still_get_the_topics(ros):
    """A controller attached by the LocalBus: no DDS between it and the world, yet echoable."""
    from repatt_ros.ros.wire.local_bus import LocalBus
    world = WorldNode(parameter_overrides=overrides(robots=1, targets=2, world_size=10.0,
                                                    distribution="uniform", max_steps=40))
    ctrl = ControllerNode(namespace=topics.robot_namespace(0), parameter_overrides=overrides(
        robot_id=0, lockstep=True, frame_prefix="robot_0/"))
    bus = LocalBus()
    world.attach_local(0, ctrl, bus)
    assert world.subs[0] == {} and not any(s.topic_name.endswith("/odom") for s in ctrl.subscriptions)
    echo = rclpy.create_node("bus_echo")
    got = []
    echo.create_subscription(Odometry, topics.robot_topic(0, topics.ODOM), got.append, 100)
    sp = Spinner(echo, ctrl)
    try:
        wait(lambda: world.pubs[0][topics.ODOM].get_subscription_count() >= 1, what="the echo matched")
        sp.add(world)
        wait(lambda: world.done and len(got) >= 41, what="40 steps echoed")
        assert ctrl.steps >= 40                           # it stepped on the bus's messages
        assert bus.delivered >= 40 * (len(topics.INPUTS) + len(topics.OUTPUTS))
        stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in got]
        assert stamps == [round(k * world.dt * 1e9) for k in range(len(got))]
    finally:
        sp.close()
        echo.destroy_node()


def test_wait_for_subscribers_holds_the_free_running_clock_until_every_output_has_them(ros):
    """``wait_for_subscribers`` 2 (a rehearsal: controller and recorder): no step, no /clock before.

    The world's clock stays at 0 while every robot output has one subscriber (the peer);
    a second one on each of them (and one on /clock, /world/delivered, /world/markers)
    starts it.  "Not started" is checked after ticks of the world's own executor
    (:class:`helpers.WallTicks`), not after a sleep.
    """
    from helpers import WallTicks
    world = WorldNode(parameter_overrides=overrides(robots=1, targets=0, world_size=10.0,
                                                    lockstep=False, wait_for_subscribers=2))
    peer = Peer(1, speaker=[(0, 0)])
    ticks = WallTicks(world, 0.05)
    sp = Spinner(peer.node, world)
    second = rclpy.create_node("world_test_second_listener")
    try:
        wait(lambda: all(p.get_subscription_count() >= 1 for p in world.pubs[0].values())
             and all(s.get_publisher_count() >= 1 for s in world.subs[0].values()), what="the peer matched")
        ticks.wait(20)                            # 1 s of the world's timer with one subscriber each
        assert not world.started and world.world.steps == 0 and not peer.odom[0]
        assert world.unconnected() == {-1: [topics.CLOCK_TOPIC, topics.DELIVERED_TOPIC, topics.MARKERS_TOPIC],
                                       0: list(OUTPUTS)}
        for t, m in zip(OUTPUTS, OUTPUT_TYPES):
            second.create_subscription(m, topics.robot_topic(0, t), lambda msg: None, 10)
        for name, m in topics.WORLD_TYPES.items():
            second.create_subscription(m, name, lambda msg: None, 10)
        sp.add(second)
        wait(lambda: world.world.steps >= 5 and len(peer.odom[0]) >= 5, what="the world runs")
        stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in peer.odom[0]]
        assert stamps[0] == 0                      # the peer got step 0: nothing was lost
    finally:
        ticks.close()
        sp.close()
