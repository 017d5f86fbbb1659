"""``repatt-experiments``: run, report and list the paper's experiments.

    repatt-experiments list
    repatt-experiments run exp1_idealised [--reps N] [--workers K] [--out DIR] [--dask tcp://host:port]
    repatt-experiments run exp5_source_localisation --platform ros --out reports/exp5_ros
    repatt-experiments plan c5_platforms [--platform ros] [--json]
    repatt-experiments report exp1_idealised [--out DIR]
    repatt-experiments report exp5_source_localisation --platform ros --out reports/exp5_ros \
        --beside reports/exp5_source_localisation
    repatt-experiments command exp1_idealised --cell 'distribution=uniform|algorithm=rep_att' --rep 3
    repatt-experiments reproduce [--reports DIR] [--out FILE] [--readme README.md] [--quiet]

``run`` appends to DIR/results.csv (default reports/NAME; reports/NAME_ros for
``--platform ros`` on a definition that runs on the engine) and resumes where an earlier
run stopped; each run runs where its definition says (``platform: engine | ros``, or a
platform axis), or on ``--platform``'s; ``plan`` prints the runs, the expected simulated
time and a wall-time estimate for this machine from short calibration runs; ``command``
prints the ``repatt-sim`` line that recomputes one
row exactly; ``reproduce`` writes reports/REPRODUCTION.md (the paper's claims C1 ... C8,
verdicts and evidence, from the committed tables) and the README's generated verdicts,
saying on stderr what it is doing while it works (not with ``--quiet``).  Every verb that
writes files prints their paths on stdout.
"""
from __future__ import annotations

import csv
import json
import os
from pathlib import Path
import shlex
import sys
import time

from repatt_ros.common.cli import OneLineParser, quiet_closed_stdout, stdout_closed
from repatt_ros.core.params import ParamError
from repatt_ros.tools.experiments.definitions import ALIASES, available, experiments_dir, load_experiment
from repatt_ros.tools.experiments.platforms import RunFailed
from sim_world.layouts import layout_for, layout_options


def build_parser():
    ap = OneLineParser(prog="repatt-experiments",
                       description="The paper's experiments, on the fast engine or the ROS 2 stack.")
    sub = ap.add_subparsers(dest="cmd", required=True, parser_class=OneLineParser)
    sub.add_parser("list", help="the experiments defined in config/experiments/")
    run = sub.add_parser("run", help="run (or resume) an experiment")
    run.add_argument("name")
    run.add_argument("--reps", type=int, help="repetitions per cell (default: the definition's)")
    run.add_argument("--workers", type=int, help="local worker processes (default: all cores)")
    run.add_argument("--out", help="results folder (default reports/NAME)")
    run.add_argument("--dask", metavar="ADDRESS", help="scheduler of an existing Dask cluster")
    run.add_argument("--dask-timeout", type=float, metavar="S",
                     help="s the Dask scheduler has to answer the connection (default 5)")
    run.add_argument("--run-timeout", type=float, metavar="S",
                     help="wall seconds a ROS run may take before it is killed "
                          "(default max(600, 2 x the time cap))")
    run.add_argument("--json", action="store_true",
                     help="print the summary as JSON (the progress bar stays on stderr)")
    run.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    plan = sub.add_parser("plan", help="runs, simulated time and a wall-time estimate, before running")
    plan.add_argument("name")
    plan.add_argument("--reps", type=int, help="repetitions per cell (default: the definition's)")
    plan.add_argument("--workers", type=int, help="local worker processes (default: all cores)")
    plan.add_argument("--out", help="results folder whose rows count as done (default as run's)")
    plan.add_argument("--json", action="store_true", help="print the plan as JSON")
    rep = sub.add_parser("report", help="statistics, figures and REPORT.md from the results")
    rep.add_argument("name")
    rep.add_argument("--out", help="results folder (default reports/NAME)")
    rep.add_argument("--beside", metavar="DIR",
                     help="a results folder of the same definition on the other platform, "
                          "reported beside these rows")
    repro = sub.add_parser("reproduce",
                           help="REPRODUCTION.md: the paper's claims against the committed tables")
    repro.add_argument("--reports", default="reports",
                       help="folder of the committed tables (default reports)")
    repro.add_argument("--out", help="report file (default REPORTS/REPRODUCTION.md)")
    repro.add_argument("--readme", default="README.md",
                       help="README whose generated verdicts block is updated "
                            "(default README.md; '' for none)")
    repro.add_argument("--quiet", action="store_true",
                       help="no progress lines on stderr (what it is doing, while it works)")
    cmd = sub.add_parser("command", help="the repatt-sim (or, for a ROS run, repatt-swarm) command "
                                         "recomputing one row")
    cmd.add_argument("name")
    cmd.add_argument("--cell", required=True)
    cmd.add_argument("--rep", type=int, required=True)
    for p in (run, plan, rep, cmd):
        p.add_argument("--platform", choices=("engine", "ros"),
                       help="run every cell there (with a platform axis: only that level's cells)")
    return ap


