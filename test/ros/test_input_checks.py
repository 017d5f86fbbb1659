"""Input checks at the node boundary, the protocol's frames and the diagnostics helpers (no rclpy)."""
import math
from types import SimpleNamespace

import pytest

from repatt_ros.core import frames
from repatt_ros.core.params import load_params
from repatt_ros.core.robot_controller import RobotController
from repatt_ros.ros.diagnostics import Every, status_values
from repatt_ros.ros.wire import protocol, topics
from repatt_ros.ros.wire.input_checks import bumper_ok, DropCounts, mic_ok, pose_ok

NAN, INF = float("nan"), float("inf")


@pytest.mark.parametrize("value, ok", [(0.0, True), (0.5, True), (1e30, True), (NAN, False),
                                       (INF, False), (-INF, False), (-1.0, False), (-1e-9, False)])
def test_mic_intensity_must_be_finite_and_not_negative(value, ok):
    assert mic_ok(value) is ok


@pytest.mark.parametrize("pose, ok", [((1.0, -2.0, 0.0, 1.0), True), ((NAN, 0.0, 0.0, 1.0), False),
                                      ((0.0, INF, 0.0, 1.0), False), ((0.0, 0.0, NAN, 1.0), False),
                                      ((0.0, 0.0, 0.0, -INF), False)])
def test_pose_must_be_finite(pose, ok):
    assert pose_ok(*pose) is ok


@pytest.mark.parametrize("bumper, state, ok", [(0, 0, True), (1, 1, True), (2, 1, True),
                                               (7, 1, False), (3, 0, False), (-1, 1, False),
                                               (0, 2, False)])
def test_bumper_codes_are_kobukis(bumper, state, ok):
    assert bumper_ok(bumper, state) is ok


def test_feed_drops_bad_values_and_the_robot_keeps_the_last_valid_one():
    robot = RobotController(load_params())
    mic = lambda v: SimpleNamespace(data=v)   # noqa: E731 - a decoded Float32
    assert protocol.feed(robot, topics.MIC_REPULSION, mic(0.25)) is True
    assert protocol.feed(robot, topics.MIC_ATTRACTION, mic(0.5)) is True
    for bad in (NAN, -1.0, INF):
        assert protocol.feed(robot, topics.MIC_REPULSION, mic(bad)) is False
        assert protocol.feed(robot, topics.MIC_ATTRACTION, mic(bad)) is False
    assert (robot.rep, robot.att) == (0.25, 0.5)
    assert protocol.feed(robot, topics.BUMPER, SimpleNamespace(data=[7, 1])) is False
    assert robot.bumper is None
    assert protocol.feed(robot, topics.BUMPER, SimpleNamespace(data=[0, 1])) is True
    assert robot.bumper == 0


def odometry(x, y, qz, qw):
    return SimpleNamespace(pose=SimpleNamespace(pose=SimpleNamespace(
        position=SimpleNamespace(x=x, y=y), orientation=SimpleNamespace(z=qz, w=qw))))


def test_valid_pose_decodes_and_a_non_finite_one_is_none():
    qz, qw = frames.quaternion_from_yaw(0.5)
    assert protocol.decode_valid_pose(odometry(1.0, 2.0, qz, qw)) == pytest.approx((1.0, 2.0, 0.5))
    assert protocol.decode_valid_pose(odometry(NAN, 2.0, qz, qw)) is None
    assert protocol.decode_valid_pose(odometry(1.0, 2.0, qz, INF)) is None


def test_drop_counts():
    d = DropCounts(("a", "b"))
    d.drop("a")
    d.drop("a")
    d.drop("c")
    assert d.as_dict() == {"a": 2, "b": 0, "c": 1} and d.total == 3


def test_frame_ids_per_robot_and_for_a_single_robot():
    assert topics.robot_frame_prefix(3) == "robot_3/"
    assert topics.frame_ids(topics.robot_frame_prefix(3)) == ("robot_3/odom", "robot_3/base_link")
    assert topics.frame_ids() == ("odom", "base_link")      # a real robot: the driver's names
    assert topics.WORLD_FRAME == "world"


def test_every_is_due_once_per_whole_second_of_its_time_base():
    e = Every(1.0)
    ns = [k * 25_000_000 for k in range(121)]          # 40 Hz steps, 0 .. 3 s
    due = [t for t in ns if e.due(t)]
    assert due == [1_000_000_000, 2_000_000_000, 3_000_000_000]
    e = Every(1.0)
    assert e.due(3_500_000_000) and not e.due(3_900_000_000) and e.due(4_000_000_000)


def test_status_values():
    got = dict(status_values(40, 40.0, 12.5, {"mic/repulsion": 2, "odom": 1}, "robot_1: cmd_vel"))
    assert got == {"steps": "40", "step_rate_hz": "40", "wall_step_rate_hz": "12.5",
                   "dropped_total": "3", "dropped/mic/repulsion": "2", "dropped/odom": "1",
                   "laggards": "robot_1: cmd_vel"}
    assert "laggards" not in dict(status_values(0, 0.0, 0.0, {}, None))
    assert math.isfinite(float(got["step_rate_hz"]))
