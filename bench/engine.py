#!/usr/bin/env python3
"""Real-time factor of the fast engine on the paper scenario (a benchmark script, not a test).

    python bench/engine.py                  # readable table
    python bench/engine.py --json           # one JSON object
    python bench/engine.py --sim-seconds 500 --seeds 1

The paper scenario is the config defaults: 36 robots, 200 targets, a 50 m world,
the two_clusters layout.  Measured, each on one core (``NUMBA_NUM_THREADS=1`` and,
where the OS allows, the process pinned to one CPU), after the JIT warm-up
(``Simulation.__init__`` compiles or loads the kernels; one short throwaway run
follows):

* ``random_walk``        controller.variant=random_walk
* ``rep_att_ideal``      rep_att, signal.comm=ideal
* ``rep_att_noisy_q40``  rep_att, signal.comm=noisy_sound, signal.queue=40

each run to its goal (T90) or the time cap (default 5000 s), or for ``--sim-seconds``
if given, over ``--seeds`` seeds (1, 2, ...); the real-time factor is total simulated
seconds / total wall seconds.  ``python_reference`` is the real-time factor of
:class:`sim_world.engine.reference.ReferenceWorld` (the plain-Python world, same controller
and acoustics) on the same scenario (rep_att, ideal) for ``--reference-seconds``
simulated seconds, the baseline of ``speedup_vs_reference``.

Keys of ``--json``: ``random_walk``, ``rep_att_ideal``, ``rep_att_noisy_q40``,
``python_reference`` (real-time factors, float), ``cores`` (os.cpu_count()),
``speedup_vs_reference`` (per engine scenario), ``sim_seconds`` / ``wall_seconds``
(totals per scenario), ``t90`` (per scenario and seed, None when censored),
``seeds``, ``pinned_cpu``, ``numba``, ``numpy``, ``python``, ``targets``
(the real-time factors the project asks for, one core, issue 11: random_walk >= 15000,
rep_att_ideal >= 10000, rep_att_noisy_q40 >= 5000) and ``meets_targets``.
"""
from __future__ import annotations

import os

os.environ["NUMBA_NUM_THREADS"] = "1"  # before numba is imported

import argparse  # noqa: E402, I100
import json  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

SCENARIOS = {
    "random_walk": ["controller.variant=random_walk"],
    "rep_att_ideal": ["controller.variant=rep_att", "signal.comm=ideal"],
    "rep_att_noisy_q40": ["controller.variant=rep_att", "signal.comm=noisy_sound", "signal.queue=40"],
}
REFERENCE = ["controller.variant=rep_att", "signal.comm=ideal"]
TARGETS = {"random_walk": 15000.0, "rep_att_ideal": 10000.0, "rep_att_noisy_q40": 5000.0}
WARMUP_SECONDS = 5.0


def pin_one_core():
    """Pin this process to one CPU (the last one allowed); return it, or None if impossible."""
    if not hasattr(os, "sched_getaffinity"):
        return None
    try:
        cpu = max(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {cpu})
        return cpu
    except OSError:
        return None


def measure_engine(overrides, seeds, sim_seconds):
    """(total simulated s, total wall s, [t90 per seed]) of the fast engine."""
    from repatt_ros.core.params import load_params
    from sim_world.engine.simulation import Simulation

    params = load_params(overrides=overrides)
    warm = Simulation(params, seed=0)   # compiles / loads the kernels
    warm.advance_to(WARMUP_SECONDS)     # throwaway run
    total_sim = 0.0
    total_wall = 0.0
    t90s = []
    for seed in seeds:
        sim = Simulation(params, seed=seed)
        t0 = time.perf_counter()
        if sim_seconds is None:
            result = sim.run()
            t90s.append(result.t90)
        else:
            sim.advance_to(sim_seconds)
            t90s.append(sim.result().t90)
        total_wall += time.perf_counter() - t0
        total_sim += sim.time
    return total_sim, total_wall, t90s


def measure_reference(seconds):
    """Return (simulated s, wall s) of the plain-Python reference world."""
    from repatt_ros.core.params import load_params
    from sim_world.engine.reference import ReferenceWorld

    params = load_params(overrides=REFERENCE)
    ref = ReferenceWorld(params, seed=1)
    dt = ref.p.dt
    ref.step()  # compiles / loads the shared kernels for this call path
    steps = max(1, int(round(seconds / dt)))
    t0 = time.perf_counter()
    for _ in range(steps):
        ref.step()
    return steps * dt, time.perf_counter() - t0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--sim-seconds", type=float, default=None,
                    help="simulated seconds per run (default: to the goal or the time cap)")
    ap.add_argument("--seeds", type=int, default=3, help="runs per scenario, seeds 1..N (default 3)")
    ap.add_argument("--reference-seconds", type=float, default=20.0,
                    help="simulated seconds of the reference world (default 20)")
    ap.add_argument("--only", choices=tuple(SCENARIOS), action="append",
                    help="measure only this scenario (repeatable); the others are skipped")
    args = ap.parse_args(argv)

    cpu = pin_one_core()
    import numba
    import numpy

    seeds = list(range(1, args.seeds + 1))
    out = {}
    sims, walls, t90 = {}, {}, {}
    for name, overrides in SCENARIOS.items():
        if args.only and name not in args.only:
            continue
        s, w, t = measure_engine(overrides, seeds, args.sim_seconds)
        out[name] = s / w
        sims[name], walls[name], t90[name] = s, w, t
        if not args.json:
            print(f"  measured {name}: {s:.0f} sim s in {w:.2f} wall s", file=sys.stderr)
    ref_s, ref_w = measure_reference(args.reference_seconds)
    out["python_reference"] = ref_s / ref_w
    sims["python_reference"], walls["python_reference"] = ref_s, ref_w
    out["cores"] = os.cpu_count()
    out["speedup_vs_reference"] = {k: out[k] / out["python_reference"] for k in SCENARIOS if k in out}
    out["sim_seconds"] = sims
    out["wall_seconds"] = walls
    out["t90"] = t90
    out["seeds"] = seeds
    out["pinned_cpu"] = cpu
    out["numba"] = numba.__version__
    out["numpy"] = numpy.__version__
    out["python"] = platform.python_version()
    out["targets"] = TARGETS
    out["meets_targets"] = all(out[k] >= v for k, v in TARGETS.items() if k in out)

    if args.json:
        print(json.dumps(out))
        return 0
    print(f"real-time factor (simulated s / wall s), one core (cpu {cpu}), "
          f"{len(seeds)} seed(s), numba {numba.__version__}")
    print(f"{'scenario':<20} {'RTF':>10} {'x ref':>8} {'sim s':>9} {'wall s':>8} {'target':>7}")
    for name in list(SCENARIOS) + ["python_reference"]:
        if name not in out:
            continue
        ratio = out[name] / out["python_reference"]
        target = f"{TARGETS[name]:.0f}" if name in TARGETS else ""
        print(f"{name:<20} {out[name]:>10.1f} {ratio:>8.1f} {sims[name]:>9.1f} "
              f"{walls[name]:>8.2f} {target:>7}")
    for name, t in t90.items():
        print(f"T90 {name}: " + ", ".join("censored" if v is None else f"{v:g}" for v in t))
    print("targets met" if out["meets_targets"] else "targets NOT met")
    return 0


if __name__ == "__main__":
    sys.exit(main())
