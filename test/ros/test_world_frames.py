"""The world node's frames, its transient-local arena markers and its /diagnostics statuses.

Real publish / subscribe on loopback (own ROS_DOMAIN_ID, see conftest).
"""

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist
import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from std_msgs.msg import String, UInt8MultiArray
from visualization_msgs.msg import MarkerArray

from helpers import SpinThread, wait_until
from repatt_ros.core import frames
from repatt_ros.ros.diagnostics import OK, values_of, WARN
from repatt_ros.ros.wire import topics
from repatt_ros.ros.world_node import WorldNode


def world_node(**kw):
    return WorldNode(parameter_overrides=[Parameter(k, value=v) for k, v in kw.items()])


class Peer:
    """Every robot's peer: holds its topics and answers each odom of the robots in ``answer``.

    One command set per odom; records the inputs (odom, targets), /world/markers and the
    world's /diagnostics statuses.
    """

    def __init__(self, n, answer):
        self.node = rclpy.create_node("frames_test_peer")
        self.inputs = [{t: [] for t in topics.INPUTS} for _ in range(n)]
        self.markers, self.statuses = [], []
        self.pubs = [{t: self.node.create_publisher(topics.TYPES[t], topics.robot_topic(i, t), 10)
                      for t in topics.OUTPUTS} for i in range(n)]
        for i in range(n):
            for t in topics.INPUTS:
                self.node.create_subscription(topics.TYPES[t], topics.robot_topic(i, t),
                                              lambda m, i=i, t=t: self._on(i, t, m, i in answer), 10)
        self.node.create_subscription(MarkerArray, topics.MARKERS_TOPIC, self.markers.append, 10)
        diag = topics.DIAGNOSTICS_TOPIC
        self.node.create_subscription(DiagnosticArray, diag, lambda m: self.statuses.extend(
            s for s in m.status if s.name == "/world_node"), 10)

    def _on(self, i, topic, msg, answer):
        self.inputs[i][topic].append(msg)
        if topic == topics.ODOM and answer:
            p = self.pubs[i]
            p[topics.CMD_VEL].publish(Twist())
            p[topics.SPEAKER].publish(UInt8MultiArray(data=[0, 0]))
            p[topics.STATE].publish(String(data="searching"))
            p[topics.REQUESTS].publish(UInt8MultiArray(data=[0, 0, 0]))


class Spinner(SpinThread):
    """Nodes spun by one executor in a thread (:class:`helpers.SpinThread`), destroyed by :meth:`close`."""

    def __init__(self, *nodes):
        self.nodes = list(nodes)
        super().__init__(SingleThreadedExecutor(), nodes)

    def close(self):
        super().close()
        for n in self.nodes:
            n.destroy_node()


def stepped(peer):
    """Return the world's statuses after steps (not those of its waiting for connections)."""
    return [s for s in peer.statuses if values_of(s)["steps"] != "0"]


def test_per_robot_frames_markers_in_world_and_a_late_viewer_gets_the_arena(ros):
    world = world_node(robots=2, targets=4, world_size=10.0, distribution="uniform", max_steps=40,
                       markers_period=0.5)
    world.world.place_robot(1, 2.0, -1.0, 0.7)
    peer = Peer(2, answer=(0, 1))
    # the world waits for the robot topics only: the markers' and the statuses' listener
    # matched before it runs (the one status after steps comes at 1 s of sim time; the
    # world's own collector is the other subscriber of /diagnostics)
    wait_until(lambda: world.markers_pub.get_subscription_count() >= 1
               and world.diagnostics.pub.get_subscription_count() >= 2, what="the peer's world topics")
    sp = Spinner(peer.node, world)
    try:
        wait_until(lambda: world.done and peer.markers and peer.markers[-1].markers[0].header.stamp.sec == 1
                   and stepped(peer) and all(len(x[topics.ODOM]) == 41 for x in peer.inputs),
                   what="40 steps, the markers of step 40 and the status at 1 s")
        for i in range(2):
            odom = peer.inputs[i][topics.ODOM][-1]
            assert (odom.header.frame_id, odom.child_frame_id) == (f"robot_{i}/odom", f"robot_{i}/base_link")
            assert peer.inputs[i][topics.TARGETS][-1].header.frame_id == f"robot_{i}/base_link"
        last = peer.markers[-1]
        assert {m.header.frame_id for m in last.markers} == {"world"}
        poses = world.world.poses()
        for i in range(2):       # each robot's marker: its world pose, heading included
            m = next(m for m in last.markers if (m.ns, m.id) == ("robots", i))
            q = m.pose.orientation
            assert (m.pose.position.x, m.pose.position.y) == pytest.approx(tuple(poses[i, :2]), abs=1e-6)
            assert (q.z, q.w) == pytest.approx(frames.quaternion_from_yaw(poses[i, 2]), abs=1e-6)
        # the world's status at 1 s of sim time: 40 steps, no laggards
        status = stepped(peer)[0]
        values = values_of(status)
        assert status.level == bytes([OK]) and values["steps"] == "40"
        assert float(values["step_rate_hz"]) == 40.0 and values["laggards"] == ""
        assert world.dropped_inputs() == {"robot_0": 0, "robot_1": 0}     # no controller statuses

        # a viewer that subscribes now, long after the one publication, still gets the arena
        late = rclpy.create_node("late_viewer")
        got = []
        late.create_subscription(MarkerArray, topics.ARENA_MARKERS_TOPIC, got.append, topics.latched_qos())
        sp.ex.add_node(late)
        sp.nodes.append(late)
        wait_until(lambda: got, what="the transient-local arena markers")
        by = {(m.ns, m.id): m for m in got[0].markers}
        assert set(by) == {("arena", 0), ("nest", 0)}                 # no sources in this world
        assert [(p.x, p.y) for p in by[("arena", 0)].points] == \
            [(-5, -5), (5, -5), (5, 5), (-5, 5), (-5, -5)]
        assert by[("nest", 0)].header.frame_id == "world"
        assert by[("nest", 0)].scale.x == pytest.approx(2 * world.params.world.nest_radius)
        assert np.isfinite(by[("nest", 0)].pose.position.z)
    finally:
        sp.close()


def test_waiting_world_names_its_laggards_on_diagnostics(ros):
    world = world_node(robots=2, targets=0, world_size=10.0)
    peer = Peer(2, answer=(0,))                  # robot_1's topics held, never answered
    sp = Spinner(peer.node, world)
    try:
        lag = "robot_1: cmd_vel, speaker, state, requests"     # step 0's barrier, not start-up's
        wait_until(lambda: any(values_of(s)["laggards"] == lag for s in peer.statuses),
                   what="a status of the world waiting at step 0")
        status = next(s for s in peer.statuses if values_of(s)["laggards"] == lag)
        values = values_of(status)
        assert world.started and world.world.steps == 0
        assert status.level == bytes([WARN]) and values["steps"] == "0"
        assert "waiting for robot_1" in status.message
    finally:
        sp.close()
