"""Run an experiment's cells in parallel and append every finished run to a results table.

``DIR/results.csv`` holds one row per run (:data:`FIXED_COLUMNS` plus one column per
axis).  Each row is written, flushed and fsynced as soon as its run finishes, so an
interrupted sweep loses nothing; running again skips every (cell, repetition,
config hash) already present, and a partial or corrupt last row (a killed writer)
is cut off and that run redone.  ``DIR/run_meta.json`` accumulates the wall time
of every session of the sweep.

Runs go to local worker processes (``concurrent.futures``, spawn) or, with
``dask_address``, to an existing Dask distributed cluster (refused when a worker's code is
at another commit: :func:`check_workers`; a scheduler that does not answer within
``dask_timeout``, :data:`DASK_CONNECT_TIMEOUT` s by default, is one clear error and no
session is recorded: :func:`connect_dask`); both call
:func:`repatt_ros.tools.experiments.platforms.run_on`, so the rows are the same.  A run runs on
the fast engine (:func:`platforms.run_engine`) or on the ROS 2 stack (one ``repatt-swarm``:
:func:`repatt_ros.tools.experiments.platforms.run_ros`), as its cell's platform says; the row
names it (``platform``) with the run's real-time factor.  A Dask worker killed during a
run has that run redone by the scheduler elsewhere: the same seed, the same row.

The progress bar counts the runs done; on local workers its postfix also shows, every
:data:`PROGRESS_POLL_S` s, the simulated time of each ROS run in progress (read from its
swarm's ``--progress-file``), so a sweep of long runs moves before its first run ends.

Every row and every session of ``run_meta.json`` records the commit of the code that
produced it and whether the tree was clean (:func:`git_state`; ``unknown`` without git).
A results.csv written before those columns existed still loads: it is rewritten with
them (empty for the old rows) when a run appends to it.
"""
from __future__ import annotations

from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
import csv
from functools import partial
import io
import json
from multiprocessing import get_context
import os
from pathlib import Path
import platform
import signal
import subprocess
import sys
import tempfile
import time

from tqdm import tqdm

from repatt_ros.common.processes import die_with_parent
from repatt_ros.core.params import load_params
from repatt_ros.tools.experiments.definitions import config_hash, Experiment
from repatt_ros.tools.experiments.platforms import run_on
from sim_world.rules import band_text

FIXED_COLUMNS = ["experiment", "cell", "rep", "seed", "distribution", "variant", "comm", "queue",
                 "world_size", "robots", "targets", "t90", "censored", "delivered",
                 "total_targets", "sim_time", "wall_time", "config_hash", "version"]
#: Columns added after the first committed tables: optional when a table is read (a row
#: without a platform ran on the engine, where the column did not exist yet).
PLATFORM_COLUMNS = ["platform", "real_time_factor"]
PROVENANCE_COLUMNS = ["commit", "tree_clean"]
OPTIONAL_COLUMNS = PLATFORM_COLUMNS + PROVENANCE_COLUMNS
_ROOT = Path(__file__).resolve().parents[3]   # repatt_ros/tools/experiments/runner.py -> the tree
#: Fault injection for tests: with this set to N, the sweep's process kills itself
#: (SIGKILL, as a crash or an out-of-memory kill would) right after its N-th row of
#: the session is on disk, so a test of resumption does not race a fast sweep.
KILL_AFTER_ROWS_ENV = "REPATT_FAULT_KILL_AFTER_ROWS"
#: s a Dask scheduler has to answer the client's connection (distributed's own default is 30 s)
DASK_CONNECT_TIMEOUT = 5.0
#: s of wall time between the looks at the running ROS runs' progress (the bar's postfix)
PROGRESS_POLL_S = 1.0


