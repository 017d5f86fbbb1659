"""world_node as a process: ``--help`` and the lockstep connect_timeout (own ROS_DOMAIN_ID, see conftest)."""
import os
import subprocess
import sys
import threading

from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from repatt_ros.ros.controller_node import ControllerNode
from repatt_ros.ros.node_params import TABLES
from repatt_ros.ros.wire import topics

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


def test_missing_controller_exits_1_naming_the_robot_that_never_came(ros):
    # 2 robots, 1 controller: once no new connection came for connect_timeout s, exit 1
    ctrl = ControllerNode(namespace=topics.robot_namespace(0), parameter_overrides=[
        Parameter("robot_id", value=0), Parameter("lockstep", value=True)])
    ex = SingleThreadedExecutor()
    ex.add_node(ctrl)
    thread = threading.Thread(target=ex.spin, daemon=True)
    thread.start()
    try:
        res = subprocess.run([*WORLD, "--ros-args", "-p", "robots:=2", "-p", "targets:=0",
                              "-p", "world_size:=10.0", "-p", "connect_timeout:=3.0"],
                             capture_output=True, text=True, timeout=300, env=dict(os.environ))
    finally:
        ex.shutdown()
        thread.join(timeout=120.0)   # returns once spin ends; a loaded machine is slow
        ctrl.destroy_node()
    assert res.returncode == 1, res.stderr
    line = [x for x in res.stderr.splitlines() if x.startswith("world_node: error: ")]
    assert len(line) == 1, res.stderr
    assert "no new controller connected for 3 s (connect_timeout)" in line[0]
    assert "1 of 2 robots never came: robot_1" in line[0]
    assert ctrl.steps == 0                         # the world never started


def test_a_retired_parameter_is_refused_in_one_line_not_ignored():
    # rclpy ignores a -p of a parameter the node does not declare; overrides and config_file
    # were the world's, so a command line of the old code stops here, naming the new way
    res = subprocess.run([*WORLD, "--ros-args", "-p", "overrides:=world.start_mode=pose"],
                         capture_output=True, text=True, timeout=300, env=dict(os.environ))
    assert res.returncode == 2, res.stderr
    assert [x for x in res.stderr.splitlines() if x.startswith("world_node: ")] == [
        "world_node: error: parameter overrides: no longer a world_node parameter; use a params_file "
        "(config/params.yaml layout) or -p of a parameter"]
