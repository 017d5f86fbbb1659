#!/usr/bin/env python3
"""Where the fast engine's time goes: ns per robot-step of each phase of a step.

    python bench/phases.py                        # the three bench/engine.py cases, table
    python bench/phases.py --json
    python bench/phases.py --cases random_walk --seeds 1 2 3

Each case runs the paper scenario (bench/engine.py's overrides) to T90 or the cap,
one core, through a copy of :func:`sim_world.engine.kernels.advance` that reads the
CPU's cycle counter (``llvm.readcyclecounter``, a few ns) between the phases of every
step: ``poses`` (:func:`~sim_world.engine.kernels.observe_poses`), ``targets``
(:func:`~sim_world.engine.kernels.observe_targets`: the search for targets in view),
``sound`` (:func:`~sim_world.engine.kernels.observe_sound`), ``controller``
(:func:`repatt_ros.core.policy.controller_step`), ``requests``
(:func:`~sim_world.engine.kernels.apply_requests`), ``move`` (the move, the contacts
with walls, nest and robots included), ``bands`` (experiment 5's band time; 0 for
these cases) and ``loop`` (the rest).  The same kernels run, in the same order, so the
run is the very run of the engine (its T90 is printed beside the engine's own run as a
check); the counter's readings add a few ns per phase.  Cycles are turned into ns by the
counter's rate (measured against the wall clock); a step that took over 200 us (the
process was preempted: a step of 36 robots takes about 10 us) is left out of the sums.

``--json``: per case ``ns_per_robot_step`` (per phase and ``total``), ``share`` (per
phase), ``steps``, ``robots``, ``t90`` (this run's and the engine's own), ``rtf``
(simulated / wall seconds of the timed run), ``rtf_cpu`` (per CPU second of this process),
``preempted_steps``; ``cpu``.
"""
from __future__ import annotations

import os  # noqa: I100

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse  # noqa: E402, I100
import json  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

from llvmlite import ir  # noqa: E402
from numba import types  # noqa: E402
from numba.core import cgutils  # noqa: E402
from numba.extending import intrinsic  # noqa: E402
import numpy as np  # noqa: E402

from repatt_ros.core.jit import njit  # noqa: E402
from sim_world.engine import kernels as K  # noqa: E402
from sim_world.rules import add_band_time  # noqa: E402

PHASES = ("poses", "targets", "sound", "controller", "requests", "move", "bands", "loop")
CASES = {
    "random_walk": ["controller.variant=random_walk"],
    "rep_att_ideal": ["controller.variant=rep_att", "signal.comm=ideal"],
    "rep_att_noisy_q40": ["controller.variant=rep_att", "signal.comm=noisy_sound", "signal.queue=40"],
}


@intrinsic
def _cycles(typingctx):
    """Read the CPU's cycle counter (``llvm.readcyclecounter``), uint64."""
    def codegen(context, builder, signature, args):
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.IntType(64), []),
                                            "llvm.readcyclecounter")
        return builder.call(fn, [])
    return types.uint64(), codegen


@njit(cache=False, **getattr(K, "ADVANCE_OPTIONS", {}))   # the engine's own compile options
def advance_timed(w, s, obs, cmd, p, rng, stop_step, goal_count, cyc, limit):
    """:func:`sim_world.engine.kernels.advance` with the cycles of each phase added to ``cyc`` [9].

    A step that took more than ``limit`` cycles (the process was preempted) is left out of
    the sums and counted in ``cyc[8]``.
    """
    counters = w.counters
    step = K._controller_step_inlined
    while counters[K.C_STEP] < stop_step:
        c0 = _cycles()
        K.observe_poses(w, obs)
        c1 = _cycles()
        K.observe_targets(w, obs, p)
        c2 = _cycles()
        K.observe_sound(w, obs, p, rng)
        c3 = _cycles()
        step(s, obs, cmd, p, rng)
        c4 = _cycles()
        K.apply_requests(w, cmd, p)
        c5 = _cycles()
        K.move(w, cmd, p)
        c6 = _cycles()
        if not math.isnan(w.band_source[0]):
            add_band_time(w.px, w.py, w.band_source[0], w.band_source[1], w.band_edges,
                          w.band_time, p.dt)
        c7 = _cycles()
        counters[K.C_STEP] += 1
        done = False
        if counters[K.C_DELIVERED] >= goal_count:
            if counters[K.C_GOAL_STEP] < 0:
                counters[K.C_GOAL_STEP] = counters[K.C_STEP]
            done = True
        c8 = _cycles()
        if c8 - c0 > limit:
            cyc[8] += 1
            if done:
                break
            continue
        cyc[0] += c1 - c0
        cyc[1] += c2 - c1
        cyc[2] += c3 - c2
        cyc[3] += c4 - c3
        cyc[4] += c5 - c4
        cyc[5] += c6 - c5
        cyc[6] += c7 - c6
        cyc[7] += c8 - c7
        if done:
            break


