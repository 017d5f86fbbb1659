#!/usr/bin/env python3
"""Soak test: a long free-running, recorded swarm with faults (not in the suite).

    python scripts/soak.py [--robots 8] [--sim-minutes 30] [--kills 12] [--stop-s 10] \
        [--seed 1] [--out reports/soak] [--workdir /tmp/repatt-soak] [--json]

Runs ``repatt-swarm --processes --free-running --respawn --record`` (one controller
process per robot, the world paced to the wall clock at 40 Hz) for ``--sim-minutes`` of
simulated time and, at seeded random moments, SIGKILLs ``--kills`` controller processes
(each respawned by ``repatt-swarm``; a robot is not killed again within
:data:`MIN_ALIVE_S` s of wall time of its last start) and SIGSTOPs the recorder's writer
process for ``--stop-s`` s of wall time (then SIGCONT); the moments are drawn in simulated
time, which the script follows on the swarm's progress bar (stderr).  Every minute of wall time it
samples the resident memory (RSS) of every process.  Afterwards it reads the log:

* per fault, from the killed robot's ``cmd_vel`` and ``odom`` in the log: the gap without
  commands (s of sim time), how long the robot stood in it (slower than
  :data:`STAND_SPEED` / :data:`STAND_TURN` between odometry messages) and that it drove on
  (moved more than :data:`DROVE_M` within :data:`DRIVE_WINDOW_S` s after its first new
  command);
* the log complete: messages per topic in the log (read through with the project's reader)
  against the world's own counts (the summary's ``published``); ``/diagnostics`` also
  carries the controllers' statuses, so there the log must hold at least the world's;
* readable by ``rosbags`` (AnyReader) and ``mcap`` (make_reader): their message counts;
* RSS growth per hour (MiB/h, a least-squares line through the samples after the first
  :data:`WARMUP_S` s) of the world's process, the writer and each controller process
  that lived at least :data:`MIN_FIT_S` s;
* the writer stop: whether the run waited (the summary's ``recording.waits`` /
  ``waited_s``: the queue filled and the run held until the writer came back) or the
  queue held it.

Writes ``OUT/soak.json`` (with the command, seed, commit and wall time) and prints a
short report (``--json``: the JSON).  The log itself stays in ``--workdir``.  Times: s.
"""
from __future__ import annotations

import argparse
import json
import math
import os
from pathlib import Path
import random
import signal
import subprocess
import sys
import time

ROOT = Path(__file__).resolve().parent.parent

#: s of wall time a controller process lives at least before it may be killed (its start-up)
MIN_ALIVE_S = 60.0
#: s of simulated time before the first fault (every robot driving by then)
FIRST_FAULT_S = 120.0
#: s of simulated time between two faults at least
FAULT_SPACING_S = 20.0
#: s of wall time between two RSS samples
RSS_PERIOD_S = 60.0
#: s of wall time of start-up left out of the RSS growth fits
WARMUP_S = 300.0
#: s of wall time a process must have been sampled over to get a growth figure
MIN_FIT_S = 600.0
#: s of sim time without a cmd_vel that counts as a gap (the controllers send one per 25 ms step)
GAP_S = 0.3
#: s of sim time: a kill's gap is at least this long (a new controller process takes seconds)
KILL_GAP_S = 1.0
#: s of sim time before the progress bar's reading at the kill from which its gap is looked for
MATCH_SLACK_S = 2.0
#: m a robot must move after a fault to count as driving on
DROVE_M = 0.1
#: s of sim time after the first new command within which it must have driven on
DRIVE_WINDOW_S = 60.0
#: m/s and rad/s: slower than this between two odometry messages counts as standing
STAND_SPEED, STAND_TURN = 0.02, 0.05
MIB = 1024.0 * 1024.0


def _args(argv):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", type=int, default=8)
    ap.add_argument("--sim-minutes", type=float, default=30.0)
    ap.add_argument("--kills", type=int, default=12)
    ap.add_argument("--stop-s", type=float, default=10.0)
    ap.add_argument("--targets", type=int, default=2000,
                    help="targets (many: the run goes to the time cap, --until-fraction 1)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", default=str(ROOT / "reports" / "soak"))
    ap.add_argument("--workdir", default="/tmp/repatt-soak")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--reanalyse", action="store_true",
                    help="analyse the run kept in --workdir again (soak_seedS_run.json), not run")
    args = ap.parse_args(argv)
    need = min_sim_minutes(args.kills)
    if args.kills < 0 or args.robots < 1:
        ap.error("--kills must be >= 0 and --robots >= 1")
    if not args.reanalyse and args.sim_minutes < need:
        ap.error(f"--sim-minutes {args.sim_minutes:g} leaves no room for {args.kills} kill(s) and the "
                 f"writer stop: faults start at {FIRST_FAULT_S:g} s of simulated time, {FAULT_SPACING_S:g} s "
                 f"apart, before 92 % of the run; use --sim-minutes >= {need:g}")
    return args


