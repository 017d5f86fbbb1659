"""Bad sensor values at the node boundary: dropped, counted on /diagnostics, never seen by the core.

Real publish / subscribe on loopback (own ROS_DOMAIN_ID, see conftest): a lockstep
controller node gets NaN, -1 and inf intensities, a NaN odometry and bumper code 7 among
valid messages; its decisions are those of a RobotController fed the valid messages alone
(the last valid value kept; on the bad odometry the last valid pose), and its statuses on
/diagnostics, published at whole seconds of sim time (the odometry stamps), count the drops.
"""

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray
from nav_msgs.msg import Odometry
import numpy as np
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from std_msgs.msg import Bool, Float32, Int32, UInt8MultiArray

from helpers import SpinThread, wait_until
from repatt_ros.core import frames
from repatt_ros.core.params import load_params
from repatt_ros.core.robot_controller import RobotController
from repatt_ros.ros.controller_node import ControllerNode
from repatt_ros.ros.diagnostics import DiagnosticsCollector, dropped_of, values_of, WARN
from repatt_ros.ros.wire import protocol, topics

NAN, INF = float("nan"), float("inf")
NS = "/robot_2"
STEPS = 81                         # odometry stamps 0 .. 2 s at 40 Hz: statuses at 1 s and 2 s
#: step -> the bad message(s) of that step
BAD = {3: {"rep": NAN}, 5: {"att": -1.0}, 7: {"rep": INF}, 9: {"odom": NAN},
       11: {"bumper": [7, 1]}, 12: {"att": NAN}, 50: {"rep": -1.0}}
#: dropped messages per topic in the first second (steps 0 .. 40) and in all
FIRST = {topics.MIC_REPULSION: 2, topics.MIC_ATTRACTION: 2, topics.BUMPER: 1, topics.ODOM: 1}
ALL = {**FIRST, topics.MIC_REPULSION: 3}


def inputs(k, rng_rep, rng_att):
    """Step k's sensor values: valid ones, with the bad ones of BAD in their place."""
    values = {"rep": float(np.float32(rng_rep[k])), "att": float(np.float32(rng_att[k])),
              "bumper": [frames.BUMPER_RIGHT, frames.PRESSED] if k in (20, 60) else
              [frames.BUMPER_CENTER, frames.RELEASED],
              "odom": (2.0 + 0.01 * k, 1.0 - 0.005 * k, 0.05 * k)}
    for key, bad in BAD.get(k, {}).items():
        values[key] = bad if key != "odom" else (bad, 1.0, 0.0)
    return values


class LockstepHarness:
    """A lockstep controller node and a peer that plays the world's part step by step."""

    def __init__(self):
        self.node = ControllerNode(namespace=NS, parameter_overrides=[
            Parameter(k, value=v) for k, v in {"robot_id": 2, "seed": 5, "lockstep": True,
                                               "frame_prefix": "robot_2/"}.items()])
        self.peer = rclpy.create_node("diag_peer", namespace=NS)
        self.pubs = {t: self.peer.create_publisher(topics.TYPES[t], t, 10) for t in topics.INPUTS}
        self.out = {t: [] for t in topics.OUTPUTS}
        for t in topics.OUTPUTS:
            self.peer.create_subscription(topics.TYPES[t], t, lambda m, t=t: self.out[t].append(
                protocol.output_value(t, m)), 10)
        self.statuses = []
        mine, diag = f"{NS}/controller_node", topics.DIAGNOSTICS_TOPIC
        self.peer.create_subscription(DiagnosticArray, diag, lambda m: self.statuses.extend(
            s for s in m.status if s.name == mine), 10)
        self.collector = DiagnosticsCollector(self.peer)
        self.spin = SpinThread(SingleThreadedExecutor(), (self.node, self.peer))
        wait_until(lambda: all(p.get_subscription_count() > 0 for p in self.pubs.values()) and
                   all(p.get_subscription_count() > 0 for p in self.node.pubs.values()) and
                   self.node.diagnostics.pub.get_subscription_count() >= 2 and
                   all(s.get_publisher_count() > 0 for n in (self.node, self.peer)
                       for s in n.subscriptions), what="discovery")

    def step(self, k, v):
        n = len(self.out[topics.REQUESTS])
        self._publish(k, v)
        try:      # (the first step may compile the core's numba kernels: a loaded machine is slow)
            wait_until(lambda: all(len(o) > n for o in self.out.values()), 120.0, f"step {k}")
        except AssertionError as exc:      # say what the node had received
            raise AssertionError(f"{exc}: inputs since the last step {self.node.counter.pending}, "
                                 f"steps {self.node.steps}, spinning {self.spin.thread.is_alive()}") from None

    def _publish(self, k, v):
        p = self.pubs
        p[topics.MIC_REPULSION].publish(Float32(data=v["rep"]))
        p[topics.MIC_ATTRACTION].publish(Float32(data=v["att"]))
        p[topics.BUMPER].publish(UInt8MultiArray(data=v["bumper"]))
        p[topics.TARGETS].publish(PoseArray())
        p[topics.CARRIED].publish(Int32(data=0))
        p[topics.PROCESSING].publish(Bool(data=False))
        x, y, th = v["odom"]
        msg = Odometry()
        msg.header.frame_id = "robot_2/odom"
        msg.header.stamp = protocol.stamp_ns(k * 25_000_000)
        msg.pose.pose.position.x, msg.pose.pose.position.y = x, y
        msg.pose.pose.orientation.z, msg.pose.pose.orientation.w = frames.quaternion_from_yaw(th)
        p[topics.ODOM].publish(msg)

    def close(self):
        self.spin.close()                 # the spin thread done before its nodes are destroyed
        self.node.destroy_node()
        self.peer.destroy_node()


