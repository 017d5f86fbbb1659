"""``repatt-experiments plan``: how many runs, how much simulated time, and how long here.

Before a sweep starts, :func:`plan` says how big it is on this machine:

* the runs (total, already in the results table, still to do), per platform;
* the expected simulated time of the runs still to do: per cell, the mean ``sim_time``
  of its rows already in the table, else of one fast-engine calibration run of the cell
  (its repetition 0; the platforms agree statistically, so the engine's time stands for
  the ROS stack's too);
* the wall time: the engine's runs at the wall time per simulated second of those
  calibration runs; the ROS stack's at the real-time factor and the start-up of one
  short ``repatt-swarm`` calibration run (:data:`ROS_CALIBRATION_S` simulated seconds)
  per distinct (robots, variant, signal model) of its cells (every run's start-up taken
  as the quickest calibration run's: the first swarm on a machine also fills the JIT
  cache); divided by the workers.

It is an estimate: a loaded machine, or runs much longer than their calibration run,
move it.  The calibration runs write nothing into the table.
"""
from __future__ import annotations

from collections import defaultdict
import os
import time

from repatt_ros.core.params import load_params
from repatt_ros.tools.experiments import platforms
from repatt_ros.tools.experiments.runner import default_workers, row_key, run_keys
from sim_world.engine.simulation import Simulation

#: simulated seconds of one ROS calibration run
ROS_CALIBRATION_S = 15.0


def plan(exp, table_rows, reps=None, workers=None, progress=None) -> dict:
    """Return the plan of ``exp`` (an Experiment) given the rows already in its table.

    ``progress``: a callable taking one line of text (what is being calibrated), or None.
    """
    say = progress or (lambda line: None)
    keys = run_keys(exp, reps)
    done = {row_key(r) for r in table_rows}
    pending = [(k, v) for k, v in keys.items() if k not in done]
    sim_of_cell = defaultdict(list)
    for r in table_rows:
        sim_of_cell[r["cell"]].append(float(r["sim_time"]))
    cells = {cell.key: cell for cell in exp.cells()}
    per_cell = {}
    engine_rate = []           # wall s per simulated s of the engine's calibration runs
    for ck, cell in cells.items():
        if not any(k[0] == ck for k, _ in pending):
            continue
        if sim_of_cell.get(ck):
            per_cell[ck] = sum(sim_of_cell[ck]) / len(sim_of_cell[ck])
            if exp.platform_of(cell) == "ros":
                continue
        say(f"engine calibration run: {ck}")
        params = load_params(overrides={**cell.overrides, "run.seed": exp.seed(cell, 0)})
        t0 = time.perf_counter()
        res = Simulation(params, exp.seed(cell, 0)).run()
        wall = time.perf_counter() - t0
        per_cell.setdefault(ck, res.sim_time)
        engine_rate.append(wall / max(res.sim_time, 1e-9))
    calib = {}
    for ck, cell in cells.items():
        if exp.platform_of(cell) != "ros" or not any(k[0] == ck for k, _ in pending):
            continue
        params = load_params(overrides=cell.overrides)
        group = (params.world.robots, params.controller.variant, params.signal.comm)
        if group in calib:
            continue
        say(f"ROS calibration run ({ROS_CALIBRATION_S:g} s simulated): {ck}")
        short = load_params(overrides={**cell.overrides, "run.time_cap": ROS_CALIBRATION_S,
                                       "run.seed": exp.seed(cell, 0)})
        s, wall = platforms.swarm_summary(short, exp.seed(cell, 0))
        rtf = float(s.get("real_time_factor") or 0.0)
        calib[group] = {"robots": group[0], "variant": group[1], "comm": group[2],
                        "real_time_factor": rtf, "startup_s": float(s.get("startup_s") or 0.0),
                        "wall_s": wall}
    if calib:       # the first swarm on a machine also compiles: every run starts as the quickest
        quickest = min(c["startup_s"] for c in calib.values())
        for c in calib.values():
            c["startup_estimate_s"] = quickest
    by_platform = defaultdict(lambda: {"runs_pending": 0, "sim_time_s": 0.0, "wall_s": 0.0})
    rate = sorted(engine_rate)[len(engine_rate) // 2] if engine_rate else 0.0
    for (ck, _rep, _seed, _h, platform), _ in pending:
        cell = cells[ck]
        sim = per_cell.get(ck, exp.time_cap)
        entry = by_platform[platform]
        entry["runs_pending"] += 1
        entry["sim_time_s"] += sim
        if platform == "ros":
            params = load_params(overrides=cell.overrides)
            c = calib[(params.world.robots, params.controller.variant, params.signal.comm)]
            rtf = c["real_time_factor"]
            entry["wall_s"] += c["startup_estimate_s"] + (sim / rtf if rtf else 0.0)
        else:
            entry["wall_s"] += sim * rate
    wall_total = 0.0
    for platform, entry in by_platform.items():
        w = workers or default_workers(platform)
        entry["workers"] = w
        entry["wall_estimate_s"] = entry["wall_s"] / w
        wall_total += entry["wall_estimate_s"]
    return {"experiment": exp.name, "runs_total": len(keys), "runs_done": len(keys) - len(pending),
            "runs_pending": len(pending),
            "sim_time_expected_s": sum(e["sim_time_s"] for e in by_platform.values()),
            "wall_estimate_s": wall_total, "cores": os.cpu_count(),
            "platforms": {p: {k: v for k, v in e.items() if k != "wall_s"} for p, e in by_platform.items()},
            "ros_calibration": list(calib.values()),
            "engine_wall_per_sim_s": rate}


def describe(p: dict) -> list[str]:
    """Return the plan as lines of text."""
    def dur(s):
        if s < 10:
            return f"{s:.1f} s"
        return f"{s:.0f} s" if s < 120 else (f"{s / 60:.1f} min" if s < 7200 else f"{s / 3600:.1f} h")
    lines = [f"{p['experiment']}: {p['runs_total']} runs, {p['runs_done']} done, {p['runs_pending']} to do"]
    for platform, e in sorted(p["platforms"].items()):
        lines.append(f"  {platform}: {e['runs_pending']} runs, {dur(e['sim_time_s'])} simulated, "
                     f"about {dur(e['wall_estimate_s'])} wall on {e['workers']} workers")
    for c in p["ros_calibration"]:
        lines.append(f"  ROS calibration ({c['robots']} robots, {c['variant']}, {c['comm']}): "
                     f"{c['real_time_factor']:.2f}x real time, {c['startup_s']:.1f} s start-up")
    lines.append(f"  estimate: about {dur(p['wall_estimate_s'])} wall on this machine "
                 f"({p['cores']} cores)")
    return lines
