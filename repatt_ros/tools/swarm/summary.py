"""``repatt-swarm``'s summary: T90, the delivered series, speed and band fractions.

:func:`summarise` builds the summary object (the ``--json`` keys); :func:`report` draws
the final snapshot, writes the summary file and prints the summary (one JSON object or
a readable line).  Times in seconds: simulated (``t90``, ``sim_time``) or wall-clock
(``wall_time``, ``startup_s``).
"""
from __future__ import annotations

from dataclasses import dataclass
import json
import os
from pathlib import Path

from repatt_ros.core.policy import STATE_NAMES
from sim_world.rules import band_text
from sim_world.snapshots import snapshot_png

#: decimals of the simulated times reported (s): the world's step times are exact to this
TIME_DIGITS = 9


@dataclass(frozen=True)
class WallTimes:
    """``time.perf_counter()`` readings (s).

    Before the world was built (``begin``), at its first step (``start``, 0.0 if it never started) and after
    the last message (``end``).
    """

    begin: float
    start: float
    end: float

    @property
    def run(self) -> float:
        """Wall time of the stepping (s), 0.0 if the world never started."""
        return (self.end - self.start) if self.start else 0.0

    @property
    def startup(self) -> float | None:
        """Wall time from building the world to its first step (s), None if it never started."""
        return (self.start - self.begin) if self.start else None


BUDGET_PHASES = ("physics", "contacts", "observe", "messages_out", "messages_in", "controllers",
                 "recording")


def step_budget(timings, steps: int, run_wall: float) -> dict:
    """Return ms of wall time per step of each phase (:data:`BUDGET_PHASES`) and ``other``.

    ``timings``: the ``timing`` dicts (phase -> s) of this process's parts (the world, its
    node, composed controllers, the recorder), summed by phase; ``other`` is the rest of
    the run's wall time ``run_wall`` (s): the executor, DDS's takes and deliveries, Python's
    dispatch of the callbacks, and whatever ran in other processes meanwhile.
    """
    total = dict.fromkeys(BUDGET_PHASES, 0.0)
    for timing in timings:
        for phase, seconds in timing.items():
            total[phase] += seconds
    per = max(int(steps), 1)
    out = {phase: round(1e3 * sec / per, 3) for phase, sec in total.items()}
    out["other"] = round(1e3 * (run_wall - sum(total.values())) / per, 3)
    out["total"] = round(1e3 * run_wall / per, 3)
    return out


def summarise(args, params, world_node, t90, goal, mode: str, processes: int, times: WallTimes,
              timings=(), interrupted: bool = False) -> dict:
    """Return the summary of a run (the ``--json`` object); ``params``: the run's Params.

    T90 (None when censored), delivered counts and series [(sim time s, delivered)], speed (real-time factor,
    messages per s, ``step_budget_ms``: :func:`step_budget` of ``timings``), the band edges (m) and time
    fractions, the input messages the controllers dropped (``dropped_inputs``) and the run's settings;
    ``interrupted``: the run was stopped by SIGINT / SIGTERM before its goal or cap (the run so far).
    """
    w = world_node.world
    run_wall = times.run
    messages = world_node.sent + world_node.received
    return {"t90": t90, "censored": t90 is None, "interrupted": bool(interrupted),
            "delivered": int(w.delivered),
            "total_targets": w.n_targets, "goal": goal, "sim_time": round(w.time, TIME_DIGITS),
            "wall_time": times.end - times.begin, "startup_s": times.startup,
            "real_time_factor": (w.time / run_wall) if run_wall > 0 else None,
            "steps": int(w.steps), "messages": messages,
            "messages_per_s": (messages / run_wall if run_wall > 0 else None),
            "step_budget_ms": step_budget(timings, w.steps, run_wall),
            "delivered_series": [list(x) for x in world_node.delivered_series],
            "band_edges": [float(e) for e in w.band_edges] if w.band_fractions() else [],
            "band_fractions": w.band_fractions(),
            "seed": params.run.seed, "robots": params.world.robots, "variant": params.controller.variant,
            "distribution": params.world.distribution, "comm": params.signal.comm,
            "queue": params.signal.queue, "world_size": params.world.size, "mode": mode,
            "processes": processes,
            "dropped_inputs": dropped_inputs(world_node),
            "published": dict(sorted(world_node.published.items())),
            "free_running": bool(getattr(args, "free_running", False)),
            "domain_id": int(os.environ["ROS_DOMAIN_ID"]), "record": args.record,
            "snapshot": args.snapshot}