def reference_decisions(sequence):
    """Return the decisions of a RobotController fed only the valid values of ``sequence``."""
    robot = RobotController(load_params(), seed=5, robot_id=2)
    pose, out = (0.0, 0.0, 0.0), []
    for k, v in enumerate(sequence):
        bad = BAD.get(k, {})
        if "rep" not in bad:
            robot.set_mic(v["rep"], None)
        if "att" not in bad:
            robot.set_mic(None, v["att"])
        if "bumper" not in bad:
            robot.bumper_event(*v["bumper"])
        robot.set_targets([])
        if "odom" not in bad:
            pose = v["odom"]
        out.append(protocol.decision_values(robot.step(*pose)))
    return out


def test_bad_values_are_dropped_counted_and_the_core_keeps_the_last_valid(ros):
    rng = np.random.default_rng(7)
    rep, att = rng.random(STEPS) * 2.0, rng.random(STEPS)
    sequence = [inputs(k, rep, att) for k in range(STEPS)]
    want = reference_decisions(sequence)     # (also compiles the core's kernels before the node runs)
    h = LockstepHarness()
    try:
        for k, v in enumerate(sequence):
            h.step(k, v)
        wait_until(lambda: len(h.statuses) == 2, what="the statuses at 1 s and 2 s of sim time")
        assert h.node.steps == STEPS                      # the barrier counted every message
        # (b) the core saw the last valid values: the same decisions as without the bad ones
        got = [{t: h.out[t][k] for t in topics.OUTPUTS} for k in range(STEPS)]
        assert got == want
        assert any(d[topics.STATE] == "avoiding" for d in got)          # the valid bumps counted
        assert (h.node.robot.rep, h.node.robot.att) == (sequence[-1]["rep"], sequence[-1]["att"])
        # (a) the counts on /diagnostics, at 1 s (steps 0 .. 40) and 2 s (steps 41 .. 80)
        first, second = h.statuses
        for status, steps, drops in ((first, 41, FIRST), (second, STEPS, ALL)):
            assert status.hardware_id == "robot_2" and status.level == bytes([WARN])
            values = values_of(status)
            assert values["steps"] == str(steps)
            assert values["dropped_total"] == str(sum(drops.values()))
            assert dropped_of(status) == {t: drops.get(t, 0) for t in topics.INPUTS}
        assert float(values_of(first)["step_rate_hz"]) == 41.0     # steps 0 .. 40 in 1 s of sim time
        assert float(values_of(second)["step_rate_hz"]) == 40.0
        assert "1 input message(s) dropped" in second.message
        wait_until(lambda: h.collector.dropped_by_robot() == {"robot_2": sum(ALL.values())},
                   what="the collector")
    finally:
        h.close()
