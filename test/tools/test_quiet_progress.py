"""Progress on stderr also under --json, none with --quiet (issue 33 item 4).

``repatt-sim --json`` shows its bar once a run has stepped 2 s (short runs stay silent),
``repatt-experiments run --json`` shows its bar, and ``--quiet`` prints none.
"""
import json
import os
from pathlib import Path
import subprocess
import sys

ROOT = Path(__file__).resolve().parents[2]
TINY = ROOT / "test" / "tools" / "data" / "tiny_experiment.yaml"


def _run(argv, env=None):
    env = env or dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.run([sys.executable, *map(str, argv)], capture_output=True, text=True,
                          timeout=900, env=env, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout), proc.stderr


def test_a_repatt_sim_json_run_past_the_delay_shows_its_bar_on_stderr_and_quiet_none():
    # the delay (2 s of stepping by default) set to 0, so that the test does not race the clock
    argv = ["-m", "sim_world.cli", "--robots", "3", "--targets", "4", "--time-cap", "5", "--json"]
    env = dict(os.environ, REPATT_PROGRESS_DELAY_S="0")
    out, err = _run(argv, env={**env, "PYTHONPATH": str(ROOT)})
    assert out["sim_time"] > 0
    assert "simulating: 100%" in err and "5/5 sim s" in err, err[-1000:]
    _, err = _run(argv + ["--quiet"], env={**env, "PYTHONPATH": str(ROOT)})
    assert "simulating" not in err


def test_a_short_repatt_sim_json_run_stays_silent():
    out, err = _run(["-m", "sim_world.cli", "--robots", "3", "--targets", "4", "--time-cap", "5", "--json"])
    assert out["sim_time"] > 0 and "simulating" not in err


def test_repatt_experiments_run_json_shows_its_bar_and_quiet_none(tmp_path):
    base = ["-m", "repatt_ros.tools.experiments.cli", "run", TINY, "--reps", "1", "--workers", "1", "--json"]
    out, err = _run(base + ["--out", tmp_path / "a"])
    assert out["runs_done_now"] > 0 and "tiny:" in err and "run" in err
    out, err = _run(base + ["--out", tmp_path / "b", "--quiet"])
    assert out["runs_done_now"] > 0 and "tiny:" not in err
