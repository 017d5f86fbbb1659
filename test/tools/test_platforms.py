"""The platform axis of experiment definitions, the plan, the distributions report (no ROS run)."""
import csv
import json
from pathlib import Path
import subprocess
import sys

import pytest

from repatt_ros.core.params import ParamError
from repatt_ros.tools.experiments import plan as plan_mod
from repatt_ros.tools.experiments.definitions import load_experiment
from repatt_ros.tools.experiments.reports.distributions import pair_tests, write_distribution_report
from repatt_ros.tools.experiments.runner import (check_workers, columns_for, ResultsTable, row_key,
                                                 run_experiment, run_keys)

DATA = Path(__file__).parent / "data"
TINY, TINY_ROS = DATA / "tiny_experiment.yaml", DATA / "tiny_ros.yaml"
ROOT = Path(__file__).resolve().parents[2]


def _write(tmp_path, text, name="d.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_platform_axis_levels_set_no_parameter_and_split_the_seeds(tmp_path):
    text = TINY.read_text().replace("axes:\n", "axes:\n  platform: [engine, ros]\n")
    exp = load_experiment(str(_write(tmp_path, text)))
    cells = exp.cells()
    assert len(cells) == 8
    both = [c for c in cells if c.levels["algorithm"] == "rep_att" and c.levels["q"] == "q5"]
    assert {exp.platform_of(c) for c in both} == {"engine", "ros"}
    assert both[0].overrides == both[1].overrides and "platform" not in both[0].overrides
    assert exp.seed(both[0], 0) != exp.seed(both[1], 0)           # independent samples
    ros = exp.on_platform("ros")
    assert [c.key for c in ros.cells()] == [c.key for c in cells if c.levels["platform"] == "ros"]
    ros_seeds = {exp.seed(c, 1) for c in cells if c.levels["platform"] == "ros"}
    assert {ros.seed(c, 1) for c in ros.cells()} == ros_seeds
    assert "platform" not in columns_for(exp)[2:6] and columns_for(exp).count("platform") == 1


def test_platform_flag_keeps_cells_and_seeds_and_the_key_tells_them_apart():
    exp = load_experiment(str(TINY))
    ros = exp.on_platform("ros")
    assert ros.platform == "ros" and exp.platform == "engine"
    assert [(c.key, ros.seed(c, 2)) for c in ros.cells()] == [(c.key, exp.seed(c, 2)) for c in exp.cells()]
    k_engine, k_ros = set(run_keys(exp, 1)), set(run_keys(ros, 1))
    assert len(k_engine) == len(k_ros) == 4 and not k_engine & k_ros
    assert {k[4] for k in k_ros} == {"ros"}
    assert load_experiment(str(TINY_ROS)).platform == "ros"


def test_bad_platforms_are_refused(tmp_path):
    with pytest.raises(ParamError, match="platform 'gazebo' is not one of engine, ros"):
        load_experiment(str(_write(tmp_path, TINY.read_text() + "platform: gazebo\n")))
    bad_axis = TINY.read_text().replace("axes:\n", "axes:\n  platform: [engine, webots]\n")
    with pytest.raises(ParamError, match="axis 'platform' levels must be among engine, ros .got webots"):
        load_experiment(str(_write(tmp_path, bad_axis)))
    only_engine = TINY.read_text().replace("axes:\n", "axes:\n  platform: [engine]\n")
    with pytest.raises(ParamError, match="no cell runs on 'ros'"):
        load_experiment(str(_write(tmp_path, only_engine))).on_platform("ros")
    with pytest.raises(ValueError, match="unknown platform 'x'"):
        load_experiment(str(TINY)).on_platform("x")
    proc = subprocess.run([sys.executable, "-m", "repatt_ros.tools.experiments.cli", "run", str(TINY),
                           "--platform", "gazebo"], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 2 and "invalid choice: 'gazebo'" in proc.stderr


def test_an_old_table_without_platform_columns_loads_as_the_engines(tmp_path):
    exp = load_experiment(str(TINY))
    run_experiment(exp, tmp_path, reps=1, workers=1, progress=False)
    path = tmp_path / "results.csv"
    rows = list(csv.DictReader(path.open()))
    old = [c for c in columns_for(exp) if c not in ("platform", "real_time_factor")]
    with path.open("w", newline="") as f:          # the table as it was before the columns
        w = csv.DictWriter(f, fieldnames=old, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    table = ResultsTable(path, columns_for(exp), optional=["platform", "real_time_factor", "commit",
                                                           "tree_clean"])
    assert [r["platform"] for r in table.rows] == ["engine"] * 4
    assert {row_key(r) for r in rows} == table.done_keys()
    s = run_experiment(exp, tmp_path, reps=1, workers=1, progress=False)
    assert s["runs_done_now"] == 0                  # nothing redone
    s = run_experiment(exp.on_platform("engine"), tmp_path, reps=1, workers=1, progress=False)
    assert s["runs_done_now"] == 0


def test_rows_name_their_platform_and_real_time_factor(tmp_path):
    exp = load_experiment(str(TINY))
    run_experiment(exp, tmp_path, reps=1, workers=1, progress=False)
    rows = list(csv.DictReader((tmp_path / "results.csv").open()))
    for r in rows:
        assert r["platform"] == "engine"
        # wall_time is written to 4 decimals (a tiny run takes about 2 ms): the factor, taken
        # from the unrounded wall time, lies between sim / (wall +- half a unit of the 4th decimal)
        sim, wall, rtf = float(r["sim_time"]), float(r["wall_time"]), float(r["real_time_factor"])
        assert sim / (wall + 5e-5) * 0.98 - 0.2 <= rtf <= sim / max(wall - 5e-5, 1e-9) * 1.02 + 0.2
    meta = json.loads((tmp_path / "run_meta.json").read_text())
    assert meta["sessions"][-1]["platforms"] == ["engine"]


class _FakeClient:
    def __init__(self, commits):
        self.commits = commits

    def run(self, fn):
        return {w: {"commit": c, "tree_clean": "True"} for w, c in self.commits.items()}


def test_workers_at_another_commit_are_refused():
    me = {"commit": "a" * 40, "tree_clean": "True"}
    check_workers(_FakeClient({"tcp://127.0.0.1:1": "a" * 40, "tcp://127.0.0.1:2": "a" * 40}), me)
    with pytest.raises(ValueError, match=r"tcp://127.0.0.1:2 at bbbbbbbbbbbb; start them from the same"):
        check_workers(_FakeClient({"tcp://127.0.0.1:1": "a" * 40, "tcp://127.0.0.1:2": "b" * 40}), me)
    with pytest.raises(ValueError, match="unknown"):
        check_workers(_FakeClient({"tcp://127.0.0.1:3": "unknown"}), me)


def test_plan_counts_runs_and_estimates_from_calibration(tmp_path, monkeypatch):
    exp = load_experiment(str(TINY))
    p = plan_mod.plan(exp, [], reps=2, workers=2)
    assert p["runs_total"] == 8 and p["runs_pending"] == 8 and p["runs_done"] == 0
    e = p["platforms"]["engine"]
    assert e["runs_pending"] == 8 and 0 < e["sim_time_s"] <= 8 * 200
    assert e["wall_estimate_s"] == pytest.approx(e["sim_time_s"] * p["engine_wall_per_sim_s"] / 2)
    run_experiment(exp, tmp_path, reps=1, workers=1, progress=False)
    rows = list(csv.DictReader((tmp_path / "results.csv").open()))
    p = plan_mod.plan(exp, rows, reps=2, workers=1)
    assert p["runs_done"] == 4 and p["runs_pending"] == 4
    # the sim time of a cell with rows is their mean
    assert p["sim_time_expected_s"] == pytest.approx(sum(float(r["sim_time"]) for r in rows))
    # ROS: a calibration run per (robots, variant, comm) gives the rate and the start-up
    calls = []

    def fake_summary(params, seed, time_limit=None):
        calls.append((params.controller.variant, params.run.time_cap))
        return {"real_time_factor": 10.0, "startup_s": 3.0 if len(calls) == 1 else 2.0}, 9.0
    monkeypatch.setattr("repatt_ros.tools.experiments.platforms.swarm_summary", fake_summary)
    p = plan_mod.plan(exp.on_platform("ros"), rows, reps=1, workers=2)
    cap = plan_mod.ROS_CALIBRATION_S
    assert sorted(calls) == [("random_walk", cap), ("rep_att", cap)]
    r = p["platforms"]["ros"]
    assert r["runs_pending"] == 4                    # engine rows do not count for the ROS runs
    assert r["wall_estimate_s"] == pytest.approx((4 * 2.0 + r["sim_time_s"] / 10.0) / 2)
    assert "about" in "\n".join(plan_mod.describe(p))


def test_plan_command_prints_json(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "repatt_ros.tools.experiments.cli", "plan", str(TINY),
                           "--reps", "1", "--out", str(tmp_path), "--json"],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    p = json.loads(proc.stdout)
    assert p["runs_total"] == 4 and p["runs_pending"] == 4 and p["wall_estimate_s"] > 0
    assert set(p) >= {"sim_time_expected_s", "platforms", "ros_calibration", "cores", "results"}


def _rows(platform, times, censored=0):
    out = [{"platform": platform, "cell": f"platform={platform}", "t90": repr(t), "censored": "False",
            "sim_time": repr(t)} for t in times]
    out += [{"platform": platform, "cell": f"platform={platform}", "t90": "", "censored": "True",
             "sim_time": "1500.0"}] * censored
    return out


def test_distributions_report_tests_and_figure(tmp_path):
    a = [100.0, 110.0, 120.0, 130.0, 140.0]
    b = [200.0, 210.0, 220.0, 230.0, 240.0]
    t = pair_tests(__import__("numpy").array(a), __import__("numpy").array(b))
    assert t["ratio"] == pytest.approx(220.0 / 120.0)
    assert t["u"] == 0.0 and t["p_mw"] == pytest.approx(2 / 252, rel=1e-6)   # exact: 2 / C(10, 5)
    assert t["d_ks"] == 1.0
    written = write_distribution_report("agree", _rows("engine", a) + _rows("ros", b, censored=1), tmp_path,
                                        goal_fraction=0.5)
    text = written[0].read_text()
    assert "| engine | 5 | 0 | 120.0 |" in text and "| ros | 6 | 1 | 220.0 |" in text
    assert "they differ" in text and "T50" in text
    assert all(p.exists() and p.stat().st_size > 1000 for p in written[1:])


def _cell_rows(platform, algorithm, times):
    return [{"distribution": "uniform", "world_size": "50.0", "platform": platform, "algorithm": algorithm,
             "cell": f"platform={platform}|algorithm={algorithm}", "t90": repr(t), "censored": "False",
             "sim_time": repr(t), "rep": str(k)} for k, t in enumerate(times)]


def test_platform_section_gives_each_platforms_verdict_and_whether_they_agree():
    from repatt_ros.tools.experiments.reports.platform_section import platform_section
    fast = [300.0, 310.0, 290.0, 305.0, 295.0]
    slow = [400.0, 410.0, 390.0, 405.0, 395.0]
    rows = (_cell_rows("engine", "rep", fast) + _cell_rows("engine", "rw", slow)
            + _cell_rows("ros", "rep", [330.0, 420.0, 380.0, 400.0, 340.0])       # mean 374
            + _cell_rows("ros", "rw", [320.0, 400.0, 360.0, 330.0, 390.0]))        # mean 360
    text = "\n".join(platform_section(rows, "algorithm", [("rep", "rw")]))
    assert "| rep | rw | uniform | 50.0 | engine | 5 | 5 | 0/0 | 300.0 | 400.0 | 0.750 |" in text
    assert "| engine | " in text and "rep faster" in text
    assert "the platforms differ: engine: rep faster; ros: no significant difference." in text
    same = _cell_rows("engine", "rep", fast) + _cell_rows("engine", "rw", slow)
    same += _cell_rows("ros", "rep", [x + 1 for x in fast]) + _cell_rows("ros", "rw", [x + 1 for x in slow])
    text = "\n".join(platform_section(same, "algorithm", [("rep", "rw")]))
    assert "the platforms agree (rep faster)." in text
    assert "| rep | uniform | 50.0 | 301.0 | 300.0 | 1.003 |" in text      # ros against engine


def test_platform_section_compares_no_verdict_where_a_platform_has_no_runs_of_a_level():
    from repatt_ros.tools.experiments.reports.platform_section import platform_section
    rows = (_cell_rows("engine", "rep", [300.0, 310.0, 290.0])
            + _cell_rows("engine", "rw", [400.0, 410.0, 390.0])
            + _cell_rows("ros", "rw", [320.0, 400.0, 360.0]))
    text = "\n".join(platform_section(rows, "algorithm", [("rep", "rw")]))
    assert "| ros | 0 | 3 | 0/0 | n/a | 360.0 | n/a | n/a | not tested" in text
    assert ("not compared (engine: rep faster; ros: not tested (too few runs reached the goal on a side))."
            in text)
    assert "platforms differ" not in text and "platforms agree" not in text
    assert "| rep | uniform | 50.0 | n/a | 300.0 | n/a | n/a | n/a |" in text


def test_platform_section_says_when_the_platforms_differ_in_significance_only():
    from repatt_ros.tools.experiments.reports.platform_section import platform_section
    fast, slow = [300.0, 310.0, 290.0, 305.0, 295.0], [400.0, 410.0, 390.0, 405.0, 395.0]
    rows = (_cell_rows("engine", "rep", fast) + _cell_rows("engine", "rw", slow)
            + _cell_rows("ros", "rep", [300.0, 420.0, 350.0, 380.0, 310.0])        # mean 352
            + _cell_rows("ros", "rw", [320.0, 400.0, 360.0, 330.0, 390.0]))        # mean 360
    text = "\n".join(platform_section(rows, "algorithm", [("rep", "rw")]))
    assert ("the platforms differ in significance, not in direction (engine: rep faster; ros: no "
            "significant difference; A / B < 1 on both: engine 0.750, ros 0.978).") in text


def test_a_swarm_child_imports_this_processs_repatt_ros_from_any_working_directory(tmp_path):
    import os
    import repatt_ros
    from repatt_ros.tools.experiments.platforms import same_code
    decoy = tmp_path / "repatt_ros"               # another checkout's package in the working directory
    decoy.mkdir()
    (decoy / "__init__.py").write_text("")
    probe = [sys.executable, "-c", "import repatt_ros; print(repatt_ros.__file__)"]
    plain = subprocess.run(probe, cwd=tmp_path, capture_output=True, text=True, check=True).stdout
    assert Path(plain.strip()).resolve() == (decoy / "__init__.py").resolve()   # what the cwd gives
    cmd, env = same_code(probe, {"PATH": "/usr/bin:/bin", "PYTHONPATH": "/elsewhere"})
    ours = Path(repatt_ros.__file__).resolve()
    assert env["PYTHONPATH"].split(os.pathsep) == [str(ours.parents[1]), "/elsewhere"]
    out = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, check=True).stdout
    assert Path(out.strip()).resolve() == ours