def sim_command(exp, cell, rep):
    """Return the command line that recomputes one row: ``repatt-sim``, or ``repatt-swarm`` for ROS."""
    seed = exp.seed(cell, rep)
    ros = exp.platform_of(cell) == "ros"
    parts = ["repatt-swarm" if ros else "repatt-sim", "--seed", str(seed)]
    for path, _ in exp.plugins:          # as the definition names them, relative to it
        parts += ["--plugin", path if Path(path).is_absolute() or exp.path is None
                  else os.path.relpath(exp.path.parent / path)]
    for key, value in cell.overrides.items():
        v = {True: "true", False: "false"}.get(value, value) if isinstance(value, bool) else value
        parts += ["--set", f"{key}={v}"]
    return " ".join(shlex.quote(p) for p in parts + (["--workers", "0", "--json"] if ros else ["--json"]))


def idealized_times(exp):
    """{(distribution, world_size): {t_min, printed, form, n_targets, t_min_all, printed_all, n_all}}.

    Eq 6 in seconds: ``t_min`` / ``printed`` with N_T = the goal count (the targets T90
    measures, ``rules.goal_count``: 180 of 200), ``*_all`` with N_T = every target (200).
    """
    from sim_world.idealized import idealized_for  # lazy: start-up (numba via sim_world.rules: 0.13 s)
    out = {}
    for cell in exp.cells():
        params = exp.params(cell)
        key = (params.world.distribution, params.world.size)
        if key not in out:
            targets, _ = layout_for(params.world, seed=params.run.seed, options=layout_options(params))
            ideal = idealized_for(params, targets)
            every = idealized_for(params, targets, n_targets=len(targets))
            out[key] = {"t_min": ideal["t_min"], "printed": ideal["t_min_printed"],
                        "form": params.run.idealized_form, "n_targets": ideal["n_targets"],
                        "t_min_all": every["t_min"], "printed_all": every["t_min_printed"],
                        "n_all": every["n_targets"]}
    return out


def _provenance(rows, sessions) -> str:
    """Return "HASH (clean: True)" of the rows' commits, else of the last session, or "not recorded"."""
    pairs = sorted({(r.get("commit"), r.get("tree_clean")) for r in rows if r.get("commit")})
    if not pairs and sessions and sessions[-1].get("commit"):
        pairs = [(sessions[-1]["commit"], sessions[-1].get("tree_clean", "not recorded"))]
    return ", ".join(f"{c[:12]} (clean: {t})" for c, t in pairs) or "not recorded"


