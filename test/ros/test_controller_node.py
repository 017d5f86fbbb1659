"""controller_node by real publish / subscribe on loopback (own ROS_DOMAIN_ID, see conftest)."""

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
from geometry_msgs.msg import Pose, PoseArray, Twist  # noqa: E402, I100
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from std_msgs.msg import Float32, String, UInt8MultiArray  # noqa: E402

from helpers import SpinThread, wait_until  # noqa: E402
from repatt_ros.core import frames  # noqa: E402
from repatt_ros.core.params import load_params  # noqa: E402
from repatt_ros.core.policy import (controller_step, make_command, make_controller_state,  # noqa: E402
                                    make_observation)
from repatt_ros.ros.controller_node import ControllerNode  # noqa: E402
from repatt_ros.ros.wire import topics  # noqa: E402

#: s, a watchdog_timeout no test reaches: a zero cmd_vel of the watchdog cannot be taken for
#: the node's answer to a step, however slow the machine
NEVER_S = 3600.0


class Harness:
    """The node under test plus a peer node that publishes sensors and records outputs."""

    def __init__(self, overrides):
        ns = "/robot_3"
        self.node = ControllerNode(namespace=ns, parameter_overrides=[
            Parameter(k, value=v) for k, v in {"robot_id": 3, "seed": 11, **overrides}.items()])
        self.peer = rclpy.create_node("peer", namespace=ns)
        self.pubs = {
            "rep": self.peer.create_publisher(Float32, topics.MIC_REPULSION, 10),
            "att": self.peer.create_publisher(Float32, topics.MIC_ATTRACTION, 10),
            "odom": self.peer.create_publisher(Odometry, topics.ODOM, 10),
            "bumper": self.peer.create_publisher(UInt8MultiArray, topics.BUMPER, 10),
            "targets": self.peer.create_publisher(PoseArray, topics.TARGETS, 10),
        }
        self.cmds, self.states, self.speakers, self.requests = [], [], [], []
        self.peer.create_subscription(UInt8MultiArray, topics.REQUESTS,
                                      lambda m: self.requests.append(list(m.data)), 10)
        self.peer.create_subscription(Twist, topics.CMD_VEL, self.cmds.append, 10)
        self.peer.create_subscription(String, topics.STATE, lambda m: self.states.append(m.data), 10)
        self.peer.create_subscription(UInt8MultiArray, topics.SPEAKER,
                                      lambda m: self.speakers.append(list(m.data)), 10)
        # the multi-threaded executor is several times slower here
        self.spin = SpinThread(SingleThreadedExecutor(), (self.node, self.peer))
        # both directions matched before any step: the peer's sensors and the node's outputs
        self.wait(lambda: all(p.get_subscription_count() > 0 for p in self.pubs.values()) and
                  all(p.get_subscription_count() > 0 for p in self.node.pubs.values()))

    def wait(self, cond, timeout=120.0):
        return wait_until(cond, timeout)

    def step(self, x, y, heading, rep=0.0, att=0.0):
        self.pubs["rep"].publish(Float32(data=rep))
        self.pubs["att"].publish(Float32(data=att))
        self.wait(lambda: self.node.robot.rep == np.float32(rep) and
                  self.node.robot.att == np.float32(att))
        msg = Odometry()
        msg.pose.pose.position.x, msg.pose.pose.position.y = x, y
        msg.pose.pose.orientation.z, msg.pose.pose.orientation.w = frames.quaternion_from_yaw(heading)
        n_state, n_cmd = len(self.states), len(self.cmds)
        self.pubs["odom"].publish(msg)
        self.wait(lambda: len(self.states) > n_state and len(self.cmds) > n_cmd)
        return self.cmds[-1]

    def close(self):
        self.spin.close()                 # the spin thread done before its nodes are destroyed
        self.node.destroy_node()
        self.peer.destroy_node()


def test_node_decides_as_the_core_predicts(ros):
    h = Harness({"controller.p_base": 0.3, "signal.queue": 1, "watchdog_timeout": NEVER_S})
    try:
        p = load_params(overrides={"controller.p_base": 0.3}).core()
        s, o, c = make_controller_state(1, 1), make_observation(1), make_command(1)
        rng = np.random.default_rng([11, 3])
        rep_seq = np.float32(np.random.default_rng(0).random(40))   # Float32 on the wire
        x, y, th = 4.0, 1.0, 0.3
        for k in range(40):
            got = h.step(x, y, th, rep=float(rep_seq[k]))
            o.x[0], o.y[0], o.heading[0] = x, y, th
            o.intensity[0] = (float(rep_seq[k]), 0.0)
            controller_step(s, o, c, p, rng)
            assert (got.linear.x, got.angular.z) == pytest.approx((c.linear[0], c.angular[0]))
            th += got.angular.z * p.dt
            x += got.linear.x * p.dt * np.cos(th)
            y += got.linear.x * p.dt * np.sin(th)
        assert any(cmd.angular.z != 0 for cmd in h.cmds)     # some turns were taken
        assert h.states[-1] in ("searching", "avoiding") and h.speakers[-1] == [1, 0]
    finally:
        h.close()