def git_state(root=None) -> dict:
    """``{"commit": HEAD's full hash, "tree_clean": "True"/"False"}`` of the code's repository.

    Clean: ``git status --porcelain`` lists no change to tracked files and no untracked
    (not ignored) file outside ``reports/`` (the experiments' outputs, written while a
    sweep runs).  Both values are ``"unknown"`` where there is no git or no repository.
    """
    root = str(root or _ROOT)
    unknown = {"commit": "unknown", "tree_clean": "unknown"}
    try:
        head = subprocess.run(["git", "-C", root, "rev-parse", "HEAD"], capture_output=True, text=True,
                              timeout=60)
        if head.returncode != 0:
            return unknown
        status = subprocess.run(["git", "-C", root, "status", "--porcelain", "--", ".",
                                 ":(top,exclude)reports"], capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.SubprocessError):
        return unknown
    clean = "unknown" if status.returncode != 0 else str(not status.stdout.strip())
    return {"commit": head.stdout.strip(), "tree_clean": clean}


def columns_for(exp: Experiment) -> list[str]:
    """Return the fixed columns with one column per axis (after ``cell``) unless it is one already."""
    return (FIXED_COLUMNS[:2] + [a for a in exp.axes if a not in FIXED_COLUMNS + PLATFORM_COLUMNS]
            + FIXED_COLUMNS[2:] + exp.band_columns() + OPTIONAL_COLUMNS
            + (["plugins"] if exp.plugins else []))


def _worker_init(where: str) -> None:
    """Initialise a pool worker: die with the sweep (no orphan if it is killed), then warm up.

    Engine workers load the compiled engine first (:func:`_warm_up`); ROS workers do not
    (their runs are ``repatt-swarm`` processes).
    """
    die_with_parent()
    if where == "engine":
        _warm_up()


def _warm_up():
    """Load the compiled engine once (a worker's first step)."""
    from sim_world.engine.simulation import Simulation  # lazy: numba engine (0.15 s), engine workers only
    Simulation(load_params(overrides={"world.robots": 2, "world.targets": 5, "world.size": 10.0}))


def check_run_row(row: dict) -> None:
    """Raise ValueError unless ``row`` (strings) is a complete row of an experiment run."""
    int(row["rep"]), int(row["seed"]), float(row["sim_time"])
    if row["t90"]:
        float(row["t90"])


class ResultsTable:
    """An append-only CSV of runs (one experiment folder's, or a script's).

    Rows are appended and fsynced one by one; on loading, a partial or corrupt last row
    (a killed writer: no newline, or ``check(row)`` raises ValueError) is cut off and
    counted in ``repaired``, so that run is redone.  ``rows``: the rows read, as strings.
    A file whose header lacks only ``optional`` columns (an older table) is rewritten with
    them, empty in its old rows.
    """

    def __init__(self, path: Path, columns: list[str], check=check_run_row, optional=()):
        self.path = Path(path)
        self.columns = columns
        self.check = check
        self.optional = [c for c in optional if c in columns]
        self.rows: list[dict] = []
        self.repaired = 0
        self._load()

    def _load(self):
        if not self.path.exists() or self.path.stat().st_size == 0:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            with open(self.path, "w", newline="") as f:
                csv.writer(f).writerow(self.columns)
            return
        data = self.path.read_bytes()
        lines = data.split(b"\n")
        header = next(csv.reader([lines[0].decode()]))
        missing = [c for c in self.columns if c not in header]
        older = [c for c in self.columns if c in header]
        if header == older and missing and all(c in self.optional for c in missing):
            self._load_rows(data, lines, header)
            if "platform" in missing:               # rows of before the column: the engine's
                for row in self.rows:
                    row["platform"] = "engine"
            self._rewrite()
            return
        if header != self.columns:
            raise ValueError(f"{self.path}: its columns {header} are not this experiment's "
                             f"{self.columns}; use another --out folder")
        self._load_rows(data, lines, header)

    def _load_rows(self, data: bytes, lines: list, header: list) -> None:
        """Read the rows of ``data`` (columns ``header``), cutting off a partial last row."""
        good_end = len(lines[0]) + 1
        for raw in lines[1:]:
            end = good_end + len(raw) + 1
            if end > len(data) + 1 or (end == len(data) + 1 and not data.endswith(b"\n")):
                break                                   # last line without its newline
            if not raw:
                good_end = end
                continue
            try:
                fields = next(csv.reader([raw.decode()]))
                row = dict(zip(header, fields, strict=True))
                self.check(row)
            except (ValueError, UnicodeDecodeError, StopIteration):
                break
            self.rows.append({c: row.get(c, "") for c in self.columns})
            good_end = end
        if good_end < len(data):
            self.repaired = 1
            with open(self.path, "r+b") as f:
                f.truncate(good_end)

    def _rewrite(self) -> None:
        """Write the whole table anew with :attr:`columns` (atomic: a temporary file, then rename)."""
        tmp = self.path.with_name(self.path.name + ".tmp")
        with open(tmp, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(self.columns)
            w.writerows([row[c] for c in self.columns] for row in self.rows)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, self.path)

    def done_keys(self) -> set:
        """{(cell, rep, seed, config hash, platform)} of the rows (no platform: the engine)."""
        return {row_key(r) for r in self.rows}

    def append(self, row: dict) -> None:
        buf = io.StringIO()
        csv.writer(buf).writerow([row[c] for c in self.columns])
        with open(self.path, "a", newline="") as f:
            f.write(buf.getvalue())
            f.flush()
            os.fsync(f.fileno())
        self.rows.append({c: str(row[c]) for c in self.columns})


