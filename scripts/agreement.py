#!/usr/bin/env python3
"""Do the fast engine and the ROS 2 + pybullet stack agree?  The same reduced scenario.

Run ``--runs`` times on each platform, compared by its T distribution.

    python scripts/agreement.py [--runs 20] [--jobs 1] [--scenario reduced|paper] [--out DIR]

Scenario (both platforms, every other parameter the config/params.yaml default): 8
robots, 40 targets, 20 m arena, two clusters (the committed layout scaled down), Rep-Att,
idealised communication, until half the targets are home (T50), cap 1500 s; seeds 1..runs
on each platform (independent samples: the platforms do not share random streams).
The ROS runs are ``repatt-swarm`` (world node + 8 lockstep controller nodes in one
composed process, loopback, a fresh ROS_DOMAIN_ID each).  Rows go to ``OUT/results.csv``
as they finish (a rerun skips what is there); ``OUT/REPORT.md`` gives the distributions,
a two-sided Mann-Whitney U test and a figure (strip plot and empirical CDFs).
"""
from __future__ import annotations

import argparse
from concurrent.futures import as_completed, ThreadPoolExecutor
import json
import os
from pathlib import Path
import subprocess
import sys
import time

import numpy as np

from repatt_ros.core.run_params import FLAG_KEYS
from sim_world.experiments.runner import append_session, ResultsTable

ROOT = Path(__file__).resolve().parent.parent

#: scenario -> {flag of repatt_ros.core.run_params.FLAG_KEYS: value}
SCENARIOS = {
    "reduced": {"robots": 8, "targets": 40, "world_size": 20.0, "distribution": "two_clusters",
                "variant": "rep_att", "comm": "ideal", "queue": 1, "until_fraction": 0.5, "time_cap": 1500.0},
    # the paper scenario itself (make run's): 36 robots, 200 targets, 50 m, T90
    "paper": {"robots": 36, "targets": 200, "world_size": 50.0, "distribution": "two_clusters",
              "variant": "rep_att", "comm": "ideal", "queue": 1, "until_fraction": 0.9, "time_cap": 3000.0}}
SCENARIO = SCENARIOS["reduced"]         # the one run_fast / run_ros / report use (main sets it)
FIELDS = ["platform", "seed", "t", "censored", "delivered", "sim_time", "wall_time"]


def run_fast(seed: int) -> dict:
    from repatt_ros.core.params import load_params
    from sim_world.engine.simulation import run_simulation
    s = SCENARIO
    p = load_params(overrides={FLAG_KEYS[flag]: value for flag, value in s.items()})
    t0 = time.perf_counter()
    r = run_simulation(p, seed=seed)
    return {"platform": "fast", "seed": seed, "t": r.t90, "censored": r.censored,
            "delivered": r.delivered, "sim_time": r.sim_time,
            "wall_time": round(time.perf_counter() - t0, 3)}


def run_ros(seed: int) -> dict:
    s = SCENARIO
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    cmd = [sys.executable, "-m", "repatt_ros.tools.swarm", "--seed", str(seed), "--workers", "0", "--json"]
    for flag, value in s.items():             # the same keys as run_fast's (FLAG_KEYS)
        cmd += ["--" + flag.replace("_", "-"), str(value)]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=7200)
    if proc.returncode != 0:
        raise RuntimeError(f"seed {seed}: repatt-swarm exited {proc.returncode}: "
                           f"{proc.stderr.strip().splitlines()[-1:]}")
    r = json.loads(proc.stdout)          # one JSON document: nothing else on stdout
    return {"platform": "ros", "seed": seed, "t": r["t90"], "censored": r["censored"],
            "delivered": r["delivered"], "sim_time": r["sim_time"],
            "wall_time": round(r["wall_time"], 3)}