def _current(exp, path: Path) -> list[dict]:
    """Return the rows of ``path`` that belong to ``exp`` as it is now; ParamError when there are none."""
    from repatt_ros.tools.experiments.runner import current_rows  # lazy: start-up (the runner: 20 ms)
    if not path.is_file():
        raise ParamError(f"no results at {path}; run `repatt-experiments run {exp.name}` first")
    with open(path, newline="") as f:
        rows, stale = current_rows(exp, list(csv.DictReader(f)))
    if stale:
        print(f"  {path}: {stale} rows of another version of the definition or platform are ignored",
              file=sys.stderr)                  # stdout names the files written, nothing else
    if not rows:
        raise ParamError(f"no results of the current definition in {path}")
    return rows


def _plan(args, exp, out: Path) -> int:
    """Run the ``plan`` verb: print (or ``--json``) the runs and the estimated wall time."""
    from repatt_ros.tools.experiments.plan import describe, plan  # lazy: start-up (the engine, numba: 0.15 s)
    if args.reps is not None and args.reps < 1:
        raise ParamError("--reps must be >= 1")
    if args.workers is not None and args.workers < 1:
        raise ParamError("--workers must be >= 1")
    path = out / "results.csv"
    rows = []
    if path.is_file():
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    say = None if args.json else (lambda line: sys.stderr.write(f"  {line}\n"))
    p = plan(exp, rows, reps=args.reps, workers=args.workers, progress=say)
    p["results"] = str(path)
    print(json.dumps(p) if args.json else "\n".join(describe(p)))
    return 0


def _reproduce(args) -> int:
    """Run the ``reproduce`` verb: write the report and its figures, update the README's block.

    Progress (a line on stderr as each step of about 2 s at most starts) unless ``--quiet``;
    stdout names the files written.
    """
    say = None if args.quiet else (lambda line: print(f"  {line}", file=sys.stderr, flush=True))
    if say:
        say("loading the statistics and the plots (scipy, matplotlib)")
    from repatt_ros.tools.experiments.reproduction.report import (  # lazy: start-up (scipy, matplotlib)
        readme_block, update_readme, write_reproduction)
    written, results = write_reproduction(args.reports, args.out, progress=say)
    for p in written:
        print(p)
    for r in results:
        for line in r.get("prose_problems", []):
            print(f"repatt-experiments reproduce: evidence contradicted: {line}", file=sys.stderr)
    if args.readme:
        readme = Path(args.readme)
        if readme.is_file() and update_readme(readme, readme_block(results)):
            print(readme)
        else:
            print(f"  {readme}: no reproduction block (markers) to update")
    return 0


