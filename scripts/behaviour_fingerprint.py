#!/usr/bin/env python3
"""Fingerprint of the fast engine's behaviour: ``repatt-sim --json`` for a fixed seed set.

A refactoring check kept out of the test suite (later work may change the random
draws on purpose).  It runs ``repatt-sim --json`` for seeds x variants x comm
models, drops ``wall_time`` (the only key allowed to differ) and writes one JSON
object ``{"<variant>/<comm>/<seed>": result}``; with ``--compare FILE`` it exits 1
naming every run whose result differs from FILE's, bit for bit.

    python scripts/behaviour_fingerprint.py --out before.json
    python scripts/behaviour_fingerprint.py --compare before.json

Each run is capped at ``--time-cap`` simulated seconds (default 400 s) to keep the
check to a few minutes; the censoring rule is part of what is compared.
"""
from __future__ import annotations

import argparse
from concurrent.futures import ThreadPoolExecutor
import json
import os
import shutil
import subprocess
import sys

SEEDS = (1, 2, 3, 4, 5)
VARIANTS = ("random_walk", "repeller", "rep_att")
COMMS = ("ideal", "sound", "noisy_sound")


def run_one(exe: str, variant: str, comm: str, seed: int, time_cap: float) -> dict:
    queue = "40" if comm == "noisy_sound" else "1"
    cmd = [exe, "--variant", variant, "--comm", comm, "--queue", queue, "--seed", str(seed),
           "--time-cap", str(time_cap), "--json"]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    result = json.loads(out)
    result.pop("wall_time", None)
    return result


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", help="write the fingerprint here")
    ap.add_argument("--compare", help="compare with this fingerprint; exit 1 on any difference")
    ap.add_argument("--time-cap", type=float, default=400.0)
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    args = ap.parse_args(argv)
    exe = shutil.which("repatt-sim") or os.path.join(os.path.dirname(sys.executable), "repatt-sim")
    keys = [(v, c, s) for v in VARIANTS for c in COMMS for s in SEEDS]
    with ThreadPoolExecutor(args.jobs) as pool:
        results = list(pool.map(lambda k: run_one(exe, *k, args.time_cap), keys))
    table = {f"{v}/{c}/{s}": r for (v, c, s), r in zip(keys, results)}
    if args.out:
        with open(args.out, "w") as fh:
            json.dump(table, fh, indent=1, sort_keys=True)
    print(f"{len(table)} runs")
    if args.compare:
        with open(args.compare) as fh:
            before = json.load(fh)
        bad = [k for k in table if before.get(k) != table[k]]
        bad += [k for k in before if k not in table]
        for k in bad:
            print(f"differs: {k}")
        print("bit-identical" if not bad else f"{len(bad)} runs differ")
        return 1 if bad else 0
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
