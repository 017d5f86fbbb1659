"""One parameter set per run (issue 22): every part gets the same values, defaults come from config/.

* ``repatt-swarm --set signal.c_max=...`` reaches the world (its acoustics, ``world.p``)
  and every controller; ``--world-set`` is its deprecated alias; a key no part reads is
  refused by name; a flag and ``--set`` that disagree are refused;
* the command-line defaults, choices and help texts are the schema's (config/params.yaml
  and the scenario file), so a default written twice fails here;
* a log recorded before the change (``data/pre_issue22_run.mcap``: ``repatt-swarm --robots 2
  --distribution uniform --world-size 10 --targets 6 --seed 3 --time-cap 4 --record ...
  --set signal.c_max=5.0 --set controller.capacity=1`` at 04fb3f7) still summarises and
  re-checks;
* every console script and documented ``python -m`` path starts (``--help``).
"""
from __future__ import annotations

import json
import os
from pathlib import Path
import re
import subprocess
import sys

import pytest

from repatt_ros.core.params import load_params, ParamError, SCHEMA
from repatt_ros.core.run_params import FLAG_KEYS, layered_params, scenario_file

ROOT = Path(__file__).resolve().parents[2]
OLD_LOG = Path(__file__).parent / "data" / "pre_issue22_run.mcap"
BIN = Path(sys.executable).parent


def _parsers():
    from repatt_ros.tools.swarm.cli import build_parser as swarm, DEFAULT_SCENARIO
    from sim_world.cli import build_parser as sim
    return {"repatt-swarm": (swarm(), layered_params([scenario_file(DEFAULT_SCENARIO)])),
            "repatt-sim": (sim(), load_params())}


@pytest.mark.parametrize("command", ["repatt-swarm", "repatt-sim"])
def test_command_line_defaults_are_the_schemas(command):
    """Each flag of a config key has the schema's choices and type and no default of its own.

    Its help names the default of config/ (config/params.yaml; repatt-swarm: with its scenario file).
    """
    ap, defaults = _parsers()[command]
    flags = [a for a in ap._actions if a.dest in FLAG_KEYS]
    assert len(flags) >= 9
    for action in flags:
        sec, name = FLAG_KEYS[action.dest].split(".")
        spec = SCHEMA[sec][name]
        assert action.default is None, f"{command} {action.option_strings}: a default of its own"
        if spec.kind is str:
            assert tuple(action.choices) == spec.choices
        else:
            assert action.type is spec.kind
        value = defaults.get(FLAG_KEYS[action.dest])
        shown = f"{value:g}" if isinstance(value, float) else str(value)
        assert f"default {shown} " in action.help, (command, action.help)


def test_the_paper_scenario_is_make_runs():
    """The Makefile names the scenario; it keeps seed 1 and cap 3000 s, the rest config/params.yaml's."""
    p = layered_params([scenario_file("paper")])
    assert (p.run.seed, p.run.time_cap) == (1, 3000.0)
    assert p.replace(run__seed=0, run__time_cap=5000.0) == load_params()
    assert "--scenario paper" in (ROOT / "Makefile").read_text()
    with pytest.raises(ParamError, match="--scenario nowhere"):
        scenario_file("nowhere")


def _settings(argv):
    from repatt_ros.tools.swarm.cli import _settings, build_parser
    args = build_parser().parse_args(argv)
    return args, _settings(args)


def test_set_is_one_value_for_every_part(capsys):
    args, (params, values) = _settings(["--robots", "3", "--set", "signal.c_max=0.05",
                                        "--set", "watchdog_timeout=2"])
    assert params.signal.c_max == 0.05
    assert (params.world.robots, params.run.seed, params.run.time_cap) == (3, 1, 3000.0)  # scenario's
    # the controllers' own node parameters; the Rep-Att keys stay in the Params, and the
    # command line is not written back to (the run reads the Params)
    assert values == {"seed": 1, "lockstep": True, "use_sim_time": True, "watchdog_timeout": 2.0}
    assert (args.robots, args.seed, args.time_cap) == (3, None, None)
    _, (again, _) = _settings(["--robots", "3", "--world-set", "signal.c_max=0.05"])
    assert again == params
    assert capsys.readouterr().err.count("--world-set is deprecated") == 1