def row_key(row: dict) -> tuple:
    """(cell, rep, seed, config hash, platform) of a results row; no platform: the engine."""
    return (row["cell"], int(row["rep"]), int(row["seed"]), row["config_hash"],
            row.get("platform") or "engine")


def run_keys(exp: Experiment, reps: int | None = None) -> dict:
    """{(cell key, rep, seed, config hash, platform): (cell, rep, seed)} of the definition now."""
    hashes = {}
    out = {}
    for cell, rep, seed in exp.runs(reps):
        if cell.key not in hashes:
            hashes[cell.key] = config_hash(exp.params(cell))
        out[(cell.key, rep, seed, hashes[cell.key], exp.platform_of(cell))] = (cell, rep, seed)
    return out


def current_rows(exp: Experiment, rows: list[dict]) -> tuple[list[dict], int]:
    """Return the rows that belong to the definition as it is now, and how many do not (stale)."""
    keys = run_keys(exp, None)
    reps = max([int(r["rep"]) for r in rows] + [exp.repetitions - 1]) + 1
    keys.update(run_keys(exp, reps))
    keep = [r for r in rows if row_key(r) in keys]
    return keep, len(rows) - len(keep)


def pending_runs(exp: Experiment, table: ResultsTable, reps: int | None = None):
    """(cell, rep, seed, overrides, platform) of every run not yet in the table.

    A row counts as done only with the same cell, repetition, seed, config hash and
    platform: after a definition changes, its stale rows are redone (and ignored by reports).
    """
    done = table.done_keys()
    return [(cell, rep, seed, cell.overrides, exp.platform_of(cell))
            for key, (cell, rep, seed) in run_keys(exp, reps).items() if key not in done]


def _row(exp, cell, rep, fields):
    plugins = {"plugins": exp.plugins_text()} if exp.plugins else {}
    return {"experiment": exp.name, "cell": cell.key, "rep": rep, **cell.levels, **fields, **plugins}


def default_workers(where: str) -> int:
    """Local worker processes by default: one per core (a ROS run's swarm keeps one core busy)."""
    return os.cpu_count() or 1


def running_sim_time(path) -> float | None:
    """Return the simulated time (s) a ROS run's progress file says, None before its first step.

    The file of ``repatt-swarm --progress-file`` (replaced whole); None too while it is not there.
    """
    try:
        status = json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None
    return float(status["sim_time"]) if status.get("started") else None


def _run_local(todo, workers, where, time_limit, record, running=None):
    """Run ``todo`` (all on platform ``where``) in ``workers`` spawned processes; ``record`` each row.

    Each worker dies with the sweep (:func:`_worker_init`).  ``running(sim_times)``: with ROS
    runs, called every :data:`PROGRESS_POLL_S` s of wall time with the simulated time (s)
    of each run in progress, read from its swarm's progress file (in a temporary folder).
    """
    init = partial(_worker_init, where)
    watch = running is not None and where == "ros"
    spawn = get_context("spawn")
    with tempfile.TemporaryDirectory(prefix="repatt-sweep-") as tmp, \
            ProcessPoolExecutor(max_workers=workers, mp_context=spawn, initializer=init) as pool:
        futs, files = {}, {}
        for k, (cell, rep, seed, ov, _) in enumerate(todo):
            status = str(Path(tmp) / f"run_{k}.json") if watch else None
            fut = pool.submit(run_on, where, ov, seed, time_limit, status)
            futs[fut], files[fut] = (k, cell, rep), status
        try:
            pending = set(futs)
            while pending:
                done, pending = wait(pending, timeout=PROGRESS_POLL_S if watch else None,
                                     return_when=FIRST_COMPLETED)
                for fut in sorted(done, key=lambda f: futs[f][0]):
                    _, cell, rep = futs[fut]
                    record(cell, rep, fut.result())
                if watch:
                    times = [running_sim_time(files[f]) for f in sorted(pending, key=lambda f: futs[f][0])]
                    running([t for t in times if t is not None])
        except BaseException:
            for f in futs:
                f.cancel()
            raise


