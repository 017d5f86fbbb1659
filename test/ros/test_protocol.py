"""The protocol's codec (repatt_ros.ros.wire.protocol), the lockstep barriers and the markers' round trip.

With hand-computed values; and that the world node, the controller node and replay all use the protocol's
lockstep sets.
"""
import math
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("std_msgs")
from std_msgs.msg import Int32  # noqa: E402

from helpers import (encode_bumper, encode_carried, encode_cmd_vel, encode_decision,  # noqa: E402
                     encode_flags, encode_mic, encode_odometry, encode_processing, encode_targets,
                     observation_messages)
from repatt_ros.core import frames  # noqa: E402
from repatt_ros.core.params import load_params  # noqa: E402
from repatt_ros.core.policy import make_command, STATE_NAMES  # noqa: E402
from repatt_ros.core.robot_controller import Decision, RobotController  # noqa: E402
from repatt_ros.ros import markers  # noqa: E402
from repatt_ros.ros.wire import cdr, lockstep  # noqa: E402
from repatt_ros.ros.wire import protocol, topics  # noqa: E402


def test_topic_names_and_sets():
    assert topics.INPUTS == ("mic/repulsion", "mic/attraction", "bumper", "targets", "carried",
                             "processing", "odom")
    assert topics.LOCKSTEP_INPUTS is topics.INPUTS and topics.INPUTS[-1] == topics.ODOM
    assert topics.OUTPUTS == ("cmd_vel", "speaker", "state", "requests")
    assert (topics.CLOCK_TOPIC, topics.DELIVERED_TOPIC, topics.MARKERS_TOPIC) == \
        ("/clock", "/world/delivered", "/world/markers")
    assert topics.robot_topic(3, topics.ODOM) == topics.robot_namespace(3) + "/odom" == "/robot_3/odom"
    assert topics.split_robot_topic("/robot_12/mic/repulsion") == (12, "mic/repulsion")
    assert topics.split_robot_topic("/world/markers") is None
    assert topics.split_robot_topic("/robot_x/odom") is None


def test_message_types_match_their_names():
    for topic, name in {**topics.TYPE_NAMES, **topics.WORLD_TYPE_NAMES}.items():
        cls = topics.message_types()[topic]
        pkg, _, cls_name = name.split("/")
        assert (cls.__module__.split(".")[0], cls.__name__) == (pkg, cls_name)
    assert topics.INPUT_TYPES == tuple(topics.TYPES[t] for t in topics.INPUTS)
    assert topics.OUTPUT_TYPES == tuple(topics.TYPES[t] for t in topics.OUTPUTS)
    rec = topics.record_topics(2)
    clock = topics.CLOCK_TOPIC
    assert len(rec) == 3 + 2 * 11 + 2 and rec[0] == (clock, topics.WORLD_TYPES[clock])
    assert ("/robot_1/cmd_vel", topics.TYPES[topics.CMD_VEL]) in rec
    names = [t for t, _ in rec]
    assert names[-2:] == [topics.ARENA_MARKERS_TOPIC, topics.DIAGNOSTICS_TOPIC]
    assert topics.LATCHED_TOPICS <= set(names)


