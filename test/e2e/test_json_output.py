"""Every command's ``--json`` prints exactly one JSON document on stdout and nothing else.

Each command runs as a user runs it (a fresh process, its smallest options) and its whole
stdout is parsed with ``json.loads`` (which refuses anything before or after the document:
pybullet's ``argv[0]=``, a progress line, a second object).
"""
import json
import os
from pathlib import Path
import re
import subprocess
import sys

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("pybullet")

ROOT = Path(__file__).resolve().parents[2]
TINY = ROOT / "test" / "tools" / "data" / "tiny_experiment.yaml"


def run_json(argv, timeout=600, no_jit=True):
    """Run ``python ARGV`` (a module with ``-m`` or a script) and return its stdout parsed whole."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    if no_jit:
        env["REPATT_NO_JIT"] = "1"
    proc = subprocess.run([sys.executable, *map(str, argv)], capture_output=True, text=True,
                          timeout=timeout, env=env, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip(), proc.stderr[-2000:]
    return json.loads(proc.stdout)


def dom():
    return ["--domain-id", os.environ["ROS_DOMAIN_ID"]]


def test_repatt_swarm_json_is_one_document(tmp_path):
    s = run_json(["-m", "repatt_ros.tools.swarm", "--robots", "1", "--world-size", "10",
                  "--targets", "2", "--time-cap", "0.5", "--json", *dom()])
    assert s["steps"] == 20 and s["published"]["/clock"] == 21
    s = run_json(["-m", "repatt_ros.tools.swarm", "--robots", "1", "--world-size", "10",
                  "--targets", "2", "--time-cap", "0.5", "--json", "--processes", *dom()])
    assert s["mode"] == "processes" and s["steps"] == 20


def test_repatt_swarm_json_shows_its_progress_on_stderr_and_quiet_nothing():
    # issue 33: a --json run was silent on stderr for its whole run (22 s for 8 processes)
    argv = [sys.executable, "-m", "repatt_ros.tools.swarm", "--robots", "1", "--world-size", "10",
            "--targets", "2", "--time-cap", "0.5", "--json", *dom()]
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    for quiet in (False, True):
        proc = subprocess.run(argv + (["--quiet"] if quiet else []), capture_output=True, text=True,
                              timeout=600, env=env, cwd=ROOT)
        assert proc.returncode == 0, proc.stderr[-2000:]
        assert json.loads(proc.stdout)["steps"] == 20          # stdout: the one object
        if quiet:
            assert proc.stderr == ""
        else:          # the bar, its last state the run's end: sim time and real-time factor
            bar = proc.stderr.replace("\r", "\n").splitlines()
            assert any(re.search(r"^delivered: .*\bsim 0\.5 s, [\d.]+x real time", x) for x in bar), bar


def test_repatt_sim_and_experiments_json(tmp_path):
    s = run_json(["-m", "sim_world.cli", "--robots", "3", "--targets", "4", "--time-cap", "5",
                  "--json"])
    assert s["sim_time"] == pytest.approx(5.0, abs=0.05)
    s = run_json(["-m", "repatt_ros.tools.experiments.cli", "run", TINY, "--reps", "1", "--workers", "1",
                  "--out", tmp_path / "exp", "--json"])
    assert s


def test_repatt_replay_json_for_every_verb(recorded_run, tmp_path):
    log = recorded_run[0]
    assert run_json(["-m", "repatt_ros.tools.replay.cli", "summary", log, "--json"])["messages"] > 0
    assert run_json(["-m", "repatt_ros.tools.replay.cli", "check", log, "--json"])["match"] is True
    assert run_json(["-m", "repatt_ros.tools.replay.cli", "render", log, "--out", tmp_path / "frames",
                     "--every", "2.5", "--dpi", "20", "--json"])["frames"] == 3
    assert run_json(["-m", "repatt_ros.tools.replay.cli", "play", log, "--rate", "0",
                     "--wait-for-subscribers", "0", *dom(), "--json"])["messages"] > 0


def test_fit_sound_and_mic_json(tmp_path, two_tone_wav):
    csv = tmp_path / "fake.csv"
    subprocess.run([sys.executable, "-m", "repatt_ros.tools.sound_fit.cli", "--synthesize", str(csv),
                    "--runs", "2", "--seed", "1"], check=True, capture_output=True,
                   env=dict(os.environ, PYTHONPATH=str(ROOT)))
    assert run_json(["-m", "repatt_ros.tools.sound_fit.cli", csv, "--json"])["n_runs"] == 2
    assert run_json(["-m", "repatt_ros.tools.mic_cli", "analyse", two_tone_wav, "--json"])


def test_benches_and_scripts_json(recorded_run):
    assert run_json([ROOT / "bench" / "engine.py", "--json", "--sim-seconds", "1", "--seeds", "1",
                     "--reference-seconds", "1", "--only", "random_walk"], no_jit=False)
    assert run_json([ROOT / "bench" / "scale.py", "--json", "--robots", "36", "--models", "ideal",
                     "--sim-seconds", "1"], no_jit=False)
    assert run_json([ROOT / "bench" / "ros_swarm.py", "--json", "--robots", "1", "--sim-time", "0.5",
                     "--modes", "inline", "--no-extra"])
    r = run_json([ROOT / "scripts" / "fuzz_logs.py", "--json", "--cases", "2", "--log", recorded_run[0],
                  "--render-every", "0", "--play-every", "0", "--fit-sound-every", "0"])
    assert r["total"]["cases"] == 2 and r["total"]["misreads"] == 0