def test_bumper_starts_avoidance(ros):
    h = Harness({"watchdog_timeout": NEVER_S})
    try:
        h.step(2.0, 0.0, 0.0)
        h.pubs["bumper"].publish(UInt8MultiArray(data=[frames.BUMPER_CENTER, frames.PRESSED]))
        h.wait(lambda: h.node.robot.bumper is not None)
        cmd = h.step(2.0, 0.0, 0.0)
        assert h.states[-1] == "avoiding" and cmd.linear.x == 0.0 and abs(cmd.angular.z) > 0
        assert h.speakers[-1] == [0, 0]
    finally:
        h.close()


def test_visible_targets_are_acquired_as_the_core_predicts(ros):
    # a target 45 degrees to the left (base_link), then straight ahead, then under the robot:
    # rotate towards it, drive to it, request the pick-up, each as the core decides
    h = Harness({"watchdog_timeout": NEVER_S})
    try:
        p = load_params().core()
        s, o, c = make_controller_state(1, p.queue), make_observation(1), make_command(1)
        rng = np.random.default_rng([11, 3])
        x, y, th = 2.0, -1.0, 0.4
        for bx, by in ((1.0, 1.0), (0.8, 0.0), (0.1, 0.0)):
            msg = PoseArray()
            for tx, ty in ((bx, by), (bx + 2.0, by)):           # the nearer one counts
                pose = Pose()
                pose.position.x, pose.position.y = tx, ty
                msg.poses.append(pose)
            n = len(h.cmds)
            h.pubs["targets"].publish(msg)
            h.wait(lambda: h.node.robot.targets == [(bx, by), (bx + 2.0, by)])
            got = h.step(x, y, th)
            h.wait(lambda: len(h.requests) > n)
            o.x[0], o.y[0], o.heading[0] = x, y, th
            o.n_seen[0] = 2
            o.target_x[0], o.target_y[0] = frames.to_odom(x, y, th, bx, by)
            controller_step(s, o, c, p, rng)
            assert (got.linear.x, got.angular.z) == pytest.approx((c.linear[0], c.angular[0]))
            assert h.states[-1] == "acquiring"
            assert h.requests[-1] == [int(c.pickup[0]), 0, 0]
        assert h.cmds[-3].angular.z == pytest.approx(p.turn_rate)       # left, at the full rate
        assert h.cmds[-2].linear.x == pytest.approx(p.speed)            # ahead: drive
        assert h.requests[-1] == [1, 0, 0]                              # touching: pick it up
    finally:
        h.close()


def test_watchdog_stops_the_robot_when_odometry_goes_silent(ros):
    # the short timeout set after the step: the step's answer is the node's decision, not a
    # stop of the watchdog that fired while discovery took long
    h = Harness({"watchdog_timeout": NEVER_S})
    try:
        cmd = h.step(2.0, 0.0, 0.0)
        assert cmd.linear.x > 0
        n = len(h.cmds)
        assert h.node.set_parameters([Parameter("watchdog_timeout", value=0.3)])[0].successful
        h.wait(lambda: len(h.cmds) > n)
        assert h.cmds[-1].linear.x == 0.0 and h.cmds[-1].angular.z == 0.0 and h.node.stopped
    finally:
        h.close()


def test_bad_parameter_is_refused_with_its_name(ros):
    h = Harness({})
    try:
        res = h.node.set_parameters([Parameter("signal.queue", value=0)])[0]
        assert not res.successful and "signal.queue: 0 is out of range" in res.reason
        res = h.node.set_parameters([Parameter("controller.variant", value="random_walk")])[0]
        assert res.successful and h.node.core.repel is False
    finally:
        h.close()


def test_wait_for_subscribers_subscribes_to_the_inputs_once_every_output_has_them(ros):
    """Free-running with ``wait_for_subscribers`` 2: no input subscription while one node listens.

    A rehearsal's world starts its clock only once the controller listens; the controller
    listens only once the world and the recorder hear each of its outputs, so the log has
    every decision.  A namespace of its own: no listener of another test is left there.
    "Not yet" is checked after ticks of the node's own executor (:class:`helpers.WallTicks`),
    not after a sleep.
    """
    from helpers import WallTicks
    node = ControllerNode(namespace="/robot_7", parameter_overrides=[
        Parameter("robot_id", value=7), Parameter("wait_for_subscribers", value=2)])
    first, second = rclpy.create_node("first_listener"), rclpy.create_node("second_listener")
    odom = first.create_publisher(Odometry, "/robot_7/odom", 10)

    def listen(listener):
        for t in topics.OUTPUTS:
            listener.create_subscription(topics.TYPES[t], f"/robot_7/{t}", lambda m: None, 10)
    listen(first)
    ticks = WallTicks(node, 0.05)
    spin = SpinThread(SingleThreadedExecutor(), (node, first))
    try:
        wait_until(lambda: all(p.get_subscription_count() >= 1 for p in node.pubs.values()),
                   what="the first listener matched")
        ticks.wait(20)                      # 1 s of the node's steady timer with one listener each
        assert node._input_subs == {} and odom.get_subscription_count() == 0
        listen(second)                      # DDS matches it, spun or not
        # the odom subscription (the last) matches as it is made, before the node's executor
        # thread has stored it: wait for both
        wait_until(lambda: odom.get_subscription_count() == 1
                   and set(node._input_subs) == set(topics.LOCKSTEP_INPUTS),
                   what="the controller's input subscriptions, odom matched")
    finally:
        ticks.close()
        spin.close()
        for n in (node, first, second):
            n.destroy_node()