def dropped_inputs(world_node) -> dict:
    """Return ``{"robots": {robot_<i>: n}, "total": n}``, the inputs the controllers dropped.

    Non-finite or out-of-range sensor values (:mod:`repatt_ros.ros.wire.input_checks`), from each
    controller's latest ``/diagnostics`` status (at most 1 s of sim time old).
    """
    robots = world_node.dropped_inputs()
    return {"robots": robots, "total": int(sum(robots.values()))}


def draw_final_snapshot(world_node, path, title: str) -> None:
    """Draw a PNG of the world's final state: ground targets and robots coloured by state."""
    w = world_node.world
    poses = w.poses()
    robots = [(float(x), float(y), STATE_NAMES[int(s)])
              for (x, y, _), s in zip(poses, world_node.cmd.state)]
    snapshot_png(path, w.scenario.half_x, w.scenario.half_y, w.scenario.nest_radius,
                 targets=w.target_xy[w.on_ground], robots=robots, radius=w.p.radius, title=title)


def outcome(summary: dict, params) -> str:
    """Return what the run measured, in words: T90 and the delivered count, or the time per band.

    A run without targets (SPEC experiment 5: one robot and a static source) has no T90 to
    censor: it says its simulated time and the time fractions per band from the source.
    """
    if summary["total_targets"]:
        t90 = summary["t90"]
        t = f"{t90:.1f} s" if t90 is not None else f"censored at {summary['sim_time']:.1f} s"
        return (f"T{round(100 * params.run.goal_fraction)} {t}; "
                f"delivered {summary['delivered']}/{summary['total_targets']}")
    if summary["band_fractions"]:
        return (f"{summary['sim_time']:.1f} s simulated, time per distance band from the source: "
                f"{band_text(summary['band_edges'], summary['band_fractions'])}")
    return f"{summary['sim_time']:.1f} s simulated, no targets"


def write_files(args, params, world_node, summary: dict) -> list[str]:
    """Write ``--snapshot`` and ``--summary`` where asked; return the paths written.

    The snapshot's title says T90, or censored, or (``summary["interrupted"]``) interrupted;
    without targets the time per band.
    """
    t90, total = summary["t90"], summary["total_targets"]
    tag = f"T{round(100 * params.run.goal_fraction)}"
    written = []
    if args.snapshot:
        w = world_node.world
        t = f"{tag} {t90:.1f} s" if t90 is not None else \
            f"{'interrupted' if summary.get('interrupted') else 'censored'} at {w.time:.0f} s"
        what = f", {w.delivered}/{total} home, {t}" if total else \
            (", interrupted" if summary.get("interrupted") else "") + "\n" + (   # the bands below
                band_text(summary["band_edges"], summary["band_fractions"], 2) if summary["band_fractions"]
                else "no targets")
        draw_final_snapshot(world_node, args.snapshot,
                            f"{params.controller.variant} (ROS 2): t = {w.time:.0f} s{what}")
        written.append(args.snapshot)
    if args.summary:
        Path(args.summary).parent.mkdir(parents=True, exist_ok=True)
        Path(args.summary).write_text(json.dumps(summary, indent=1) + "\n")
        written.append(args.summary)
    return written


def report(args, params, world_node, summary: dict, times: WallTimes) -> None:
    """Write ``--snapshot`` and ``--summary`` where asked (:func:`write_files`), then print the summary.

    ``--json`` one object, else one line (:func:`outcome`: T90 and delivered, or the time per
    band; wall time, real-time factor) and the files written.
    """
    write_files(args, params, world_node, summary)
    if args.json:
        print(json.dumps(summary))
        return
    rtf = summary["real_time_factor"] or 0.0
    robots = params.world.robots
    where = f" / {params.world.distribution}" if summary["total_targets"] else ""   # no targets: no layout
    print(f"{params.controller.variant}{where}, {robots} robot{'s' if robots != 1 else ''} "
          f"(ROS 2 + pybullet, {summary['mode']}): {outcome(summary, params)}; wall {times.run:.1f} s "
          f"+ {summary['startup_s'] or 0:.1f} s start-up ({rtf:.2f}x real time)")
    for what in ("record", "summary", "snapshot"):
        if getattr(args, what):
            print(f"  {what}: {getattr(args, what)}")
