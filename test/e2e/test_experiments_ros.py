"""Experiments on the ROS 2 stack through the orchestrator: locally, and on Dask with a killed worker.

Each ROS run is one ``repatt-swarm`` (lockstep, composed, loopback, a domain id of its
own); the rows go to the same results table as the engine's.  On a LocalCluster of two
worker processes, one worker is SIGKILLed while its run's swarm is running: the swarm
dies with it (no process left holding a domain id), the scheduler runs that run again
on a worker, and every row equals the local sweep's except its wall time and real-time
factor (lockstep runs are deterministic).
"""
import csv
import os
from pathlib import Path
import signal
import threading

import pytest

from helpers import wait_until
from repatt_ros.tools.experiments.definitions import load_experiment
from repatt_ros.tools.experiments.runner import run_experiment

TINY_ROS = Path(__file__).resolve().parents[1] / "tools" / "data" / "tiny_ros.yaml"
TIMING = ("wall_time", "real_time_factor")


def _rows(folder):
    with open(Path(folder) / "results.csv", newline="") as f:
        return sorted(({k: v for k, v in r.items() if k not in TIMING} for r in csv.DictReader(f)),
                      key=lambda r: (r["cell"], r["rep"]))


@pytest.fixture(scope="module")
def local(tmp_path_factory):
    """Run the four runs of tiny_ros on local workers (2); (the folder, the summary)."""
    out = tmp_path_factory.mktemp("local")
    s = run_experiment(load_experiment(str(TINY_ROS)), out, workers=2, progress=False)
    return out, s


def test_ros_runs_fill_the_same_table_and_resume(local):
    out, s = local
    assert s["runs_done_now"] == 4 and s["platforms"] == ["ros"]
    rows = _rows(out)
    assert len(rows) == 4 and len({(r["cell"], r["rep"]) for r in rows}) == 4
    exp = load_experiment(str(TINY_ROS))
    engine = exp.on_platform("engine")
    for r in rows:
        cell = next(c for c in exp.cells() if c.key == r["cell"])
        assert r["platform"] == "ros" and r["robots"] == "2" and r["total_targets"] == "4"
        assert int(r["seed"]) == exp.seed(cell, int(r["rep"])) == engine.seed(cell, int(r["rep"]))
        assert len(r["commit"]) == 40 and r["tree_clean"] in ("True", "False")
        assert float(r["sim_time"]) <= 120.0 + 1e-9
    with open(Path(out) / "results.csv", newline="") as f:
        assert all(float(r["real_time_factor"]) > 0 for r in csv.DictReader(f))
    again = run_experiment(exp, out, workers=2, progress=False)
    assert again["runs_done_now"] == 0 and again["runs_skipped"] == 4


def _swarms(psutil, parent_pids):
    """{pid: parent pid} of the repatt-swarm processes whose parent is one of ``parent_pids``."""
    out = {}
    for p in psutil.process_iter(["pid", "ppid", "cmdline"]):
        cmd = p.info["cmdline"] or []
        if "repatt_ros.tools.swarm" in cmd and p.info["ppid"] in parent_pids:
            out[p.info["pid"]] = p.info["ppid"]
    return out


def test_a_killed_dask_worker_has_its_run_redone_with_the_same_row(local, tmp_path):
    distributed = pytest.importorskip("distributed")
    psutil = pytest.importorskip("psutil")
    exp = load_experiment(str(TINY_ROS))
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        done = {}

        def sweep():
            try:
                done["summary"] = run_experiment(exp, tmp_path / "dask", client=client, progress=False)
            except BaseException as exc:          # noqa: B902 - reported by the test below
                done["error"] = exc
        thread = threading.Thread(target=sweep)
        thread.start()
        found = {}

        def a_swarm_runs():
            workers = set(client.run(os.getpid).values())
            found.update(_swarms(psutil, workers))
            return bool(found) or not thread.is_alive()
        wait_until(a_swarm_runs, timeout=300, what="a repatt-swarm on a Dask worker")
        assert found, f"the sweep ended before a swarm was seen: {done}"
        swarm, worker = next(iter(found.items()))
        os.kill(worker, signal.SIGKILL)           # the worker, during its run
        wait_until(lambda: not psutil.pid_exists(swarm) or psutil.Process(swarm).status() == "zombie",
                   timeout=60, what="the killed worker's swarm to die with it")
        thread.join(timeout=600)
        assert not thread.is_alive() and "error" not in done, done.get("error")
    assert done["summary"]["runs_done_now"] == 4
    assert _rows(tmp_path / "dask") == _rows(local[0])


