"""One Params into every node (issue 28 item 4): validated once at the edge, handed over whole.

* composed (``repatt-swarm``, the default): the run's Params are checked while the command
  line is read, then the world node and every controller node take them as they are: no
  schema check of a Rep-Att key while the nodes are built, whatever the number of robots;
* across a process boundary (``--processes``, ``--workers``) they travel as one params file
  (config/params.yaml layout) written once; a child reads it (``params_file``, ``--params``)
  and gets the values the composed nodes have.
"""
from __future__ import annotations

import os
import subprocess
import sys

import pytest

from helpers import CheckSpy, service_answer, wait_until
from repatt_ros.core.params import load_params
from repatt_ros.core.run_params import CONTROLLER_KEYS

pytest.importorskip("rclpy")
pytest.importorskip("pybullet")

RUN = ["--targets", "4", "--world-size", "10", "--set", "controller.gain_attract=5",
       "--set", "signal.c_max=2.5", "--set", "watchdog_timeout=2"]


class FakeChildren:
    """Stands in for repatt-swarm's Children: records each command line, starts nothing."""

    def __init__(self, logdir):
        self.logdir = logdir
        self.argv: dict[str, list[str]] = {}

    def start(self, name, argv):
        self.argv[name] = argv


def _args(argv):
    from repatt_ros.tools.swarm.cli import _settings, build_parser
    args = build_parser().parse_args(argv)
    return args, _settings(args)


def _composed(robots: int, monkeypatch):
    """(Rep-Att checks while reading the command line, while building the nodes) of a composed run."""
    from repatt_ros.tools.swarm.cli import _settings, _world_node, build_parser
    from repatt_ros.tools.swarm.processes import start_controllers
    args = build_parser().parse_args(["--robots", str(robots), *RUN])
    spy = CheckSpy(monkeypatch)
    params, values = _settings(args)          # the edge: config/params.yaml, the scenario, the flags
    edge = spy.schema()
    spy.keys.clear()
    nodes = [_world_node(args, params)]
    try:
        start_controllers(args, params, values, FakeChildren(None), nodes)
        assert len(nodes) == 1 + robots
        assert all(n.params is params for n in nodes)          # one Params, handed whole
        assert nodes[1].get_parameter("controller.gain_attract").value == 5.0   # ros2 param get
        return edge, spy.schema()
    finally:
        for n in nodes:
            n.destroy_node()


def test_a_composed_run_checks_its_params_once_for_any_number_of_robots(ros, monkeypatch):
    edge_1, nodes_1 = _composed(1, monkeypatch)
    edge_4, nodes_4 = _composed(4, monkeypatch)
    assert nodes_1 == nodes_4 == []                     # the nodes check no Rep-Att key again
    assert edge_1.count("controller.gain_attract") == edge_4.count("controller.gain_attract")
    assert sorted(edge_1) == sorted(edge_4)             # the same checks for 1 robot as for 4
    # the edge checks a key once per layer that gives it: config/params.yaml and --set
    assert edge_4.count("controller.gain_attract") == 2 and edge_4.count("signal.c_max") == 2


def test_processes_and_workers_children_get_one_params_file(tmp_path):
    from repatt_ros.ros.controller_group import build_parser, group_params
    from repatt_ros.tools.swarm.processes import start_controllers
    for mode in ("--processes", "--workers"):
        extra = ["--processes"] if mode == "--processes" else ["--workers", "2"]
        args, (params, values) = _args(["--robots", "3", *RUN, *extra])
        children = FakeChildren(tmp_path / mode.strip("-"))
        children.logdir.mkdir()
        start_controllers(args, params, values, children, [])
        files = set()
        for argv in children.argv.values():
            text = " ".join(argv)
            assert not any(f" {k}:=" in text or f"--set {k}=" in text for k in CONTROLLER_KEYS), text
            if mode == "--processes":
                files |= {a.split(":=", 1)[1] for a in argv if a.startswith("params_file:=")}
                assert "watchdog_timeout:=2.0" in argv
            else:
                files.add(argv[argv.index("--params") + 1])
                group, own = group_params(build_parser().parse_args(argv[3:]))
                assert group == params                       # the same values as composed
                assert own == {**values, "lockstep": True}
        assert files == {str(children.logdir / "params.yaml")}  # one file for every child
        assert load_params(files.pop()) == params


def test_a_processes_child_has_the_composed_values(ros, tmp_path):
    """A ``--processes`` child started from its command line declares the values a composed node has."""
    import rclpy
    from rclpy.parameter import parameter_value_to_python
    from rclpy.parameter_client import AsyncParameterClient
    from repatt_ros.ros.controller_group import compose
    from repatt_ros.tools.swarm.processes import start_controllers
    args, (params, values) = _args(["--robots", "1", *RUN, "--processes"])
    children = FakeChildren(tmp_path)
    start_controllers(args, params, values, children, [])
    names = [*CONTROLLER_KEYS, "watchdog_timeout", "seed", "lockstep", "params_file"]
    composed = compose([0], params, values, batch=False)[0]
    want = {n: composed.get_parameter(n).value for n in names}
    composed.destroy_node()
    assert want["params_file"] == ""                      # composed: the Params, not a file
    child = subprocess.Popen(children.argv["robot_0"], stdout=subprocess.DEVNULL,
                             stderr=subprocess.PIPE, text=True, env=dict(os.environ))
    node = rclpy.create_node("one_params_probe")
    try:
        client = AsyncParameterClient(node, "/robot_0/controller_node")
        wait_until(lambda: client.services_are_ready() or child.poll() is not None, 300,
                   "the child's parameter services")
        assert child.poll() is None, child.stderr.read()
        # asked again while no answer comes: a service just discovered can lose a call
        answer = service_answer(lambda: client.get_parameters(names), what="the child's parameters",
                                spin=lambda: rclpy.spin_once(node, timeout_sec=0.05))
        got = dict(zip(names, map(parameter_value_to_python, answer.values)))
    finally:
        node.destroy_node()
        child.terminate()
        try:
            child.wait(timeout=120)
        except subprocess.TimeoutExpired:
            child.kill()
            child.wait()
    assert got.pop("params_file") == str(tmp_path / "params.yaml")
    want.pop("params_file")
    assert got == want and got["controller.gain_attract"] == 5.0 and got["signal.c_max"] == 2.5


def test_a_bad_params_file_stops_a_group_with_one_line(tmp_path):
    path = tmp_path / "params.yaml"
    path.write_text("signal:\n  queue: 0\n")
    proc = subprocess.run([sys.executable, "-m", "repatt_ros.ros.controller_group", "--robots", "0",
                           "--params", str(path)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "controller_group: error: signal.queue: 0 is out of range; expected int in [1, 100000] readings"]
