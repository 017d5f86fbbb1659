"""The bus's values are, bit for bit, what the receivers decode from the messages' CDR bytes."""
from types import SimpleNamespace

import numpy as np
import pytest

from repatt_ros.core.params import load_params
from repatt_ros.core.policy import make_command
from repatt_ros.core.robot_controller import Decision, RobotController
from repatt_ros.ros.wire import bus_values as bv, cdr, protocol, topics


def observation(rng, n=5):
    return SimpleNamespace(
        x=rng.uniform(-20, 20, n), y=rng.uniform(-20, 20, n), yaw=rng.uniform(-4, 4, n),
        intensity=rng.exponential(0.3, (n, 2)), bumpers=((), (0,), (1, 2), (), (2,))[:n],
        targets=tuple(rng.uniform(-3, 3, (k % 3, 2)) for k in range(n)),
        carried=rng.integers(0, 5, n), processing=rng.random(n) < 0.3)


@pytest.mark.parametrize("lockstep", [True, False])
def test_observation_values_are_the_decoded_cdr(lockstep):
    rng = np.random.default_rng(4)
    for _ in range(40):
        obs = observation(rng)
        for i in range(5):
            odom = cdr.OdometryTemplate(f"robot_{i}/odom", f"robot_{i}/base_link")
            raws = protocol.observation_cdr(obs, i, 123_456_789, (0.1, -0.2, 0.3), odom, lockstep)
            values = bv.observation_values(obs, i, 123_456_789, odom.frame_id, lockstep)
            assert [t for t, _ in values] == [t for t, _ in raws]
            for (topic, raw), (_, value) in zip(raws, values):
                assert type(value) is not bytes
                if topic == topics.ODOM:
                    assert bv.odom_pose(value) == protocol.decode_valid_pose_raw(raw)
                    assert bv.odom_stamp_ns(value) == cdr.read_stamp(raw) == 123_456_789
                else:
                    assert value == protocol.RAW_DECODERS[topic](raw), topic


def test_a_controller_fed_values_decides_as_one_fed_bytes():
    rng = np.random.default_rng(5)
    a, b = RobotController(load_params(), seed=2), RobotController(load_params(), seed=2)
    odom = cdr.OdometryTemplate("odom", "base_link")
    for k in range(300):
        obs = observation(rng, 1)
        raws = protocol.observation_cdr(obs, 0, k, (0.0, 0.0, 0.0), odom)
        for (topic, raw), (_, value) in zip(raws[:-1], bv.observation_values(obs, 0, k, "odom")[:-1]):
            assert bv.feed_any(a, topic, raw) == bv.feed_any(b, topic, value)
        assert a.step(*bv.odom_pose(raws[-1][1])[1]) == b.step(*bv.odom_pose(
            bv.observation_values(obs, 0, k, "odom")[-1][1])[1])


@pytest.mark.parametrize("d", [Decision(0.605, 0.0, (1, 0), "searching", (0, 0, 0)),
                               Decision(0.0, -1.25, (0, 1), "acquiring", (1, 0, 1)),
                               Decision(0.1, 0.5, (0, 0), "homing", (0, 0, 1)),
                               Decision(0.0, 0.0, (1, 1), "avoiding", (0, 1, 0))])
def test_decision_values_write_the_command_the_bytes_write(d):
    by_bytes, by_values = make_command(2), make_command(2)
    bv.decode_commands_any(by_bytes, 1, dict(protocol.decision_cdr(d)))
    values = dict(bv.decision_bus_values(d))
    assert not any(type(v) is bytes for v in values.values())
    bv.decode_commands_any(by_values, 1, values)
    for field in by_bytes._fields:
        np.testing.assert_array_equal(getattr(by_bytes, field), getattr(by_values, field))
    assert by_values.linear[1] == d.linear and by_values.angular[1] == d.angular


def test_missing_outputs_mean_stand_still_searching_no_requests():
    cmd = make_command(1)
    cmd.linear[0], cmd.speaker[0] = 1.0, (True, False)
    bv.decode_commands_any(cmd, 0, dict.fromkeys(topics.OUTPUTS))
    assert (cmd.linear[0], cmd.angular[0], cmd.state[0]) == (0.0, 0.0, 0)
    assert cmd.speaker[0].tolist() == [True, False]          # a missing speaker: unchanged
    assert not (cmd.pickup[0] or cmd.finish_pickup[0] or cmd.deposit[0])


def test_a_float32_reading_is_rounded_as_the_wire_rounds_it():
    assert bv.as_float32(0.1) == cdr.read_float32(cdr.float32(0.1)) != 0.1


def _composed_run(tapped: bool, batch: bool, by_bus: bool = True, steps: int = 120):
    """World and 3 lockstep controllers composed in this process (as repatt-swarm); their poses.

    ``by_bus``: by the LocalBus (values), else over DDS (CDR bytes); ``tapped``: a tap
    takes every message as CDR bytes, as a recorder does.
    """
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from repatt_ros.ros.controller_batch import LockstepBatch
    from repatt_ros.ros.controller_node import ControllerNode
    from repatt_ros.ros.wire.local_bus import LocalBus
    from repatt_ros.ros.world_node import WorldNode
    world = WorldNode(parameter_overrides=[Parameter(k, value=v) for k, v in {
        "robots": 3, "targets": 12, "world_size": 8.0, "distribution": "two_clusters",
        "seed": 9, "max_steps": steps}.items()])

    def controller(i):
        return ControllerNode(namespace=topics.robot_namespace(i), parameter_overrides=[
            Parameter(k, value=v) for k, v in {"robot_id": i, "seed": 9, "lockstep": True,
                                               "frame_prefix": topics.robot_frame_prefix(i)}.items()])
    ctrls = [controller(i) for i in range(3)]
    bus, seen = LocalBus(), []
    for i, c in enumerate(ctrls):
        if by_bus:
            world.attach_local(i, c, bus)
    if batch:
        LockstepBatch(ctrls)
    if tapped:                       # as a recorder in the process: every message as CDR bytes
        world.tap = lambda topic, raw: seen.append(type(raw))
        for c in ctrls:
            c.tap = world.tap
    ex = SingleThreadedExecutor()
    for n in [world, *ctrls]:
        ex.add_node(n)
    try:
        from helpers import wait_until
        wait_until(lambda: ex.spin_once(timeout_sec=0.05) or world.done, 120.0, f"{steps} steps")
        return world.poses(), world.world.steps, set(seen), [c.robot.steps for c in ctrls]
    finally:
        for n in [world, *ctrls]:
            n.destroy_node()


def test_a_composed_run_by_values_is_the_run_by_cdr_bytes(ros):
    by_values = _composed_run(tapped=False, batch=True)
    by_dds = _composed_run(tapped=False, batch=False, by_bus=False)       # bytes, over DDS
    recorded = _composed_run(tapped=True, batch=True)                     # values, and a tap
    assert recorded[2] == {bytes} and by_values[1] == by_dds[1] == recorded[1] == 120
    assert by_values[3] == recorded[3] == [121, 121, 121]    # step 0 and the 120 more (by the bus)
    assert min(by_dds[3]) >= 120                # over DDS the last observation may still be on its way
    assert by_values[0].tolist() == by_dds[0].tolist() == recorded[0].tolist()   # bit for bit
    assert np.abs(by_values[0][:, :2]).max() > 0.3                      # the robots moved
