"""``repatt-sim``: one fast-engine run from the command line.

    repatt-sim --distribution two_clusters --variant rep_att --comm ideal --seed 1
    repatt-sim --variant rep_att --comm noisy_sound --queue 40 --json
    repatt-sim --snapshots 10,90,390 --out runs/snap --signal-map

Parameters come from config/params.yaml, then ``--config FILE``, then the named
flags, then ``--set key=value`` (a key given by both a flag and --set with
different values is refused).  ``--json`` prints one JSON object (see
:class:`sim_world.engine.simulation.RunResult`); otherwise a progress bar and a summary.
Bad input exits with status 2 and one line on stderr.
"""
from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import sys

from repatt_ros.common.cli import OneLineParser, quiet_closed_stdout
from repatt_ros.core.params import ParamError
from repatt_ros.core.run_params import add_flags, preload_plugins, run_params, split_sets


def build_parser() -> argparse.ArgumentParser:
    ap = OneLineParser(prog="repatt-sim", description="One run of the fast Rep-Att engine.")
    add_flags(ap, FLAGS, source="config/params.yaml")
    ap.add_argument("--config", help="YAML file overriding config/params.yaml")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override one parameter, e.g. --set controller.homing_rule=full")
    ap.add_argument("--json", action="store_true",
                    help="print one JSON object (progress stays on stderr, shown after 2 s)")
    ap.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    ap.add_argument("--snapshots", help="comma-separated times (s) of PNG snapshots, e.g. 10,90,390")
    ap.add_argument("--out", help="folder for the snapshots (default runs/snapshots)")
    ap.add_argument("--signal-map", action="store_true", help="shade the signal fields in snapshots")
    return ap


#: seconds a ``--json`` run steps before its bar appears on stderr (default 2; tests set 0)
PROGRESS_DELAY_ENV = "REPATT_PROGRESS_DELAY_S"
#: the flags of config/params.yaml keys (repatt_ros.core.run_params.FLAG_KEYS), in --help's order
FLAGS = ("distribution", "variant", "comm", "queue", "world_size", "robots", "targets", "seed",
         "time_cap")


def params_from_args(args):
    """Params for parsed arguments (ParamError on bad input)."""
    return run_params(args, split_sets(args.set)[0], [args.config])


def _parse_times(text):
    try:
        times = sorted(float(t) for t in text.split(",") if t.strip())
    except ValueError:
        raise ParamError(f"--snapshots {text!r}: expected comma-separated seconds, e.g. 10,90,390") from None
    if not times or times[0] < 0:
        raise ParamError(f"--snapshots {text!r}: expected non-negative seconds")
    return times


def progress_percent(sim_time: float, time_cap: float, delivered: int, goal: int) -> float:
    """Return how far a run is (%): the nearer of its two ends, the time cap and the goal count (T90)."""
    fractions = [sim_time / time_cap if time_cap > 0 else 0.0, delivered / goal if goal > 0 else 0.0]
    return 100.0 * min(1.0, max(fractions))


def summary_text(res) -> str:
    t90 = f"{res.t90:.1f} s" if res.t90 is not None else f"censored at {res.sim_time:.0f} s"
    rtf = res.sim_time / res.wall_time if res.wall_time > 0 else float("inf")
    return "\n".join([
        f"{res.variant} / {res.distribution} / comm {res.comm} (Q={res.queue}), "
        f"{res.robots} robots, {res.world_size:g} m world, seed {res.seed}",
        f"  T{round(100 * res.goal_fraction)}: {t90}",
        f"  delivered {res.delivered}/{res.total_targets} in {res.sim_time:.1f} s simulated "
        f"({res.steps} steps), wall {res.wall_time:.2f} s ({rtf:,.0f}x real time)",
        f"  layout: {res.layout}",
    ])


@quiet_closed_stdout
def main(argv=None) -> int:
    preload_plugins(argv, "repatt-sim")
    args = build_parser().parse_args(argv)
    try:
        params = params_from_args(args)
        times = _parse_times(args.snapshots) if args.snapshots else []
        from sim_world.engine.simulation import Simulation  # lazy: start-up, --help skips the engine (0.2 s)
        sim = Simulation(params)
    except (ParamError, ValueError, OSError) as exc:
        sys.stderr.write(f"repatt-sim: error: {exc}\n")
        return 2
    out_dir = Path(args.out or "runs/snapshots")
    written = []
    bar = None
    if not args.quiet:      # under --json too (stderr), once a run has taken 2 s
        from tqdm import tqdm  # lazy: start-up, --help and --quiet skip tqdm (15 ms)
        delay = float(os.environ.get(PROGRESS_DELAY_ENV) or 2.0) if args.json else 0.0
        bar = tqdm(total=100.0, desc="simulating", file=sys.stderr, delay=delay,
                   bar_format="{l_bar}{bar}| [{elapsed}<{remaining}{postfix}]")

    def progress(s):
        if bar is not None:
            bar.update(progress_percent(s.time, params.run.time_cap, s.delivered, s.goal) - bar.n)
            goal = f" (goal {s.goal})" if s.goal <= s.total else ""
            bar.set_postfix_str(f"{s.time:.0f}/{params.run.time_cap:.0f} sim s, "
                                f"delivered {s.delivered}/{s.total}{goal}", refresh=False)
        for t in times:
            if abs(s.time - t) < 0.5 * s.core.dt:
                from sim_world.snapshots import draw_snapshot  # lazy: start-up (numba), --snapshots only
                written.append(draw_snapshot(s, out_dir / f"snapshot_{t:g}s.png", args.signal_map))

    if 0.0 in times:
        progress(sim)
    try:
        res = sim.run(progress=progress, stops=times)
    except KeyboardInterrupt:
        if bar is not None:
            bar.close()
        sys.stderr.write(f"repatt-sim: interrupted at {sim.time:.1f} s simulated\n")
        return 130
    if bar is not None:
        bar.update(100.0 - bar.n)       # the run is over: at the cap or at the goal (T90)
        bar.close()
    if args.json:
        print(json.dumps(res.to_json()))
    else:
        print(summary_text(res))
        for path in written:
            print(f"  snapshot: {path}")
        missed = [t for t in times if t > res.sim_time + 1e-9]
        if missed:
            print(f"  no snapshot at {', '.join(f'{t:g}' for t in missed)} s: the run ended at "
                  f"{res.sim_time:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
