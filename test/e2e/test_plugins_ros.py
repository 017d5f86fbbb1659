"""A plugin variant on the ROS 2 stack: composed and one process per robot, recorded, replayed identical.

``examples/plugins/memory.py`` (docs/extending.md) with ``--plugin``: the controllers, the
world node and the recorder all load it (the children by ``$REPATT_PLUGINS``), the run is
the same lockstep run in both layouts, and ``repatt-replay check --plugin`` re-executes every
robot's controller to the recorded decisions; without ``--plugin`` it says which plugin.
"""
import json
import os
from pathlib import Path
import subprocess
import sys

import pytest

ROOT = Path(__file__).resolve().parents[2]
MEMORY = str(ROOT / "examples" / "plugins" / "memory.py")
ARGS = ["--plugin", MEMORY, "--variant", "memory", "--set", "memory.arrive_radius=1.0",
        "--robots", "4", "--distribution", "two_clusters", "--world-size", "10", "--targets", "20",
        "--seed", "7", "--time-cap", "40", "--json", "--domain-id", os.environ["ROS_DOMAIN_ID"]]


def _run(module, args, timeout=600):
    env = dict(os.environ, PYTHONPATH=str(ROOT), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.pop("REPATT_PLUGINS", None)
    return subprocess.run([sys.executable, "-m", module, *args], capture_output=True, text=True,
                          timeout=timeout, env=env)


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    out = {}
    for mode, extra in (("composed", []), ("processes", ["--processes"])):
        path = tmp_path_factory.mktemp("plugin_ros") / f"{mode}.mcap"
        proc = _run("repatt_ros.tools.swarm", [*ARGS, *extra, "--record", str(path)])
        assert proc.returncode == 0, proc.stderr[-3000:]
        out[mode] = (path, json.loads(proc.stdout))
    return out


def test_composed_and_processes_run_the_same_memory_swarm(logs):
    a, b = logs["composed"][1], logs["processes"][1]
    assert a["delivered"] > 0
    assert (a["delivered"], a["steps"], a["t90"]) == (b["delivered"], b["steps"], b["t90"])


@pytest.mark.parametrize("mode", ["composed", "processes"])
def test_replay_check_with_the_plugin_says_identical_for_every_robot(logs, mode):
    proc = _run("repatt_ros.tools.replay.cli", ["check", str(logs[mode][0]), "--plugin", MEMORY])
    assert proc.returncode == 0, proc.stderr[-2000:]
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("robot_")]
    assert len(lines) == 4 and all("decisions identical to the recording" in ln for ln in lines), lines


def test_replay_check_without_the_plugin_names_it(logs):
    proc = _run("repatt_ros.tools.replay.cli", ["check", str(logs["composed"][0]), "--robot", "0"])
    assert proc.returncode == 2
    line = proc.stderr.strip().splitlines()[-1]
    assert "'memory' is not allowed" in line and f"the run used plugin {MEMORY}" in line


def test_a_turtlebot2_rehearsal_runs_the_plugin_variant_and_replays_identical(tmp_path):
    bin_dir = Path(sys.executable).parent
    out = tmp_path / "run"
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.pop("REPATT_PLUGINS", None)
    proc = subprocess.run([str(bin_dir / "repatt-turtlebot2"), "--sim", "--plugin", MEMORY, "--set",
                           "controller.variant=memory", "--duration", "3", "--out", str(out)],
                          capture_output=True, text=True, timeout=600, cwd=tmp_path, env=env)
    assert proc.returncode == 0, proc.stderr[-2000:]
    meta = json.loads((out / "logs" / "run_metadata.json").read_text())
    assert meta["controllers"][0]["params"]["controller.variant"] == "memory"
    res = subprocess.run([str(bin_dir / "repatt-replay"), "check", str(out / "run.mcap"), "--robot", "0",
                          "--no-lockstep", "--plugin", MEMORY], capture_output=True, text=True, timeout=600,
                         env=env)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "decisions identical to the recording" in res.stdout
    bad = subprocess.run([str(bin_dir / "repatt-turtlebot2"), "--sim", "--plugin", MEMORY, "--set",
                          "memory.arrive_radius=2", "--dry-run"], capture_output=True, text=True, timeout=120,
                         cwd=tmp_path, env=env)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1
    assert bad.stderr.startswith("repatt-turtlebot2: error: --set memory.arrive_radius: a plugin's key")