def min_sim_minutes(kills: int) -> float:
    """Return the shortest ``--sim-minutes`` whose fault window holds ``kills`` kills and the writer stop.

    The ``kills`` + 1 faults lie in [:data:`FIRST_FAULT_S`, 0.92 * run], :data:`FAULT_SPACING_S`
    apart; rounded up to a tenth of a minute.
    """
    sim_s = (FIRST_FAULT_S + max(0, kills) * FAULT_SPACING_S + 1.0) / 0.92
    return math.ceil(sim_s / 6.0) / 10.0


def _commit() -> str:
    """Return the commit of this tree ("-dirty" if changed; ``SOAK_COMMIT`` when run from an export)."""
    if os.environ.get("SOAK_COMMIT"):
        return os.environ["SOAK_COMMIT"]
    try:
        head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True,
                              text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain", "-uno"],
                               capture_output=True, text=True).stdout.strip()
        return head + ("-dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def _say(msg: str) -> None:
    sys.stderr.write(f"soak: {msg}\n")
    sys.stderr.flush()


class Processes:
    """The swarm's process tree: the world's process, its controllers (by robot) and the writer."""

    def __init__(self, pid: int):
        import psutil
        self.main = psutil.Process(pid)
        self.started: dict[int, float] = {}       # controller pid -> wall time first seen

    def controllers(self) -> dict[int, object]:
        """Return {robot: psutil.Process} of the running controller processes."""
        import psutil
        out = {}
        try:
            kids = self.main.children()
        except psutil.Error:
            return out
        for p in kids:
            try:
                cmd = p.cmdline()
            except psutil.Error:
                continue
            if "repatt_ros.ros.controller_node" not in cmd:
                continue
            rid = next((int(a.split(":=")[1]) for a in cmd if a.startswith("robot_id:=")), None)
            if rid is not None:
                out[rid] = p
                self.started.setdefault(p.pid, time.monotonic())
        return out

    def writer(self):
        """Return the MCAP writer process (the forked child that is not a controller), or None."""
        import psutil
        try:
            for p in self.main.children():
                if "repatt_ros.ros.controller_node" not in p.cmdline():
                    return p
        except psutil.Error:
            pass
        return None

    def rss(self) -> list[dict]:
        """Return [{name, pid, rss_mib}] of every process now."""
        import psutil
        procs = [("world", self.main)]
        w = self.writer()
        if w is not None:
            procs.append(("writer", w))
        procs += [(f"robot_{r}", p) for r, p in sorted(self.controllers().items())]
        out = []
        for name, p in procs:
            try:
                out.append({"name": name, "pid": p.pid, "rss_mib": round(p.memory_info().rss / MIB, 2)})
            except psutil.Error:
                pass
        return out


def _schedule(rng: random.Random, kills: int, sim_s: float) -> list[float]:
    """Return ``kills`` + 1 fault times (s of simulated time), sorted, spaced.

    Drawn uniformly in [:data:`FIRST_FAULT_S`, 0.92 * ``sim_s``] until they are
    :data:`FAULT_SPACING_S` apart (the draws of the committed soak); a window too short for
    them is a ValueError (``_args`` refuses such a run first), and after 10,000 draws of a
    tight window the spacing is built in (gaps drawn over the slack) instead of waiting.
    """
    lo, hi = FIRST_FAULT_S, sim_s * 0.92
    slack = hi - lo - kills * FAULT_SPACING_S
    if slack < 0:
        raise ValueError(f"{kills + 1} faults {FAULT_SPACING_S:g} s apart do not fit in "
                         f"[{lo:g}, {hi:g}] s of simulated time")
    for _ in range(10_000):
        times = sorted(rng.uniform(lo, hi) for _ in range(kills + 1))
        if all(b - a >= FAULT_SPACING_S for a, b in zip(times, times[1:])):
            return times
    offsets = sorted(rng.uniform(0.0, slack) for _ in range(kills + 1))
    return [lo + o + k * FAULT_SPACING_S for k, o in enumerate(offsets)]


def _sim_time(stderr: Path) -> float:
    """Return the sim time (s) the swarm's progress bar shows last (0.0 before the first step)."""
    import re
    try:
        with open(stderr, "rb") as f:
            f.seek(max(0, f.seek(0, 2) - 4096))
            tail = f.read().decode(errors="replace")
    except OSError:
        return 0.0
    found = re.findall(r"sim ([0-9.]+) s", tail)
    return float(found[-1]) if found else 0.0


def run_swarm(args, log: Path, summary: Path) -> dict:
    """Run the swarm with its faults; return {faults, rss, wall_s, summary, returncode, stderr_tail}."""
    from repatt_ros.tools.swarm.processes import fresh_domain_id
    domain = fresh_domain_id()
    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "ROS_DOMAIN_ID": str(domain)}
    sim_s = args.sim_minutes * 60.0
    cmd = [sys.executable, "-m", "repatt_ros.tools.swarm", "--robots", str(args.robots),
           "--processes", "--free-running", "--respawn", "--targets", str(args.targets),
           "--until-fraction", "1.0", "--time-cap", f"{sim_s:g}", "--seed", str(args.seed),
           "--record", str(log), "--summary", str(summary), "--domain-id", str(domain)]
    rng = random.Random(args.seed)
    times = _schedule(rng, args.kills, sim_s)
    stop_at = times.pop(len(times) // 2)             # the writer stop: mid-run
    _say(f"launching {' '.join(cmd[2:])}")
    out_f = open(log.with_suffix(".stdout"), "w")
    err_f = open(log.with_suffix(".stderr"), "w")
    t0 = time.monotonic()
    proc = subprocess.Popen(cmd, stdout=out_f, stderr=err_f, env=env, cwd=str(ROOT))
    tree = Processes(proc.pid)
    faults, rss, next_rss = [], [], 0.0
    try:
        while proc.poll() is None:
            now = time.monotonic() - t0
            sim = _sim_time(log.with_suffix(".stderr"))
            ctrls = tree.controllers()
            if now >= next_rss:
                next_rss = now + RSS_PERIOD_S
                rss.append({"wall_s": round(now, 1), "procs": tree.rss()})
                _say(f"{now / 60:.1f} min, sim {sim:.0f} s: {len(ctrls)} controllers, "
                     f"{len(faults)} faults so far, "
                     f"RSS world {rss[-1]['procs'][0]['rss_mib'] if rss[-1]['procs'] else '?'} MiB")
            if stop_at is not None and sim >= stop_at:
                w = tree.writer()
                if w is not None:
                    w.send_signal(signal.SIGSTOP)
                    _say(f"writer {w.pid} SIGSTOPped for {args.stop_s:g} s")
                    time.sleep(args.stop_s)
                    w.send_signal(signal.SIGCONT)
                    faults.append({"kind": "writer_stop", "wall_s": round(now, 1),
                                   "sim_time_s": sim, "pid": w.pid,
                                   "stopped_s": args.stop_s})
                stop_at = None
                continue
            if times and sim >= times[0]:
                ready = [r for r, p in ctrls.items()
                         if time.monotonic() - tree.started.get(p.pid, 0.0) >= MIN_ALIVE_S]
                if ready:
                    times.pop(0)
                    r = rng.choice(sorted(ready))
                    p = ctrls[r]
                    p.send_signal(signal.SIGKILL)
                    faults.append({"kind": "kill", "wall_s": round(now, 1), "robot": r, "pid": p.pid,
                                   "progress_sim_s": sim})
                    _say(f"SIGKILL robot_{r} controller (pid {p.pid}) at {now:.0f} s wall, sim {sim:.0f} s")
            time.sleep(0.5)
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        proc.wait()
        out_f.close()
        err_f.close()
    wall = time.monotonic() - t0
    try:
        summ = json.loads(summary.read_text())
    except (OSError, ValueError):
        summ = None
    tail = log.with_suffix(".stderr").read_text(errors="replace").splitlines()[-20:]
    return {"faults": faults, "rss": rss, "wall_s": round(wall, 1), "summary": summ,
            "returncode": proc.returncode, "stderr_tail": tail, "command": cmd[2:],
            "unused_fault_times": len(times)}


def _gaps(times_ns: list[int]) -> list[tuple[int, int]]:
    """Return [(last before, first after)] of the gaps longer than :data:`GAP_S` in sorted times."""
    lim = int(GAP_S * 1e9)
    return [(a, b) for a, b in zip(times_ns, times_ns[1:]) if b - a > lim]


def analyse_faults(log: Path, robots: int, kills: list[dict]) -> list[dict]:
    """Per kill: the robot's command gap, how long it stood and whether it drove on (s of sim time, m)."""
    import math
    from repatt_ros.ros.wire import topics
    from repatt_ros.ros.wire.bus_values import odom_pose
    from repatt_ros.tools.mcap.reading import McapLog
    cmd = {topics.robot_topic(i, topics.CMD_VEL): i for i in range(robots)}
    odo = {topics.robot_topic(i, topics.ODOM): i for i in range(robots)}
    cmd_t = {i: [] for i in range(robots)}
    poses = {i: [] for i in range(robots)}
    with McapLog(log) as mlog:
        for topic, t, data in mlog.messages(list(cmd) + list(odo)):
            if topic in cmd:
                cmd_t[cmd[topic]].append(t)
            else:
                _, pose = odom_pose(data)
                if pose is not None:
                    poses[odo[topic]].append((t, pose[0], pose[1], pose[2]))
    out = []
    by_robot: dict[int, list] = {}
    for k in kills:
        by_robot.setdefault(k["robot"], []).append(k)
    for r, ks in by_robot.items():
        gaps = _gaps(cmd_t[r])
        for k in ks:
            row = dict(k)
            # the kill's gap: the first one of at least KILL_GAP_S starting from just before the
            # sim time the progress bar showed (it lags the world by a refresh); a loaded machine
            # adds short gaps of its own, and a new controller may pause once after its start
            after = int((k["progress_sim_s"] - MATCH_SLACK_S) * 1e9)
            found = [g for g in gaps if g[0] >= after and g[1] - g[0] >= KILL_GAP_S * 1e9]
            if not found:
                row.update(found=False)
                out.append(row)
                continue
            a, b = found[0]
            later = [g for g in gaps if b <= g[0] <= b + int(DRIVE_WINDOW_S * 1e9)]
            ps = [p for p in poses[r] if a - int(1e9) <= p[0] <= b + int(DRIVE_WINDOW_S * 1e9)]
            stood_ns, first_stand, moved_m, origin = 0, None, 0.0, None
            for (t0, x0, y0, h0), (t1, x1, y1, h1) in zip(ps, ps[1:]):
                dt = (t1 - t0) * 1e-9
                if dt <= 0:
                    continue
                turn = abs(math.atan2(math.sin(h1 - h0), math.cos(h1 - h0))) / dt
                standing = math.hypot(x1 - x0, y1 - y0) / dt < STAND_SPEED and turn < STAND_TURN
                if t0 >= a and standing and (t1 <= b or origin is None):
                    stood_ns += t1 - t0
                    first_stand = t0 if first_stand is None else first_stand
                if t0 >= b:
                    origin = origin or (x0, y0)
                    moved_m = max(moved_m, math.hypot(x1 - origin[0], y1 - origin[1]))
            row.update(found=True, sim_time_s=round(a * 1e-9, 3),
                       no_command_s=round((b - a) * 1e-9, 3),
                       later_gaps_s=[round((g1 - g0) * 1e-9, 3) for g0, g1 in later],
                       stopped_after_s=(round((first_stand - a) * 1e-9, 3)
                                        if first_stand is not None else None),
                       stood_s=round(stood_ns * 1e-9, 3),
                       moved_after_m=round(moved_m, 3), drove_on=moved_m > DROVE_M)
            out.append(row)
    return sorted(out, key=lambda f: f["wall_s"])


def check_log(log: Path, published: dict) -> dict:
    """Messages per topic in the log vs the world's counts; the counts of rosbags and mcap."""
    from repatt_ros.tools.mcap.reading import McapLog
    counts: dict[str, int] = {}
    with McapLog(log) as mlog:
        for topic, _, _ in mlog.messages():
            counts[topic] = counts.get(topic, 0) + 1
        damaged = [d.as_dict() for d in mlog.verify()]
    missing = {}
    for topic, n in published.items():
        have = counts.get(topic, 0)
        if (have < n) if topic == "/diagnostics" else (have != n):
            missing[topic] = {"world": n, "log": have}
    out = {"messages": sum(counts.values()), "topics": len(counts), "damaged": damaged,
           "world_topics_checked": len(published), "mismatches": missing,
           "complete": not missing and not damaged}
    try:
        from rosbags.highlevel import AnyReader
        with AnyReader([log]) as reader:
            out["rosbags_messages"] = sum(1 for _ in reader.messages())
    except Exception as exc:  # noqa: BLE001 - reported, not raised
        out["rosbags_error"] = f"{type(exc).__name__}: {exc}"
    try:
        from mcap.reader import make_reader
        with open(log, "rb") as f:
            out["mcap_messages"] = sum(1 for _ in make_reader(f).iter_messages())
    except Exception as exc:  # noqa: BLE001
        out["mcap_error"] = f"{type(exc).__name__}: {exc}"
    return out


def rss_growth(samples: list[dict]) -> dict:
    """Return {process: {pid, samples, first_mib, last_mib, mib_per_hour}} (least squares after warm-up)."""
    series: dict[tuple, list] = {}
    for s in samples:
        for p in s["procs"]:
            series.setdefault((p["name"], p["pid"]), []).append((s["wall_s"], p["rss_mib"]))
    out = {}
    for (name, pid), pts in series.items():
        fit = [(t, m) for t, m in pts if t >= WARMUP_S]
        entry = {"pid": pid, "samples": len(pts), "first_mib": pts[0][1], "last_mib": pts[-1][1],
                 "max_mib": max(m for _, m in pts), "mib_per_hour": None}
        if len(fit) >= 3 and fit[-1][0] - fit[0][0] >= MIN_FIT_S:
            n = len(fit)
            mt = sum(t for t, _ in fit) / n
            mm = sum(m for _, m in fit) / n
            var = sum((t - mt) ** 2 for t, _ in fit)
            slope = sum((t - mt) * (m - mm) for t, m in fit) / var if var else 0.0
            entry["mib_per_hour"] = round(slope * 3600.0, 2)
        out[f"{name} (pid {pid})"] = entry
    return out


def writer_stop_outcome(stops: list, recording: dict) -> str:
    """Say what the writer stop did: the run waited, the queue held it, or no stop happened."""
    if not stops:
        return "no writer stop happened (the run ended before its moment, or no writer was found)"
    if recording.get("waits"):
        return (f"the run waited: {recording.get('waits')} time(s), {recording.get('waited_s')} s in all, "
                f"longest {recording.get('longest_wait_s')} s (the queue filled; nothing dropped)")
    return "the queue held it (the run never waited)"


def main(argv=None) -> int:
    args = _args(argv)
    work = Path(args.workdir)
    work.mkdir(parents=True, exist_ok=True)
    log = work / f"soak_seed{args.seed}.mcap"
    kept = work / f"soak_seed{args.seed}_run.json"
    this = "python scripts/soak.py " + " ".join(argv if argv is not None else sys.argv[1:])
    if args.reanalyse:
        run = json.loads(kept.read_text())
        t_begin, commit = run["t_begin"], run["commit"]
    else:
        for stale in (log, log.with_suffix(".stdout"), log.with_suffix(".stderr")):
            stale.unlink(missing_ok=True)
        t_begin = time.time()
        commit = _commit()
        run = run_swarm(args, log, work / f"soak_seed{args.seed}_summary.json")
        run["soak_command"] = this
        kept.write_text(json.dumps({**run, "t_begin": t_begin, "commit": commit}))
    summ = run["summary"] or {}
    _say(f"swarm exited {run['returncode']} after {run['wall_s']:.0f} s; reading the log")
    kills = [f for f in run["faults"] if f["kind"] == "kill"]
    result = {
        "command": run.get("soak_command", this), "analysis_command": this,
        "swarm_command": run["command"], "seed": args.seed, "commit": commit,
        "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(t_begin)),
        "wall_s": run["wall_s"], "returncode": run["returncode"],
        "sim_time_s": summ.get("sim_time"), "real_time_factor": summ.get("real_time_factor"),
        "delivered": summ.get("delivered"), "respawns": summ.get("respawns"),
        "recording": summ.get("recording"),
        "faults": analyse_faults(log, args.robots, kills) if log.exists() else kills,
        "writer_stop": [f for f in run["faults"] if f["kind"] == "writer_stop"],
        "rss_samples": run["rss"], "rss_growth": rss_growth(run["rss"]),
        "log": check_log(log, summ.get("published", {})) if log.exists() else None,
        "log_bytes": log.stat().st_size if log.exists() else 0,
        "stderr_tail": run["stderr_tail"], "unused_fault_times": run["unused_fault_times"],
    }
    rec = summ.get("recording") or {}
    result["writer_stop_outcome"] = writer_stop_outcome(result["writer_stop"], rec)
    result["total_wall_s"] = round(time.time() - t_begin, 1)
    result["commit_of_the_analysis"] = _commit()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "soak.json").write_text(json.dumps(result, indent=1) + "\n")
    if args.json:
        print(json.dumps(result))
    else:
        ok = [f for f in result["faults"] if f.get("drove_on")]
        print(f"soak: {result['sim_time_s']} s simulated in {run['wall_s']:.0f} s wall; "
              f"{len(kills)} kills ({len(ok)} drove on); writer stop: {result['writer_stop_outcome']}; "
              f"log complete: {result['log'] and result['log']['complete']}; {out / 'soak.json'}")
    return 0 if run["returncode"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