@njit(cache=False)
def _read_cycles():
    """Return the cycle counter now."""
    return _cycles()


def cycle_rate() -> float:
    """Cycle-counter ticks per second (the counter against perf_counter over 0.2 s)."""
    _read_cycles()
    t0, c0 = time.perf_counter(), _read_cycles()
    while time.perf_counter() - t0 < 0.2:
        pass
    return float(_read_cycles() - c0) / (time.perf_counter() - t0)


def measure(overrides, seeds) -> dict:
    from repatt_ros.core.params import load_params
    from sim_world.engine.simulation import Simulation

    params = load_params(overrides=overrides)
    cyc = np.zeros(9, dtype=np.uint64)
    rate = cycle_rate()
    limit = np.uint64(rate * 200e-6)   # a step of 36 robots takes ~10 us: 200 us means preempted
    warm = Simulation(params, seed=0)
    advance_timed(warm.world, warm.state, warm.obs, warm.cmd, warm.core, warm.rng, 20, warm.goal, cyc,
                  limit)
    cyc[:] = 0
    wall = 0.0
    cpu = 0.0
    steps = 0
    t90, t90_engine = [], []
    for seed in seeds:
        sim = Simulation(params, seed=seed)
        t0, p0 = time.perf_counter(), time.process_time()
        advance_timed(sim.world, sim.state, sim.obs, sim.cmd, sim.core, sim.rng, sim.cap_steps,
                      sim.goal, cyc, limit)
        wall += time.perf_counter() - t0
        cpu += time.process_time() - p0
        steps += sim.steps
        t90.append(sim.result().t90)
        t90_engine.append(Simulation(params, seed=seed).run().t90)
    n = params.world.robots
    kept = steps - int(cyc[8])
    total_cycles = float(cyc[:8].sum())
    per = {name: float(c) * 1e9 / rate / (kept * n) for name, c in zip(PHASES, cyc[:8])}
    per["total"] = total_cycles * 1e9 / rate / (kept * n)
    return {"ns_per_robot_step": per, "share": {k: float(c) / total_cycles for k, c in zip(PHASES, cyc)},
            "steps": steps, "preempted_steps": int(cyc[8]), "robots": n, "t90": t90,
            "t90_engine": t90_engine, "rtf": steps * params.core().dt / wall,
            "rtf_cpu": steps * params.core().dt / cpu}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("--cases", nargs="+", choices=tuple(CASES), default=list(CASES))
    ap.add_argument("--seeds", nargs="+", type=int, default=[1, 2, 3])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {max(os.sched_getaffinity(0))})
    from ab import cpu_model   # bench/ab.py, beside this file
    out = {"cpu": cpu_model(), "seeds": args.seeds, "cases": {}}
    for c in args.cases:
        out["cases"][c] = measure(CASES[c], args.seeds)
        if out["cases"][c]["t90"] != out["cases"][c]["t90_engine"]:
            print(f"phases.py: error: {c}: the timed run's T90 differs from the engine's", file=sys.stderr)
            return 1
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"ns per robot-step, one core of {out['cpu']}, seeds {args.seeds}")
    print(f"{'case':<18}" + "".join(f"{p:>11}" for p in PHASES + ("total",)) + f"{'RTF':>9}{'RTF cpu':>9}")
    for c, r in out["cases"].items():
        ns = r["ns_per_robot_step"]
        cols = "".join(f"{ns[p]:>11.1f}" for p in PHASES + ("total",))
        print(f"{c:<18}{cols}{r['rtf']:>9.0f}{r['rtf_cpu']:>9.0f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
