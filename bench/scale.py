#!/usr/bin/env python3
"""Cost of the fast engine per robot-step as the swarm grows (a benchmark script, not a test).

    python bench/scale.py                   # readable table
    python bench/scale.py --json            # one JSON object
    python bench/scale.py --robots 36 100 300 1000 3000 --sim-seconds 100

Each swarm of ``n`` robots is set at the paper's density: a square arena of side
``50 m * sqrt(n / 36)``, ``200 n / 36`` targets laid out ``uniform``, the robots
starting spread over the arena (``world.start_mode: uniform``: no overlaps, random
headings; the start rings would put every robot within signal range of every other).
Two models: ``ideal`` (Rep-Att, linear signals) and ``noisy_q40`` (Rep-Att, noisy
sound, Q = 40).  Every (model, n) runs in a fresh child process pinned to one CPU
(``NUMBA_NUM_THREADS=1``), which first runs a short warm-up world (the JIT, loaded
from the cache), then the measured run for ``--sim-seconds`` simulated seconds (or
to the goal, if reached first); the child reports its wall time and its peak memory
(``ru_maxrss``, the whole process: interpreter, numba and the world).

Keys of ``--json``: ``runs`` (one object per model and swarm: ``model``, ``robots``,
``targets``, ``arena_m``, ``sim_seconds``, ``wall_seconds``, ``real_time_factor``,
``us_per_robot_step``, ``peak_rss_mb``, ``t90`` (None unless the goal was reached),
``seed``), ``growth`` (per model: us per robot-step at the largest swarm over that at
the smallest), ``target_growth`` (2.0: the project asks for at most twice the cost
per robot-step at 1,000 robots as at 36), ``meets_targets``, ``cores``, ``pinned_cpu``,
``numba``, ``numpy``, ``python``.
"""
from __future__ import annotations

import argparse
import json
import math
import os
from pathlib import Path
import platform
import subprocess
import sys

ROOT = Path(__file__).resolve().parent.parent
MODELS = {
    "ideal": ["controller.variant=rep_att", "signal.comm=ideal"],
    "noisy_q40": ["controller.variant=rep_att", "signal.comm=noisy_sound", "signal.queue=40"],
}
TARGET_GROWTH = 2.0
WARMUP_SECONDS = 2.0


def scenario(n: int) -> list:
    """Return the overrides of ``n`` robots at the paper's density (36 robots, 200 targets, 50 m)."""
    side = 50.0 * math.sqrt(n / 36.0)
    return [f"world.robots={n}", f"world.size={side!r}", f"world.targets={int(round(200 * n / 36))}",
            "world.distribution=uniform", "world.start_mode=uniform", "run.time_cap=100000"]


def child(model: str, n: int, sim_seconds: float, seed: int) -> dict:
    """Measure one (model, n) in this process; return the row."""
    import resource
    import time

    from repatt_ros.core.params import load_params
    from sim_world.engine.simulation import Simulation

    warm = Simulation(load_params(overrides=MODELS[model] + scenario(36)), seed=seed + 1000)
    warm.advance_to(WARMUP_SECONDS)
    params = load_params(overrides=MODELS[model] + scenario(n))
    sim = Simulation(params, seed=seed)
    t0 = time.perf_counter()
    sim.advance_to(sim_seconds)
    wall = time.perf_counter() - t0
    steps = sim.steps
    return {"model": model, "robots": n, "targets": sim.total, "arena_m": params.world.size,
            "sim_seconds": sim.time, "wall_seconds": wall, "real_time_factor": sim.time / wall,
            "us_per_robot_step": wall / (steps * n) * 1e6,
            "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
            "t90": sim.result().t90, "seed": seed}


def pin_one_core():
    """Return the CPU the children are pinned to (the last one allowed), or None."""
    if not hasattr(os, "sched_getaffinity"):
        return None
    return max(os.sched_getaffinity(0))


def run_child(model: str, n: int, sim_seconds: float, seed: int, cpu) -> dict:
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    cmd = [sys.executable, __file__, "--child", model, str(n), repr(sim_seconds), str(seed)]
    if cpu is not None and hasattr(os, "sched_setaffinity"):
        proc = subprocess.run(cmd, env=env, capture_output=True, text=True,
                              preexec_fn=lambda: os.sched_setaffinity(0, {cpu}))
    else:
        proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"scale child {model} n={n} failed:\n{proc.stderr[-2000:]}")
    return json.loads(proc.stdout)       # one JSON document: nothing else on stdout


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--robots", type=int, nargs="+", default=[36, 100, 300, 1000],
                    help="swarm sizes (default 36 100 300 1000)")
    ap.add_argument("--models", nargs="+", choices=tuple(MODELS), default=list(MODELS))
    ap.add_argument("--sim-seconds", type=float, default=100.0,
                    help="simulated seconds per run (default 100)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--child", nargs=4, metavar=("MODEL", "N", "SECONDS", "SEED"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        model, n, seconds, seed = args.child
        print(json.dumps(child(model, int(n), float(seconds), int(seed))))
        return 0
    if any(n < 1 for n in args.robots):
        ap.error("--robots: every swarm needs at least one robot")
    if args.sim_seconds <= 0:
        ap.error("--sim-seconds must be positive")

    import numba
    import numpy

    cpu = pin_one_core()
    rows = []
    for model in args.models:
        for n in sorted(args.robots):
            row = run_child(model, n, args.sim_seconds, args.seed, cpu)
            rows.append(row)
            if not args.json:
                print(f"  {model:10s} {n:5d} robots {row['arena_m']:7.1f} m: "
                      f"{row['us_per_robot_step']:.3f} us/robot-step, {row['real_time_factor']:9.1f}x real "
                      f"time, peak {row['peak_rss_mb']:.0f} MB", file=sys.stderr, flush=True)
    growth = {}
    for model in args.models:
        mine = [r for r in rows if r["model"] == model]
        growth[model] = mine[-1]["us_per_robot_step"] / mine[0]["us_per_robot_step"]
    out = {"runs": rows, "growth": growth, "growth_from": min(args.robots), "growth_to": max(args.robots),
           "target_growth": TARGET_GROWTH,
           "meets_targets": bool(min(args.robots) <= 36 and max(args.robots) >= 1000
                                 and all(g <= TARGET_GROWTH for g in growth.values())),
           "cores": os.cpu_count(), "pinned_cpu": cpu, "numba": numba.__version__,
           "numpy": numpy.__version__, "python": platform.python_version()}
    if args.json:
        print(json.dumps(out))
    else:
        for model, g in growth.items():
            print(f"{model}: cost per robot-step x{g:.2f} from {min(args.robots)} to "
                  f"{max(args.robots)} robots (target <= {TARGET_GROWTH})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
