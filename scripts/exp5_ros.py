#!/usr/bin/env python3
"""Experiment 5 (single-robot sound-source localisation) on the ROS 2 + pybullet stack.

Reported beside the fast engine's runs of the same settings.

    python scripts/exp5_ros.py [--reps 30] [--jobs 2] [--out reports/exp5_ros]

Each run is one ``repatt-swarm`` process (world node + one lockstep controller node,
composed, loopback, its own ROS_DOMAIN_ID): the 5 m x 3 m arena (walls at the virtual
walls' place), one white-noise attraction source at (-1.5, 0) m (an obstacle disc
touching the robot at 0.27 m), the robot at (0, 0) facing +x, 0.1 m/s, noisy sound,
Q = 40, 1000 s; Random Walk vs Rep-Att with only the attraction behaviour
(``selective_attraction``), the settings of config/experiments/exp5_source_localisation.yaml.
Rows are appended to ``OUT/results.csv`` as runs finish (a rerun skips the rows already
there); the report (``OUT/REPORT.md``, stacked bars, Welch tests that Rep-Att spends
more time within 1 m than Random Walk, per platform) adds the fast engine's rows from
``reports/exp5_source_localisation/results.csv`` (``make experiments``).
"""
from __future__ import annotations

import argparse
from concurrent.futures import as_completed, ThreadPoolExecutor
import csv
import json
import os
from pathlib import Path
import subprocess
import sys
import time

import yaml

from sim_world.experiments.runner import append_session, ResultsTable

ROOT = Path(__file__).resolve().parent.parent

DEFINITION = ROOT / "config" / "experiments" / "exp5_source_localisation.yaml"
FAST_RESULTS = ROOT / "reports" / "exp5_source_localisation" / "results.csv"
BAND_COLUMNS = ["time_lt_0.5", "time_0.5_1", "time_1_2", "time_gt_2"]
FIELDS = ["platform", "algorithm", "cell", "rep", "seed", "variant", "sim_time", "wall_time",
          "real_time_factor"] + BAND_COLUMNS
BASE_SEED = 5005


def swarm_command(definition: dict, variant: str, seed: int, time_cap: float) -> list[str]:
    """Return the repatt-swarm command line of one run: every key of the definition's base by --set.

    repatt-swarm gives each key to every part that reads it (the world, the controller).
    """
    cmd = [sys.executable, "-m", "repatt_ros.tools.swarm", "--variant", variant, "--seed", str(seed),
           "--time-cap", str(time_cap), "--workers", "0", "--json"]
    for key, value in definition["base"].items():
        if isinstance(value, list):
            value = "[" + ",".join(map(str, value)) + "]"
        cmd += ["--set", f"{key}={value}"]
    return cmd


def run_one(definition, algorithm, variant, rep, time_cap):
    seed = BASE_SEED + rep
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    proc = subprocess.run(swarm_command(definition, variant, seed, time_cap), capture_output=True,
                          text=True, env=env, timeout=max(600.0, 2.0 * time_cap))
    if proc.returncode != 0:
        raise RuntimeError(f"{algorithm} rep {rep}: repatt-swarm exited {proc.returncode}: "
                           f"{proc.stderr.strip().splitlines()[-1:]}")
    s = json.loads(proc.stdout)          # one JSON document: nothing else on stdout
    row = {"platform": "ros", "algorithm": algorithm, "cell": f"ros/{algorithm}", "rep": rep,
           "seed": seed, "variant": variant, "sim_time": s["sim_time"],
           "wall_time": round(s["wall_time"], 3), "real_time_factor": round(s["real_time_factor"], 3)}
    row.update(dict(zip(BAND_COLUMNS, s["band_fractions"])))
    return row