@quiet_closed_stdout
def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.cmd == "list":
            names = available()
            if not names:
                raise ParamError(f"no experiment definitions (*.yaml) in {experiments_dir()} "
                                 "(set REPATT_CONFIG_DIR to a folder holding params.yaml and experiments/)")
            for name in names:
                exp = load_experiment(name)
                n = len(exp.cells())
                print(f"{name:24s} {n:3d} cells x {exp.repetitions} reps  {exp.description.strip()[:60]}")
            for old, new in ALIASES.items():
                print(f"{old:24s} alias of {new} (its definition and its folder reports/{new})")
            return 0
        if args.cmd == "reproduce":
            return _reproduce(args)
        exp = load_experiment(args.name)
        base_platform = exp.platform
        if getattr(args, "platform", None):
            exp = exp.on_platform(args.platform)
        default_dir = exp.name if exp.platform == base_platform else f"{exp.name}_{exp.platform}"
        out = Path(getattr(args, "out", None) or Path("reports") / default_dir)
        if args.cmd == "command":
            cells = {c.key: c for c in exp.cells()}
            if args.cell not in cells:
                raise ParamError(f"no cell {args.cell!r}; cells are: {', '.join(cells)}")
            print(sim_command(exp, cells[args.cell], args.rep))
            return 0
        if args.cmd == "run":
            if args.reps is not None and args.reps < 1:
                raise ParamError("--reps must be >= 1")
            if args.workers is not None and args.workers < 1:
                raise ParamError("--workers must be >= 1")
            if args.run_timeout is not None and args.run_timeout <= 0:
                raise ParamError("--run-timeout must be > 0")
            if args.dask_timeout is not None and not args.dask_timeout > 0:
                raise ParamError("--dask-timeout must be > 0")
            from repatt_ros.tools.experiments.runner import run_experiment  # lazy: start-up (runner: 20 ms)
            summary = run_experiment(exp, out, reps=args.reps, workers=args.workers,
                                     dask_address=args.dask, progress=not args.quiet,
                                     time_limit=args.run_timeout, dask_timeout=args.dask_timeout,
                                     command=None if argv is None
                                     else " ".join(["repatt-experiments", *argv]))
            if args.json:
                print(json.dumps(summary))
            else:
                print(f"{exp.name}: {summary['runs_done_now']} runs done now, "
                      f"{summary['runs_skipped']} already in {summary['results']}, "
                      f"{summary['outcome']}; wall {summary['wall_time']:.1f} s "
                      f"on {os.cpu_count()} cores")
                if summary["repaired_partial_row"]:
                    print("  a partial last row (interrupted writer) was discarded and redone")
            return 0
        if args.cmd == "plan":
            return _plan(args, exp, out)
        if args.cmd == "report":
            from repatt_ros.tools.experiments.reports.bands import (  # lazy: start-up (scipy, matplotlib)
                write_platform_band_report)
            from repatt_ros.tools.experiments.reports.cells import write_report
            from repatt_ros.tools.experiments.reports.distributions import write_distribution_report
            rows = _current(exp, out / "results.csv")
            if args.beside:
                other = load_experiment(args.name)
                other = other if exp.platform != other.platform else other.on_platform(
                    "engine" if exp.platform == "ros" else "ros")
                rows = rows + _current(other, Path(args.beside) / "results.csv")
            meta_path = out / "run_meta.json"
            meta = json.loads(meta_path.read_text()) if meta_path.exists() else {}
            sessions = meta.get("sessions", [])
            ref = exp.name if exp.path is None or exp.path.parent == experiments_dir() else args.name
            info = {"command": f"repatt-experiments run {ref}", "base seed": exp.base_seed,
                    "wall time (s, all sessions)": meta.get("wall_time_total_s"),
                    "cores": sessions[-1]["cores"] if sessions else os.cpu_count(),
                    "runs": len(rows), "report written": time.strftime("%Y-%m-%d %H:%M")}
            info["commit (tree clean)"] = _provenance(rows, sessions)
            if exp.plugins:
                info["plugins"] = ", ".join(f"{path} (sha256 {sha[:16]})" for path, sha in exp.plugins)
            if args.beside:
                info["rows beside"] = f"{args.beside}/results.csv"
            if exp.report == "bands":
                written = write_platform_band_report(exp.name, rows, out, definition=exp, meta=info)
            elif exp.report == "distributions":
                goal = exp.params(exp.cells()[0]).run.goal_fraction
                written = write_distribution_report(exp.name, rows, out, definition=exp, meta=info,
                                                    goal_fraction=goal)
            else:
                ideal = idealized_times(exp) if exp.idealized else None
                written = write_report(exp.name, rows, out, definition=exp, idealized=ideal, meta=info)
            for p in written:
                print(p)
            return 0
    except (ParamError, ValueError, OSError) as exc:
        if stdout_closed(exc):
            raise                       # `| head`: quiet_closed_stdout ends the command
        sys.stderr.write(f"repatt-experiments: error: {exc}\n")
        return 2
    except RunFailed as exc:
        sys.stderr.write(f"repatt-experiments: error: {exc}; the finished runs are saved, "
                         "run again to resume\n")
        return 1
    except KeyboardInterrupt:
        sys.stderr.write("repatt-experiments: interrupted; finished runs are saved, run again to resume\n")
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
