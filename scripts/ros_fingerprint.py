#!/usr/bin/env python3
"""Fingerprint of the ROS stack's behaviour: ``repatt-swarm --json`` for a few fixed runs.

The ROS twin of ``scripts/behaviour_fingerprint.py`` (a refactoring check kept out of
the test suite).  Each case runs ``python -m repatt_ros.tools.swarm ... --json`` (4
robots, a 10 m world, 8 uniform targets, to 75 % delivered) and keeps what must not
change: T90, the delivered count and series ``[[sim time s, delivered], ...]``, the
step and message counts, the simulated time, the band fractions and the dropped
inputs; the wall-clock keys are dropped.  It writes one JSON object ``{case: result}``;
with ``--compare FILE`` it exits 1 naming every case whose result differs, bit for bit.

    python scripts/ros_fingerprint.py --out before.json
    python scripts/ros_fingerprint.py --compare before.json

Every run sets ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and takes its
``ROS_DOMAIN_ID`` from the environment (``--domain-id``), one run at a time.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

BASE = ["--robots", "4", "--distribution", "uniform", "--world-size", "10", "--targets", "8",
        "--until-fraction", "0.75", "--seed", "2", "--json", "--no-progress"]
#: case -> extra flags (every documented mode of repatt-swarm once)
CASES = {
    "composed": [],
    "composed_no_batch": ["--no-batch"],
    "workers_1": ["--workers", "1"],
    "processes": ["--processes"],
    "sound_q4": ["--comm", "sound", "--queue", "4"],
    # the README's experiment-5 spelling before issue 22 (the key given to both parts)
    "nest_radius_both": ["--set", "world.nest_radius=1.0", "--world-set", "world.nest_radius=1.0"],
    # a world-read key by --set: before issue 22 it reached the controllers only
    "c_max_set": ["--set", "signal.c_max=2.0"],
}
KEEP = ("t90", "censored", "delivered", "total_targets", "goal", "sim_time", "steps", "messages",
        "delivered_series", "band_edges", "band_fractions", "seed", "robots", "variant",
        "distribution", "comm", "queue", "world_size", "mode", "processes")


def run_case(flags: list[str], domain_id: int) -> dict:
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    cmd = [sys.executable, "-m", "repatt_ros.tools.swarm", *BASE, *flags,
           "--domain-id", str(domain_id)]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=1800)
    if proc.returncode != 0:
        raise SystemExit(f"ros_fingerprint: {' '.join(cmd)} exited {proc.returncode}:\n{proc.stderr}")
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    result = {k: out.get(k) for k in KEEP}
    result["dropped_inputs_total"] = out["dropped_inputs"]["total"]
    return result


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", help="write the fingerprint here")
    ap.add_argument("--compare", help="compare with this fingerprint; exit 1 on any difference")
    ap.add_argument("--domain-id", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "0")))
    ap.add_argument("--cases", default=",".join(CASES), help="comma-separated case names")
    args = ap.parse_args(argv)
    table = {}
    for name in args.cases.split(","):
        t0 = time.perf_counter()
        table[name] = run_case(CASES[name], args.domain_id)
        sys.stderr.write(f"{name}: T90 {table[name]['t90']}, {table[name]['steps']} steps, "
                         f"{table[name]['messages']} messages ({time.perf_counter() - t0:.0f} s)\n")
    if args.out:
        with open(args.out, "w") as fh:
            json.dump(table, fh, indent=1, sort_keys=True)
    print(f"{len(table)} runs")
    if args.compare:
        with open(args.compare) as fh:
            before = json.load(fh)
        bad = [k for k in table if before.get(k) != table[k]]
        for k in bad:
            diff = [f for f in table[k] if before.get(k, {}).get(f) != table[k][f]]
            print(f"differs: {k}: {', '.join(diff)}")
        print("bit-identical" if not bad else f"{len(bad)} runs differ")
        return 1 if bad else 0
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
