#!/usr/bin/env python3
"""Fuzz the MCAP reader: seeded damage to a recorded log; nothing misread, no traceback.

    python scripts/fuzz_logs.py [--cases 1000] [--seed S] [--log run.mcap] [--robots 3] \
        [--seconds 2] [--chunk-size 4096] [--render-every 25] [--play-every 100] \
        [--fit-sound-every 5] [--json]

Records a small lockstep run with ``repatt-swarm --record`` (unless ``--log`` gives one),
copies it into ``--chunk-size``-byte chunks (so that a damaged chunk is a small part of the
log), then applies ``--cases`` damages (one each, kinds dealt round-robin:
:data:`repatt_ros.tools.mcap_fuzz.KINDS`), reads each damaged copy with the project's
reader and runs ``repatt-replay summary`` and ``check`` on it (``render``, ``play`` and
``repatt-fit-sound`` on every N-th case), in this process (:mod:`repatt_ros.tools.mcap_fuzz`).
Prints per damage kind the cases, messages recovered (each byte-identical to the undamaged
log's), lost, misreads (must be 0) and tracebacks (must be 0); ``--json``: one JSON object
with the command, seed, commit and wall time.  Exit status 1 when a misread, a traceback or
an undocumented exit status was found.
"""
from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time

ROOT = Path(__file__).resolve().parent.parent


def record_small(out: Path, robots: int, seconds: float) -> Path:
    """Record a lockstep run of ``robots`` robots for ``seconds`` s of sim time to ``out``."""
    from repatt_ros.tools.swarm.processes import fresh_domain_id
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    dom = os.environ.get("ROS_DOMAIN_ID") or str(fresh_domain_id())
    proc = subprocess.run(
        [sys.executable, "-m", "repatt_ros.tools.swarm", "--robots", str(robots), "--distribution",
         "uniform", "--world-size", "10", "--targets", "6", "--seed", "3", "--time-cap", f"{seconds:g}",
         "--record", str(out), "--no-progress", "--domain-id", dom],
        capture_output=True, text=True, env=env, timeout=900)
    if proc.returncode != 0:
        raise SystemExit(f"fuzz_logs: recording failed: {proc.stderr[-1500:]}")
    return out


def small_chunks(src: Path, dst: Path, chunk_size: int, until_s: float | None = None) -> Path:
    """Return ``src`` rewritten by the project's recorder in ``chunk_size``-byte chunks (metadata kept).

    ``until_s``: only the messages up to this log time (s).
    """
    from repatt_ros.tools import replay
    from repatt_ros.tools.mcap.log import McapRecorder, read_messages
    info = replay.channels(src)
    with McapRecorder(dst, chunk_size=chunk_size) as rec:
        rec.metadata(replay.RUN_METADATA, replay.run_metadata(src))
        for topic, t, data in read_messages(src, decode=False):
            if until_s is not None and t > until_s * 1e9:
                continue
            rec.write_raw(topic, info[topic].datatype, data, t)
    return dst


def _commit() -> str:
    try:
        return subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True,
                              text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--log", help="an undamaged MCAP log (default: record a small run)")
    ap.add_argument("--robots", type=int, default=2)
    ap.add_argument("--seconds", type=float, default=2.0, help="s of sim time recorded")
    ap.add_argument("--chunk-size", type=int, default=4096, help="bytes per chunk of the copy")
    ap.add_argument("--render-every", type=int, default=25, help="render every N-th case (0: never)")
    ap.add_argument("--play-every", type=int, default=100, help="play every N-th case (0: never)")
    ap.add_argument("--fit-sound-every", type=int, default=5,
                    help="repatt-fit-sound every N-th case (0: never)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    if args.cases < 1:
        ap.error("--cases must be >= 1")
    os.environ.setdefault("MPLBACKEND", "Agg")
    from repatt_ros.tools.mcap_fuzz import fuzz
    t0 = time.perf_counter()
    commit = _commit()                    # at the start: the code that runs
    with tempfile.TemporaryDirectory(prefix="fuzz-logs-") as tmp:
        tmp = Path(tmp)
        src = Path(args.log) if args.log else record_small(tmp / "run.mcap", args.robots, args.seconds)
        base = small_chunks(src, tmp / "base.mcap", args.chunk_size)
        size = base.stat().st_size

        def progress(n, total):
            if not args.json and (n % 50 == 0 or n == total):
                sys.stderr.write(f"fuzz_logs: {n}/{total} cases\n")
        r = fuzz(base, args.cases, args.seed, tmp / "cases",
                 {"render": args.render_every, "play": args.play_every,
                  "fit-sound": args.fit_sound_every}, progress)
    r.update(command="python scripts/fuzz_logs.py " + " ".join(argv if argv is not None else sys.argv[1:]),
             seed=args.seed, commit=commit, wall_s=round(time.perf_counter() - t0, 1),
             log_bytes=size)
    r["problems"] = [{"case": n, "kind": k, "damage": what, "problem": p} for n, k, what, p in r["problems"]]
    bad = r["total"]["misreads"] or r["total"]["tracebacks"] or r["problems"]
    if args.json:
        print(json.dumps(r))
    else:
        print(f"{'kind':<14} {'cases':>6} {'recovered':>10} {'lost':>8} {'misreads':>9} {'tracebacks':>10}")
        for kind, row in list(r["kinds"].items()) + [("total", r["total"])]:
            print(f"{kind:<14} {row['cases']:>6} {row['recovered']:>10} {row['lost']:>8} "
                  f"{row['misreads']:>9} {row['tracebacks']:>10}")
        print(f"{r['messages']} messages in the undamaged log ({size} bytes); {r['wall_s']} s")
        for p in r["problems"][:20]:
            print(f"  case {p['case']} ({p['damage']}): {p['problem']}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