def worker_commits(client) -> dict:
    """{worker address: git_state() of the tree its sim_world is imported from} of a Dask cluster."""
    return client.run(git_state)


def check_workers(client, expected: dict) -> None:
    """Raise ValueError naming each Dask worker whose code is at another commit than ``expected``.

    ``expected``: the client's :func:`git_state`.  A worker without git ("unknown") is
    refused too when the client knows its commit: its rows could not be traced.
    """
    bad = {w: s["commit"] for w, s in worker_commits(client).items()
           if s["commit"] != expected["commit"]}
    if bad:
        where = ", ".join(f"{w} at {c[:12]}" for w, c in sorted(bad.items()))
        raise ValueError(f"Dask workers run other code than this client ({expected['commit'][:12]}): "
                         f"{where}; start them from the same commit")


def connect_dask(address: str, timeout: float = DASK_CONNECT_TIMEOUT):
    """Return a Dask client of the scheduler at ``address``; OSError naming it after ``timeout`` s.

    Nothing listening, a host that does not answer and a name that does not resolve are
    the same one-line error (distributed's own waits 30 s and names no remedy).
    """
    from distributed import Client  # lazy: optional dependency (dask distributed)
    try:
        return Client(address, timeout=timeout)
    except (OSError, TimeoutError):
        raise OSError(f"no Dask scheduler answered at {address} within {timeout:g} s; is it running? "
                      "(--dask-timeout S waits longer)") from None


def _run_dask(todo, client, time_limit, record, state):
    from distributed import as_completed as dask_completed  # lazy: optional dependency (dask distributed)
    check_workers(client, state)
    futs = {client.submit(run_on, where, ov, seed, time_limit, pure=False): (cell, rep)
            for cell, rep, seed, ov, where in todo}
    for fut in dask_completed(list(futs)):
        cell, rep = futs[fut]
        record(cell, rep, fut.result())


