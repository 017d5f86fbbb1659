"""repatt-sim: every distribution x variant x comm model, JSON keys, clear errors."""
import json
import subprocess
import sys

import pytest

from repatt_ros.core.variants import COMM_MODELS, VARIANTS
from sim_world import cli
from sim_world.layouts import DISTRIBUTIONS

KEYS = {"t90", "censored", "delivered", "total_targets", "sim_time", "wall_time", "steps", "seed",
        "variant", "distribution", "comm", "queue", "world_size"}


@pytest.mark.parametrize("dist", DISTRIBUTIONS)
def test_json_for_every_combination(dist, capsys):
    for variant in VARIANTS:
        for comm in COMM_MODELS:
            rc = cli.main(["--distribution", dist, "--variant", variant, "--comm", comm,
                           "--queue", "5", "--robots", "6", "--targets", "30", "--world-size", "20",
                           "--seed", "2", "--time-cap", "30", "--json"])
            assert rc == 0
            out = json.loads(capsys.readouterr().out)
            assert KEYS <= set(out)
            assert (out["distribution"], out["variant"], out["comm"]) == (dist, variant, comm)
            assert out["queue"] == 5 and out["world_size"] == 20.0 and out["seed"] == 2
            assert out["censored"] == (out["t90"] is None)
            assert out["sim_time"] <= 30.0 and out["total_targets"] == 30


def test_paper_scenario_json_reports_t90(capsys):
    assert cli.main(["--seed", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["robots"] == 36 and out["total_targets"] == 200 and out["world_size"] == 50.0
    assert not out["censored"] and 0 < out["t90"] < 5000 and out["delivered"] >= 180
    assert out["layout"] == "world file two_clusters.json"


def test_readable_summary_and_snapshots(tmp_path, capsys):
    rc = cli.main(["--robots", "6", "--targets", "30", "--world-size", "20", "--time-cap", "60",
                   "--snapshots", "10,20", "--out", str(tmp_path), "--signal-map"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "delivered" in text and "T90" in text
    for t in ("10", "20"):
        png = tmp_path / f"snapshot_{t}s.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_progress_bar_ends_at_100_percent_when_the_goal_ends_the_run_early(capsys):
    assert cli.main(["--robots", "6", "--targets", "30", "--world-size", "20", "--seed", "1",
                     "--time-cap", "3000"]) == 0
    cap = capsys.readouterr()
    simulated = float(cap.out.split(" s simulated")[0].rsplit(" in ", 1)[1])
    assert "censored" not in cap.out and simulated < 0.5 * 3000      # the goal ended it, long before the cap
    states = [part.strip() for part in cap.err.replace("\n", "\r").split("\r") if part.strip()]
    assert states[-1].startswith("simulating: 100%|")
    assert f"{simulated:.0f}/3000 sim s, delivered 27/30 (goal 27)" in states[-1]


def test_progress_is_the_nearer_of_the_time_cap_and_the_goal():
    assert cli.progress_percent(10.0, 100.0, 0, 27) == pytest.approx(10.0)
    assert cli.progress_percent(10.0, 1000.0, 9, 27) == pytest.approx(100.0 / 3)      # a third delivered
    assert cli.progress_percent(100.0, 100.0, 3, 27) == 100.0                         # at the cap
    assert cli.progress_percent(50.0, 3000.0, 28, 27) == 100.0                        # past the goal
    assert cli.progress_percent(50.0, 100.0, 0, 0) == 50.0                            # no goal


def test_invalid_yaml_config_is_one_line_naming_the_file_line_and_column(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("run:\n  seed: [1, 2\nworld:\n  robots: 3\n")       # an unclosed flow sequence
    proc = subprocess.run([sys.executable, "-m", "sim_world.cli", "--config", str(bad), "--json"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr == (f"repatt-sim: error: config file {bad} is not valid YAML: line 3, column 6: "
                           "expected ',' or ']', but got ':' (while parsing a flow sequence at line 2, "
                           "column 9)\n")


def test_set_and_flag_conflict_is_refused(capsys):
    assert cli.main(["--queue", "5", "--set", "signal.queue=6", "--json"]) == 2
    assert "given twice" in capsys.readouterr().err


@pytest.mark.parametrize("args, message", [
    (["--distribution", "spiral"], "invalid choice: 'spiral'"),
    (["--robots", "-3"], "world.robots: -3 is out of range"),
    (["--queue", "0"], "signal.queue: 0 is out of range"),
    (["--config", "/nonexistent/params.yaml"], "cannot read config file"),
    (["--set", "signal.nope=1"], "signal.nope: unknown key"),
    (["--snapshots", "ten"], "--snapshots 'ten'"),
])
def test_bad_input_exits_nonzero_with_one_line(args, message):
    proc = subprocess.run([sys.executable, "-m", "sim_world.cli", *args], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and "Traceback" not in proc.stderr