def report(rows, out: Path, meta: dict) -> Path:
    from matplotlib.figure import Figure
    from scipy import stats
    label = f"T{round(100 * SCENARIO['until_fraction'])}"
    t = {p: np.array([float(r["t"]) for r in rows if r["platform"] == p and r["t"] not in ("", None)])
         for p in ("fast", "ros")}
    cens = {p: sum(1 for r in rows if r["platform"] == p and str(r["censored"]) == "True")
            for p in ("fast", "ros")}
    name = next(k for k, v in SCENARIOS.items() if v is SCENARIO)
    lines = [f"# Fast engine vs ROS 2 + pybullet: the same {name} scenario", ""]
    lines += ([__doc__.split("\n\n")[2].replace("\n", " ").strip(), ""] if name == "reduced" else
              [f"The paper scenario on both platforms, seeds 1..runs each, until {label} "
               f"({SCENARIO['until_fraction']:.0%} of the targets home); the rest as the reduced one.", ""])
    lines += [f"- **{k}**: {v}" for k, v in meta.items()] + [""]
    lines += [f"| platform | runs | censored | mean {label} (s) | sd | median | 10 % | 90 % |",
              "|---|---|---|---|---|---|---|---|"]
    for p, name in (("fast", "fast engine"), ("ros", "ROS 2 + pybullet")):
        x = t[p]
        if len(x):
            lines.append(f"| {name} | {len(x) + cens[p]} | {cens[p]} | {x.mean():.1f} | "
                         f"{x.std(ddof=1):.1f} | {np.median(x):.1f} | {np.quantile(x, 0.1):.1f} | "
                         f"{np.quantile(x, 0.9):.1f} |")
    if len(t["fast"]) and len(t["ros"]):
        u = stats.mannwhitneyu(t["fast"], t["ros"], alternative="two-sided")
        ks = stats.ks_2samp(t["fast"], t["ros"])
        lines += ["", f"Mann-Whitney U (two-sided) = {u.statistic:.1f}, p = {u.pvalue:.3g}; "
                  f"two-sample Kolmogorov-Smirnov D = {ks.statistic:.3f}, p = {ks.pvalue:.3g}. "
                  f"Ratio of means ROS / fast = {t['ros'].mean() / t['fast'].mean():.3f}.",
                  "", f"p >= 0.05: no evidence that the platforms' {label} distributions differ."
                  if u.pvalue >= 0.05 else f"p < 0.05: the platforms' {label} distributions differ.", ""]
    fig = Figure(figsize=(9, 3.8))
    a1, a2 = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    rng = np.random.default_rng(0)
    for k, (p, name, c) in enumerate((("fast", "fast engine", "tab:blue"),
                                      ("ros", "ROS 2 + pybullet", "tab:orange"))):
        x = t[p]
        a1.scatter(k + rng.uniform(-0.12, 0.12, len(x)), x, s=14, color=c)
        if len(x):
            a1.hlines(np.median(x), k - 0.25, k + 0.25, color="black")
            xs = np.sort(x)
            a2.step(xs, np.arange(1, len(xs) + 1) / len(xs), where="post", color=c, label=name)
    a1.set_xticks([0, 1], ["fast engine", "ROS 2 + pybullet"])
    a1.set_ylabel(f"{label} (s)")
    a1.set_title(f"{label} per run (line: median)")
    a2.set_xlabel(f"{label} (s)")
    a2.set_ylabel("fraction of runs")
    a2.set_title("empirical CDF")
    a2.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "agreement.png", dpi=110)
    fig.savefig(out / "agreement.svg")
    lines += [f"![{label} per platform](agreement.png)", ""]
    (out / "REPORT.md").write_text("\n".join(lines) + "\n")
    return out / "REPORT.md"


def _check_row(row: dict) -> None:
    """Raise ValueError unless ``row`` is a complete results row (a killed writer's is cut)."""
    int(row["seed"]), float(row["sim_time"])
    if row["t"]:
        float(row["t"])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--jobs", type=int, default=1, help="ROS runs at a time")
    ap.add_argument("--scenario", choices=sorted(SCENARIOS), default="reduced",
                    help="reduced (default; reports/agreement) or paper (reports/agreement_paper)")
    ap.add_argument("--out", help="default reports/agreement (reduced), reports/agreement_paper (paper)")
    args = ap.parse_args(argv)
    global SCENARIO
    SCENARIO = SCENARIOS[args.scenario]
    out = Path(args.out or ROOT / "reports" / ("agreement" if args.scenario == "reduced"
                                               else "agreement_paper"))
    out.mkdir(parents=True, exist_ok=True)
    table = ResultsTable(out / "results.csv", FIELDS, check=_check_row)
    done = {(r["platform"], int(r["seed"])) for r in table.rows}
    seeds = range(1, args.runs + 1)
    t0 = time.time()
    from tqdm import tqdm
    for s in seeds:
        if ("fast", s) not in done:
            table.append(run_fast(s))
    todo = [s for s in seeds if ("ros", s) not in done]
    with ThreadPoolExecutor(args.jobs) as pool:
        futs = [pool.submit(run_ros, s) for s in todo]
        for fut in tqdm(as_completed(futs), total=len(futs), desc="ROS runs", unit="run"):
            table.append(fut.result())
    wall = time.time() - t0
    rows = table.rows
    commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
                            capture_output=True, text=True).stdout.strip()
    append_session(out, {"commit": commit, "wall_time_s": round(wall, 1), "jobs": args.jobs,
                         "command": "python scripts/agreement.py " + " ".join(argv or sys.argv[1:])},
                   scenario=SCENARIO)
    path = report(rows, out, {"scenario": json.dumps(SCENARIO), "seeds": f"1..{args.runs}",
                              "commit": commit, "wall time of the last session (s)": round(wall, 1)})
    print(f"report: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