def test_a_ros_run_past_its_time_limit_is_killed_and_named(tmp_path):
    psutil = pytest.importorskip("psutil")
    from repatt_ros.tools.experiments.platforms import run_ros, RunFailed
    exp = load_experiment(str(TINY_ROS))
    cell = exp.cells()[0]
    before = set(_swarms(psutil, {os.getpid()}))
    with pytest.raises(RunFailed, match=r"ran longer than 1 s \(wall\) and was killed"):
        run_ros(cell.overrides, exp.seed(cell, 0), time_limit=1.0)
    assert set(_swarms(psutil, {os.getpid()})) == before          # no swarm left behind


def test_the_printed_command_recomputes_a_ros_row(local):
    import json
    import shlex
    import subprocess
    import sys
    from repatt_ros.tools.experiments.cli import sim_command
    exp = load_experiment(str(TINY_ROS))
    row = _rows(local[0])[0]
    cell = next(c for c in exp.cells() if c.key == row["cell"])
    argv = shlex.split(sim_command(exp, cell, int(row["rep"])))
    assert argv[0] == "repatt-swarm" and argv[argv.index("--seed") + 1] == row["seed"]
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    proc = subprocess.run([sys.executable, "-m", "repatt_ros.tools.swarm", *argv[1:]], capture_output=True,
                          text=True, timeout=600, env=env)
    assert proc.returncode == 0, proc.stderr[-2000:]
    s = json.loads(proc.stdout)
    assert ("" if s["t90"] is None else repr(float(s["t90"]))) == row["t90"]
    assert str(s["delivered"]) == row["delivered"] and str(s["censored"]) == row["censored"]
    assert repr(float(s["sim_time"])) == row["sim_time"]


def test_the_sweep_s_bar_shows_the_sim_time_of_a_ros_run_before_it_ends(tmp_path):
    # issue 33: the bar of a ROS sweep moved only when a run ended (72 s to its first update);
    # its postfix now shows each running run's simulated time (the swarm's --progress-file).
    # tiny_ros's first cell with no targets and a 600 s cap: a run of several seconds
    import re
    import subprocess
    import sys
    import yaml
    d = yaml.safe_load(TINY_ROS.read_text())
    d.update(name="tiny_ros_long", repetitions=1, time_cap=600)
    d["base"]["world.targets"] = 0
    d["axes"] = {"algorithm": {"random_walk": d["axes"]["algorithm"]["random_walk"]}}
    d.pop("compare")
    definition = tmp_path / "tiny_ros_long.yaml"
    definition.write_text(yaml.safe_dump(d))
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    proc = subprocess.run([sys.executable, "-m", "repatt_ros.tools.experiments.cli", "run", str(definition),
                           "--out", str(tmp_path / "out"), "--workers", "1"],
                          capture_output=True, text=True, timeout=600, env=env)
    assert proc.returncode == 0, proc.stderr[-2000:]
    states = re.split(r"[\r\n]", proc.stderr)
    # "0/1" in the same state of the bar: shown before the run ended
    before = [float(m.group(1)) for s in states
              if (m := re.search(r"\b0/1 \[.*running: sim (\d+\.\d) s\]", s))]
    assert before and max(before) > 0.0, proc.stderr[-2000:]
    assert len(_rows(tmp_path / "out")) == 1