def run_experiment(exp: Experiment, out_dir: Path, reps: int | None = None, workers: int | None = None,
                   dask_address: str | None = None, progress: bool = True, client=None,
                   time_limit: float | None = None, command: str | None = None,
                   dask_timeout: float | None = None) -> dict:
    """Run every pending run of ``exp``; returns a summary dict.

    ``workers``: local processes (default :func:`default_workers`); ``dask_address`` or
    ``client``: a Dask cluster instead (``dask_timeout``: s the scheduler at ``dask_address``
    has to answer, default :data:`DASK_CONNECT_TIMEOUT`: :func:`connect_dask`);
    ``time_limit``: wall seconds a ROS run may take (default
    :func:`repatt_ros.tools.experiments.platforms.ros_time_limit`); ``command``: the command line
    recorded in the session (default ``repatt-experiments`` and ``sys.argv``).
    The session records the commit and tree state taken at its start, as its rows do.
    """
    out_dir = Path(out_dir)
    table = ResultsTable(out_dir / "results.csv", columns_for(exp), optional=OPTIONAL_COLUMNS)
    state = git_state()
    todo = pending_runs(exp, table, reps)
    total = len(todo) + len(table.rows)
    t0 = time.perf_counter()
    own_client = None
    if todo and dask_address and client is None:    # before the session: a failed connection runs nothing
        client = own_client = connect_dask(dask_address, dask_timeout or DASK_CONNECT_TIMEOUT)
    bar = None
    if progress and todo:
        bar = tqdm(total=len(todo), unit="run", desc=exp.name, file=sys.stderr, smoothing=0.05)
    finished = 0
    censored = 0
    kill_after = int(os.environ.get(KILL_AFTER_ROWS_ENV, "0") or 0)
    platforms = sorted({t[4] for t in todo})
    sim_times: list[float] = []          # of the ROS runs in progress (their progress files)
    bands = exp.band_columns()           # metric bands (experiment 5): time per band, no T90
    band_sums = dict.fromkeys(bands, 0.0)

    def postfix(refresh=True):
        parts = [outcome(2)] if finished else []
        if sim_times:
            parts.append("running: sim " + ", ".join(f"{t:.1f}" for t in sim_times) + " s")
        bar.set_postfix_str("; ".join(parts), refresh=refresh)

    def record(cell, rep, fields):
        nonlocal finished, censored
        table.append({**_row(exp, cell, rep, fields), **state})
        finished += 1
        if kill_after and finished >= kill_after:
            os.kill(os.getpid(), signal.SIGKILL)
        censored += bool(fields["censored"])
        for c in bands:
            band_sums[c] += float(fields[c])
        if bar is not None:
            sim_times.clear()                    # until the next look: which run ended is not known
            postfix(refresh=False)
            bar.update(1)

    def outcome(digits: int = 3) -> str:
        """Return the runs done now in words: censored, or (metric bands) the mean time per band."""
        if not bands:
            return f"{censored} censored"
        means = [band_sums[c] / finished for c in bands] if finished else []
        return ("mean time per distance band " + band_text(exp.band_edges(), means, digits)
                if means else "no band fractions now")

    def running(times):
        sim_times[:] = times
        if bar is not None:
            postfix()

    try:
        if not todo:
            pass
        elif client is not None:
            _run_dask(todo, client, time_limit, record, state)
        else:
            for where in platforms:             # the engine's (fast) runs first
                _run_local([t for t in todo if t[4] == where], workers or default_workers(where), where,
                           time_limit, record, running if bar is not None else None)
            workers = workers or (default_workers(platforms[0]) if platforms else None)
    finally:
        if bar is not None:
            bar.close()
        if own_client is not None:
            own_client.close()
        wall = time.perf_counter() - t0
        _update_meta(out_dir, exp, wall, finished, workers, dask_address, platforms, state, command)
    return {"experiment": exp.name, "runs_total": total, "runs_done_now": finished,
            "runs_skipped": total - len(todo), "censored_now": censored, "outcome": outcome(),
            "band_fractions_now": ({c: band_sums[c] / finished for c in bands} if bands and finished
                                   else None),
            "repaired_partial_row": bool(table.repaired), "wall_time": wall,
            "platforms": platforms, "results": str(table.path)}


def append_session(out_dir, session: dict, **fields) -> dict:
    """Add one session to ``out_dir/run_meta.json``; return the metadata written.

    The session gets its date, cores, machine, python, and the commit and tree_clean of
    :func:`git_state` (unless ``session`` gives them); ``fields`` and
    ``wall_time_total_s`` are set at the top level.
    """
    path = Path(out_dir) / "run_meta.json"
    meta = json.loads(path.read_text()) if path.exists() else {"sessions": []}
    meta["sessions"].append({
        "date": time.strftime("%Y-%m-%d %H:%M:%S"), "cores": os.cpu_count(),
        "machine": platform.machine(), "python": platform.python_version(),
        **({} if "commit" in session else git_state()), **session})
    meta.update(fields)
    meta["wall_time_total_s"] = round(sum(s.get("wall_time_s", 0.0) for s in meta["sessions"]), 2)
    path.write_text(json.dumps(meta, indent=1) + "\n")
    return meta


def _update_meta(out_dir, exp, wall, finished, workers, dask_address, platforms=(), state=None,
                 command=None):
    if command is None:
        command = " ".join(["repatt-experiments"] + sys.argv[1:]) if sys.argv else ""
    append_session(out_dir, {
        "wall_time_s": round(wall, 2), "runs": finished, "workers": workers, "dask": dask_address,
        "platforms": list(platforms), "command": command, **(state or {})},
        experiment=exp.name, base_seed=exp.base_seed)