def fast_rows() -> list[dict]:
    if not FAST_RESULTS.exists():
        return []
    out = []
    with open(FAST_RESULTS) as f:
        for r in csv.DictReader(f):
            out.append({"platform": "fast", "algorithm": r["algorithm"],
                        "cell": f"fast/{r['algorithm']}", "rep": r["rep"], "seed": r["seed"],
                        "variant": r["variant"], "sim_time": r["sim_time"],
                        "wall_time": r["wall_time"], "real_time_factor": "",
                        **{c: r[c] for c in BAND_COLUMNS}})
    return out


def _check_row(row: dict) -> None:
    """Raise ValueError unless ``row`` is a complete results row (a killed writer's is cut)."""
    int(row["rep"]), int(row["seed"]), float(row["sim_time"])
    [float(row[c]) for c in BAND_COLUMNS]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--reps", type=int, default=30)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--time-cap", type=float, default=None, help="s (default: the definition's)")
    ap.add_argument("--out", default=str(ROOT / "reports" / "exp5_ros"))
    ap.add_argument("--report-only", action="store_true")
    args = ap.parse_args(argv)
    definition = yaml.safe_load(DEFINITION.read_text())
    time_cap = args.time_cap or float(definition["time_cap"])
    meta_fields = {"base_seed": BASE_SEED, "time_cap_s": time_cap,
                   "fast_engine_rows": str(FAST_RESULTS.relative_to(ROOT))}
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    table = ResultsTable(out / "results.csv", FIELDS, check=_check_row)
    done = {(r["algorithm"], int(r["rep"])) for r in table.rows}
    todo = [(alg, spec["controller.variant"], rep)
            for rep in range(args.reps) for alg, spec in definition["axes"]["algorithm"].items()
            if (alg, rep) not in done]
    t0 = time.time()
    if todo and not args.report_only:
        from tqdm import tqdm
        with ThreadPoolExecutor(args.jobs) as pool:
            futs = [pool.submit(run_one, definition, a, v, r, time_cap) for a, v, r in todo]
            for fut in tqdm(as_completed(futs), total=len(futs), desc="exp5 ROS runs", unit="run"):
                table.append(fut.result())
    wall = time.time() - t0
    rows = table.rows
    commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
                            capture_output=True, text=True).stdout.strip()
    if todo and not args.report_only:
        meta = append_session(out, {
            "commit": commit, "runs": len(todo), "jobs": args.jobs, "wall_time_s": round(wall, 1),
            "command": "python scripts/exp5_ros.py " + " ".join(argv or sys.argv[1:])},
            **meta_fields)
    else:
        path = out / "run_meta.json"
        meta = json.loads(path.read_text()) if path.exists() else {"sessions": []}
    from sim_world.experiments.band_report import write_band_report
    definition_view = {"description": (
        "SPEC 6.5 on two platforms: `ros/*` rows are runs of the ROS 2 + pybullet stack "
        "(scripts/exp5_ros.py: repatt-swarm, one lockstep controller node, the pybullet world "
        "with the source as a speaker and an obstacle), `fast/*` rows the fast engine's runs of "
        "config/experiments/exp5_source_localisation.yaml (reports/exp5_source_localisation). "
        "rep_att = Rep-Att with only the attraction behaviour (selective_attraction)."),
        "compare": [["ros/rep_att", "ros/random_walk"], ["fast/rep_att", "fast/random_walk"],
                    ["ros/rep_att", "fast/rep_att"], ["ros/random_walk", "fast/random_walk"]]}
    all_rows = sorted(rows + fast_rows(), key=lambda r: (r["platform"] != "ros", r["algorithm"]))
    write_band_report("exp5_ros_vs_fast", all_rows, out, definition=definition_view,
                      meta={"ROS runs": len(rows), "fast-engine runs": len(all_rows) - len(rows),
                            "commit": commit, "ROS wall time (s, all sessions)": round(
                                sum(x.get("wall_time_s", 0) for x in meta["sessions"]), 1)},
                      level_key="cell")
    print(f"{len(rows)} ROS runs; report: {out / 'REPORT.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
