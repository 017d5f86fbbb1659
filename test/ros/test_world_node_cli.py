"""world_node as a process: ``--help`` and the lockstep connect_timeout (own ROS_DOMAIN_ID, see conftest).

The connect_timeout tests cannot race the clock: a robot that must never come has no
controller at all, and the one that must come is connected before the world's clock starts.
"""
import os
import subprocess
import sys

from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from helpers import SpinThread, wait_until
from repatt_ros.ros.controller_node import ControllerNode
from repatt_ros.ros.node_params import TABLES
from repatt_ros.ros.wire import topics
from repatt_ros.ros.world_node import INPUTS, OUTPUTS, WorldNode

WORLD = [sys.executable, "-m", "repatt_ros.ros.world_node"]


def test_help_prints_the_parameters_and_exits_0():
    res = subprocess.run([*WORLD, "--help"], capture_output=True, text=True, timeout=120,
                         env=dict(os.environ))
    assert res.returncode == 0, res.stderr
    out = res.stdout
    assert out.startswith("usage: world_node")
    for name in TABLES["world_node"].params:        # every parameter, one entry each
        assert f"\n  {name} (default " in out
    assert "  connect_timeout (default 60.0; float in (0, inf) s, read-only)" in out
    assert "  robots (default 36; int in [1, 10000] robots, read-only)" in out
    assert "  step_timeout (default 5.0; float in (0, inf) s, read-only)\n" \
           "      s of wall time before the laggards of a step are logged" in out
    assert "step 0" not in res.stderr and "not connected" not in res.stderr   # no world ran


def test_missing_controllers_exit_1_naming_every_robot_that_never_came():
    # 2 robots and no controller process at all: nothing can connect, so however slow the
    # machine, once connect_timeout s passed without a new connection the process exits 1
    res = subprocess.run([*WORLD, "--ros-args", "-p", "robots:=2", "-p", "targets:=0",
                          "-p", "world_size:=10.0", "-p", "connect_timeout:=3.0"],
                         capture_output=True, text=True, timeout=300, env=dict(os.environ))
    assert res.returncode == 1, res.stderr
    line = [x for x in res.stderr.splitlines() if x.startswith("world_node: error: ")]
    assert len(line) == 1, res.stderr
    assert "no new controller connected for 3 s (connect_timeout)" in line[0]
    assert "2 of 2 robots never came: robot_0, robot_1" in line[0]
    assert "partly connected" not in line[0] and "step 0" not in res.stderr


def test_the_connect_timeout_names_the_robot_that_never_came_not_the_one_that_did(ros):
    # 2 robots, robot_0's controller connected to every topic before the world's clock starts
    # (matching needs no spinning; the world is spun only then), robot_1's never exists: the
    # world gives up after connect_timeout s naming robot_1 alone, and nothing stepped
    world = WorldNode(parameter_overrides=[Parameter(k, value=v) for k, v in {
        "robots": 2, "targets": 0, "world_size": 10.0, "connect_timeout": 3.0}.items()])
    ctrl = ControllerNode(namespace=topics.robot_namespace(0), parameter_overrides=[
        Parameter("robot_id", value=0), Parameter("lockstep", value=True)])
    per_robot = sorted(OUTPUTS + INPUTS)
    spin = None
    try:
        wait_until(lambda: {i: sorted(ts) for i, ts in world.unconnected().items()} == {1: per_robot},
                   what="robot_0's controller connected on every topic")
        spin = SpinThread(SingleThreadedExecutor(), (ctrl, world))
        wait_until(lambda: world.failed, what="the connect timeout")
        assert world.failed == ("no new controller connected for 3 s (connect_timeout); "
                                "1 of 2 robots never came: robot_1")
        assert not world.started and world.world.steps == 0 and ctrl.steps == 0
    finally:
        if spin is not None:
            spin.close()
        ctrl.destroy_node()
        world.destroy_node()


def test_a_retired_parameter_is_refused_in_one_line_not_ignored():
    # rclpy ignores a -p of a parameter the node does not declare; overrides and config_file
    # were the world's, so a command line of the old code stops here, naming the new way
    res = subprocess.run([*WORLD, "--ros-args", "-p", "overrides:=world.start_mode=pose"],
                         capture_output=True, text=True, timeout=300, env=dict(os.environ))
    assert res.returncode == 2, res.stderr
    assert [x for x in res.stderr.splitlines() if x.startswith("world_node: ")] == [
        "world_node: error: parameter overrides: no longer a world_node parameter; use a params_file "
        "(config/params.yaml layout) or -p of a parameter"]