@pytest.mark.parametrize("argv, words", [
    (["--set", "run.idealized_form=printed"], "run.idealized_form: no part of a repatt-swarm run"),
    (["--set", "swarm.seed=3"], "unknown section 'swarm'"),
    (["--robots", "3", "--set", "world.robots=4"], "world.robots given twice"),
    (["--set", "signal.c_max=-1"], "signal.c_max: -1.0 is out of range"),
    (["--set", "params_file=x.yaml"], "params_file: unknown parameter"),     # the run's own
])
def test_bad_sets_are_refused_by_name(argv, words):
    with pytest.raises(ParamError, match=re.escape(words)):
        _settings(argv)


@pytest.mark.ros
def test_world_and_controllers_use_the_value_of_set(tmp_path):
    """Composed as repatt-swarm does: the world's acoustics and every controller read signal.c_max = 0.05."""
    import rclpy
    from repatt_ros.ros.controller_group import compose
    from repatt_ros.tools.swarm.cli import _world_node
    args, (params, values) = _settings(["--robots", "2", "--targets", "0", "--world-size", "10",
                                        "--set", "signal.c_max=0.05", "--set", "world.nest_radius=0.8"])
    rclpy.init()
    try:
        world = _world_node(args, params)
        nodes = compose(range(2), params, values)
        try:
            assert world.params is params and all(n.params is params for n in nodes)   # handed whole
            assert world.world.p.c_max == 0.05 and world.params.signal.c_max == 0.05
            assert world.world.scenario.nest_radius == 0.8
            for node in nodes:
                assert node.get_parameter("signal.c_max").value == 0.05
                assert node.get_parameter("world.nest_radius").value == 0.8
                assert node.params.signal.c_max == 0.05
        finally:
            for n in [world, *nodes]:
                n.destroy_node()
    finally:
        rclpy.shutdown()


def _run(argv, timeout=600):
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    return subprocess.run(argv, capture_output=True, text=True, timeout=timeout, env=env, cwd=ROOT)


@pytest.mark.ros
def test_a_log_of_the_old_code_still_replays():
    meta = _run([str(BIN / "repatt-replay"), "summary", str(OLD_LOG), "--json"])
    assert meta.returncode == 0, meta.stderr
    summary = json.loads(meta.stdout)
    assert summary["duration_s"] == 4.0 and "/robot_1/cmd_vel" in summary["topics"]
    check = _run([str(BIN / "repatt-replay"), "check", str(OLD_LOG), "--json"])
    assert check.returncode == 0, check.stderr
    result = json.loads(check.stdout)
    assert result["match"] is True and sorted(result["robots"]) == ["0", "1"], result
    assert all(r["steps"] == 161 and r["divergent_steps"] == 0 for r in result["robots"].values())


def _documented_modules() -> set[str]:
    """Every ``python -m repatt_ros...`` / ``sim_world...`` of the README, docs/ and the docstrings."""
    pages = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")),
             *sorted((ROOT / "repatt_ros").rglob("*.py")), *sorted((ROOT / "sim_world").rglob("*.py"))]
    text = "\n".join(p.read_text() for p in pages)
    return set(re.findall(r"python3? -m ((?:repatt_ros|sim_world)(?:\.\w+)*)\b(?!\.)", text))


def _console_scripts() -> list[str]:
    block = (ROOT / "setup.py").read_text().split("console_scripts")[1].split("]")[0]
    return re.findall(r'"([\w-]+) = ', block)


def test_the_lists_of_entry_points_are_found():
    assert {"repatt-swarm", "repatt-sim", "controller_node", "repatt-replay"} <= set(_console_scripts())
    assert "repatt_ros.tools.swarm" in _documented_modules()


@pytest.mark.ros
@pytest.mark.parametrize("argv", [[s] for s in _console_scripts()]
                         + [[sys.executable, "-m", m] for m in sorted(_documented_modules())])
def test_every_entry_point_starts(argv):
    exe = [str(BIN / argv[0])] if len(argv) == 1 else argv
    proc = _run(exe + ["--help"], timeout=300)
    assert proc.returncode == 0, proc.stderr[-1000:]
    assert "usage" in proc.stdout.lower() and "Traceback" not in proc.stderr