def test_importing_the_protocol_loads_no_ros_package():
    code = ("import sys, repatt_ros.ros.wire.protocol, repatt_ros.ros.markers, repatt_ros.tools.replay;"
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('rclpy', 'std_msgs', "
            "'nav_msgs', 'geometry_msgs', 'visualization_msgs', 'builtin_interfaces')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_time_stamps():
    t = protocol.stamp(1.2345)
    assert (t.sec, t.nanosec) == (1, 234_500_000)
    t = protocol.stamp(200 * 0.025)            # 200 steps at 40 Hz
    assert (t.sec, t.nanosec) == (5, 0)
    assert protocol.encode_clock(protocol.stamp_ns(3_000_000_007)).clock.nanosec == 7


# ---------------------------------------------------------------------------- inputs
def test_odometry_pose_round_trips_and_twist_is_in_base_link():
    msg = encode_odometry(2.0, 3.0, 0.3, (0.0, 1.0, 0.5), protocol.stamp(0.0))
    q = msg.pose.pose.orientation
    assert (q.z, q.w) == pytest.approx((math.sin(0.15), math.cos(0.15)))
    assert protocol.decode_pose(msg) == pytest.approx((2.0, 3.0, 0.3))
    assert (msg.header.frame_id, msg.child_frame_id) == ("odom", "base_link")
    # heading pi/2 (facing +y), moving +y at 1 m/s: forward 1, left 0
    msg = encode_odometry(0.0, 0.0, math.pi / 2, (0.0, 1.0, 0.5), protocol.stamp(0.0), msg)
    tw = msg.twist.twist
    assert (tw.linear.x, tw.linear.y, tw.angular.z) == pytest.approx((1.0, 0.0, 0.5))
    # moving -x while facing +y: the robot slides to its left
    msg = encode_odometry(0.0, 0.0, math.pi / 2, (-1.0, 0.0, 0.0), protocol.stamp(0.0), msg)
    assert (msg.twist.twist.linear.x, msg.twist.twist.linear.y) == pytest.approx((0.0, 1.0))
    assert protocol.decode_pose(msg)[2] == pytest.approx(math.pi / 2)


def test_targets_in_base_link_reach_the_controller_in_odom():
    msg = encode_targets([(1.0, 0.0), (3.0, -2.0)], protocol.stamp(0.5))
    assert msg.header.frame_id == "base_link" and msg.header.stamp.nanosec == 500_000_000
    assert protocol.decode_targets(msg) == [(1.0, 0.0), (3.0, -2.0)]
    assert all(p.orientation.w == 1.0 for p in msg.poses)
    robot = RobotController(load_params())
    protocol.feed(robot, topics.TARGETS, msg)
    robot.step(2.0, 3.0, math.pi / 2)        # nearest target (1, 0) ahead of a robot facing +y
    assert robot.obs.n_seen[0] == 2
    assert (robot.obs.target_x[0], robot.obs.target_y[0]) == pytest.approx((2.0, 4.0))


def test_bumper_codec_and_the_lockstep_rule():
    msg = encode_bumper(frames.BUMPER_RIGHT, frames.PRESSED)
    assert list(msg.data) == [2, 1] and protocol.decode_bumper(msg) == (2, 1)
    assert protocol.decode_bumper(SimpleNamespace(data=b"\x01")) is None
    assert protocol.bumper_events((), lockstep=True) == [(frames.BUMPER_CENTER, frames.RELEASED)]
    assert protocol.bumper_events((0, 2), lockstep=True) == [(2, frames.PRESSED)]
    assert protocol.bumper_events((0, 2), lockstep=False) == [(0, 1), (2, 1)]
    assert protocol.bumper_events((), lockstep=False) == []
    robot = RobotController(load_params())
    protocol.feed(robot, topics.BUMPER, msg)
    assert robot.bumper == frames.BUMPER_RIGHT
    # an unknown code is dropped (False), the robot keeps its last valid event
    assert protocol.feed(robot, topics.BUMPER, SimpleNamespace(data=[7, 1])) is False
    assert protocol.feed(robot, topics.BUMPER, SimpleNamespace(data=b"\x01")) is False
    assert robot.bumper == frames.BUMPER_RIGHT


def test_scalar_inputs_round_trip():
    assert protocol.decode_mic(encode_mic(0.25)) == 0.25
    assert protocol.decode_mic(encode_mic(np.float64(0.1))) == pytest.approx(0.1, rel=1e-7)
    assert protocol.decode_carried(encode_carried(np.int64(3))) == 3
    assert protocol.decode_processing(encode_processing(np.bool_(True))) is True
    assert protocol.decode_delivered(protocol.encode_delivered(np.int64(17))) == 17
    robot = RobotController(load_params())
    for topic, msg in ((topics.MIC_REPULSION, encode_mic(0.5)),
                       (topics.MIC_ATTRACTION, encode_mic(0.75)),
                       (topics.CARRIED, encode_carried(2)),
                       (topics.PROCESSING, encode_processing(True))):
        protocol.feed(robot, topic, msg)
    assert (robot.rep, robot.att, robot.carried, robot.processing) == (0.5, 0.75, 2, True)


def test_delivered_from_cdr_bytes():
    from rclpy.serialization import serialize_message
    for n in (0, 7, -3, 123456):
        assert protocol.delivered_from_cdr(serialize_message(Int32(data=n))) == n


def test_feed_takes_rclpy_free_decoded_messages():
    # repatt-replay decodes a log into plain objects with the fields (mcap-ros2-support)
    robot = RobotController(load_params())
    protocol.feed(robot, topics.MIC_REPULSION, SimpleNamespace(data=0.125))
    protocol.feed(robot, topics.TARGETS, SimpleNamespace(poses=[SimpleNamespace(
        position=SimpleNamespace(x=0.5, y=0.25))]))
    assert robot.rep == 0.125 and robot.targets == [(0.5, 0.25)]
    odom = SimpleNamespace(pose=SimpleNamespace(pose=SimpleNamespace(
        position=SimpleNamespace(x=1.0, y=-1.0), orientation=SimpleNamespace(z=1.0, w=0.0))))
    assert protocol.decode_pose(odom) == pytest.approx((1.0, -1.0, math.pi))
    assert set(protocol.FEEDERS) == set(topics.INPUTS) - {topics.ODOM}


def test_observation_messages_come_in_input_order():
    obs = SimpleNamespace(x=np.array([1.0]), y=np.array([2.0]), yaw=np.array([0.3]),
                          intensity=np.array([[0.5, 0.25]]), bumpers=((0, 1),),
                          targets=(np.array([[1.0, -1.0]]),), carried=np.array([1]),
                          processing=np.array([False]))
    msgs = observation_messages(obs, 0, protocol.stamp(0.1), (0.0, 0.0, 0.0), lockstep=True)
    assert [t for t, _ in msgs] == list(topics.INPUTS)
    by = dict(msgs)
    mic = protocol.decode_mic
    assert (mic(by[topics.MIC_REPULSION]), mic(by[topics.MIC_ATTRACTION])) == \
        (0.5, 0.25)
    assert protocol.decode_bumper(by[topics.BUMPER]) == (1, frames.PRESSED)
    assert protocol.decode_targets(by[topics.TARGETS]) == [(1.0, -1.0)]
    assert protocol.decode_pose(by[topics.ODOM]) == pytest.approx((1.0, 2.0, 0.3))
    free = observation_messages(obs, 0, protocol.stamp(0.1), (0.0, 0.0, 0.0), lockstep=False)
    assert [t for t, _ in free].count(topics.BUMPER) == 2


# ---------------------------------------------------------------------------- outputs
def test_command_codec_round_trips():
    assert protocol.decode_cmd_vel(encode_cmd_vel(0.3, -0.5)) == (0.3, -0.5)
    assert protocol.decode_cmd_vel(None) == (0.0, 0.0)
    assert protocol.decode_speaker(encode_flags((1, 0))) == (True, False)
    assert protocol.decode_speaker(encode_flags((1,))) is None
    assert protocol.decode_speaker(None) is None
    assert protocol.decode_requests(encode_flags((0, 1, 1))) == (False, True, True)
    assert protocol.decode_requests(encode_flags((1,))) == (True, False, False)
    assert protocol.decode_requests(None) == (False, False, False)
    for k, name in enumerate(STATE_NAMES):
        assert protocol.decode_state(protocol.encode_state(name)) == k
        assert protocol.decode_state_name(protocol.encode_state(name)) == name
    assert protocol.decode_state(protocol.encode_state("dancing")) == 0 and protocol.decode_state(None) == 0


def test_a_decision_encodes_into_the_values_replay_compares():
    d = Decision(0.25, -0.75, (0, 1), "homing", (0, 0, 1))
    msgs = encode_decision(d)
    assert list(msgs) == list(topics.OUTPUTS)
    assert {t: protocol.output_value(t, m) for t, m in msgs.items()} == protocol.decision_values(d) == {
        "cmd_vel": {"linear": [0.25, 0.0, 0.0], "angular": [0.0, 0.0, -0.75]},
        "speaker": [0, 1], "state": "homing", "requests": [0, 0, 1]}
    again = encode_decision(Decision(0.0, 0.0, (1, 1), "searching", (1, 0, 0)), msgs)
    assert again is msgs and list(msgs[topics.SPEAKER].data) == [1, 1]


def test_decode_commands_writes_one_row_of_the_world_command():
    cmd = make_command(2)
    cmd.speaker[1] = (True, True)
    d = Decision(0.2, 0.4, (1, 0), "avoiding", (1, 0, 1))
    protocol.decode_commands(cmd, 0, encode_decision(d))
    protocol.decode_commands(cmd, 1, dict.fromkeys(topics.OUTPUTS))      # nothing arrived
    assert (cmd.linear[0], cmd.angular[0]) == (0.2, 0.4)
    assert tuple(cmd.speaker[0]) == (True, False) and cmd.state[0] == STATE_NAMES.index("avoiding")
    assert (cmd.pickup[0], cmd.finish_pickup[0], cmd.deposit[0]) == (True, False, True)
    assert (cmd.linear[1], cmd.angular[1], cmd.state[1]) == (0.0, 0.0, 0)
    assert tuple(cmd.speaker[1]) == (True, True)                # kept
    assert not (cmd.pickup[1] or cmd.finish_pickup[1] or cmd.deposit[1])


# ---------------------------------------------------------------------------- barriers
def test_command_barrier_waits_for_every_robot_and_topic_in_any_order():
    b = lockstep.CommandBarrier(2, ("a", "b"))
    assert b.missing() == {0: ["a", "b"], 1: ["a", "b"]}
    assert not b.put(1, "b", "1b0") and not b.put(0, "a", "0a0") and not b.put(0, "a", "0a1")
    assert not b.put(0, "b", "0b0") and not b.ready and b.missing() == {1: ["a"]}
    assert b.put(1, "a", "1a0") and b.ready
    assert b.pop() == [{"a": "0a0", "b": "0b0"}, {"a": "1a0", "b": "1b0"}]
    assert not b.ready and b.missing() == {0: ["b"], 1: ["a", "b"]}    # 0a1 stays queued


def test_input_counter_steps_once_every_topic_has_a_message():
    c = lockstep.InputCounter(("x", "y"))
    assert c.arrived("x") is None and c.arrived("x") is None
    assert c.arrived("y") == ["x"]                # stepped; x came twice
    assert c.arrived("y") is None and c.arrived("x") == []
    assert lockstep.describe_laggards({1: ["cmd_vel"], -1: ["/clock"]}) == \
        "recorder: /clock; robot_1: cmd_vel"


# ---------------------------------------------------------------------------- markers
def test_markers_read_back_what_they_drew():
    from visualization_msgs.msg import Marker
    assert (markers.ADD, markers.DELETE, markers.DELETEALL) == \
        (Marker.ADD, Marker.DELETE, Marker.DELETEALL)
    scn = SimpleNamespace(half_x=5.0, half_y=4.0, nest_radius=0.5, obstacle_xyr=[(1.0, 2.0, 0.2)])
    world = SimpleNamespace(scenario=scn, target_xy=np.array([[1.0, 1.0], [2.0, -3.0]]),
                            on_ground=np.array([True, False]), p=SimpleNamespace(radius=0.2),
                            n_robots=1)
    colors = {name: (0.1 * k, 0.2, 0.3, 1.0) for k, name in enumerate(STATE_NAMES)}
    msg = markers.world_markers(world, [1.5], [-0.5], [2], colors, protocol.stamp(1.0))
    by = {(m.ns, m.id): m for m in msg.markers}
    robot = by[("robots", 0)]
    assert (robot.pose.position.x, robot.pose.position.y, robot.scale.x) == \
        pytest.approx((1.5, -0.5, 0.4))
    assert robot.color.r == pytest.approx(0.2)        # STATE_NAMES[2]'s colour
    assert by[("sources", 0)].scale.x == pytest.approx(0.4)
    store = {}
    markers.apply_markers(store, msg)
    assert np.array_equal(markers.ground_targets(store), [[1.0, 1.0]])
    assert markers.arena_half_sizes(store) == (5.0, 4.0)
    assert markers.nest_disc(store) == (0.5, (0.0, 0.0))
    gone = SimpleNamespace(markers=[SimpleNamespace(action=markers.DELETE, ns="targets", id=0),
                                    SimpleNamespace(action=markers.DELETEALL, ns="robots", id=0)])
    markers.apply_markers(store, gone)
    assert markers.ground_targets(store) is None and ("robots", 0) not in store
    assert ("arena", 0) in store


# ---------------------------------------------------------------------------- who uses them
def test_nodes_and_replay_use_the_protocol_lockstep_sets(ros):
    pytest.importorskip("pybullet")
    from rclpy.parameter import Parameter
    from repatt_ros.ros.controller_node import ControllerNode
    from repatt_ros.ros.world_node import WorldNode
    from repatt_ros.tools.replay import RobotCheck
    world = WorldNode(parameter_overrides=[Parameter("robots", value=2),
                                           Parameter("targets", value=0),
                                           Parameter("world_size", value=10.0)])
    ctrl = ControllerNode(namespace=topics.robot_namespace(1))
    try:
        # the world waits for the protocol's outputs of every robot, publishes its inputs
        assert world.barrier.topics == topics.OUTPUTS
        assert world.missing() == {0: list(topics.OUTPUTS), 1: list(topics.OUTPUTS)}
        assert [tuple(s) for s in world.subs] == [topics.OUTPUTS] * 2
        assert [tuple(p) for p in world.pubs] == [topics.INPUTS] * 2
        assert world.pubs[1][topics.ODOM].topic_name == "/robot_1/odom"
        # the controller counts the protocol's inputs and answers on its outputs
        assert ctrl.counter.topics == topics.INPUTS
        assert [s.topic_name for s in ctrl.subscriptions] == \
            [topics.robot_topic(1, t) for t in topics.INPUTS]
        assert [p.topic_name for p in ctrl.pubs.values()] == \
            [topics.robot_topic(1, t) for t in topics.OUTPUTS]
        # replay pairs the same inputs into steps and compares the same outputs
        check = RobotCheck(1, RobotController(load_params()))
        assert tuple(check.inputs) == topics.INPUTS and tuple(check.expected) == topics.OUTPUTS
        assert check.topics() == [topics.robot_topic(1, t) for t in topics.INPUTS + topics.OUTPUTS]
    finally:
        ctrl.destroy_node()
        world.destroy_node()


def test_node_callbacks_and_replay_decode_through_the_same_functions(ros, monkeypatch):
    from repatt_ros.ros.controller_node import ControllerNode
    from repatt_ros.tools.replay import RobotCheck
    calls = []
    real_feed, real_pose = protocol.feed, protocol.decode_valid_pose
    real_raw_pose = protocol.decode_valid_pose_raw
    monkeypatch.setattr(protocol, "feed", lambda robot, topic, msg, **kw: (
        calls.append(("feed", topic)), real_feed(robot, topic, msg, **kw))[1])
    monkeypatch.setattr(protocol, "decode_valid_pose", lambda msg: (calls.append(("pose", topics.ODOM)),
                                                                    real_pose(msg))[1])
    monkeypatch.setattr(protocol, "decode_valid_pose_raw", lambda raw: (
        calls.append(("pose", topics.ODOM)), real_raw_pose(raw))[1])
    obs = SimpleNamespace(x=np.array([1.0]), y=np.array([2.0]), yaw=np.array([0.3]),
                          intensity=np.array([[0.5, 0.25]]), bumpers=((2,),),
                          targets=(np.array([[1.0, -1.0]]),), carried=np.array([0]),
                          processing=np.array([False]))
    msgs = observation_messages(obs, 0, protocol.stamp(0.0), (0.0, 0.0, 0.0))
    raws = protocol.observation_cdr(obs, 0, 0, (0.0, 0.0, 0.0), cdr.OdometryTemplate("odom", "base_link"))
    assert [t for t, _ in raws] == [t for t, _ in msgs]
    node = ControllerNode()
    try:
        callbacks = {s.topic_name.lstrip("/"): s.callback for s in node.subscriptions}
        for topic, raw in raws:               # the node subscribes raw: CDR bytes
            callbacks[topic](raw)
    finally:
        node.destroy_node()
    by_node, calls[:] = list(calls), []
    check = RobotCheck(0, RobotController(load_params()))
    for topic, msg in msgs:
        check.feed(topic, 0, msg)
    assert by_node == calls == [("feed", t) for t in topics.INPUTS[:-1]] + [("pose", topics.ODOM)]
    assert node.robot.decision() == check.ctrl.decision()
    assert node.steps == check.steps_run == 1
