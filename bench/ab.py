#!/usr/bin/env python3
"""A/B bench of the fast engine: revisions side by side, interleaved, in one invocation.

    python bench/ab.py 160edcd HEAD WORKTREE              # readable table
    python bench/ab.py 160edcd HEAD --json                # one JSON document on stdout
    python bench/ab.py HEAD WORKTREE --cases rep_att_ideal --rounds 9

This machine's speed moves by up to 2x between runs, so a speed claim is a ratio of
revisions measured here, interleaved, never two figures taken at different times.

Each revision (a commit, or ``WORKTREE``: the tracked and untracked-but-not-ignored
files of the working tree) is exported into a tree of its own (``git archive``) and
run through that tree's own command line, ``python -c <boot> ARGS`` with the tree as
working directory and first on ``PYTHONPATH`` (the boot runs ``sim_world.cli`` as
``__main__`` and reports on stderr the file of every ``repatt_ros`` / ``sim_world``
module it imported: a child that imported anything outside its tree is an error).  Each
tree gets a numba cache of its own (``REPATT_NUMBA_CACHE``), ``REPATT_CONFIG_DIR`` is
removed, ``NUMBA_NUM_THREADS=1``, and every child is pinned to one CPU (the last one
this process may use).

Order: first the cold start (empty cache, the first ``repatt-sim --json`` of the tree, the
process's whole wall time, or CPU time with ``--clock cpu``) ``--cold-rounds`` times,
revisions alternating; then one warm-up run of every case per revision (compiles or loads
the case's kernels); then ``--rounds`` rounds, in each of which every case runs each of
``--seeds`` seeds on every revision in turn, the order rotated by one each round and each
seed (A B C, B C A, C A B, ...; the same seeds for every revision): a revision run in the
same slot every time read 4-6 % slower than its own copy in the first slot, so no revision
keeps a slot. A case's sample of one round is its real-time factor over the round's seeds:
total simulated seconds / total engine wall seconds (``wall_time`` of ``repatt-sim --json``:
the stepping only, not the process start).

Cases (``--cases``): the three of ``bench/engine.py`` on the paper scenario (two
clusters, 36 robots, 200 targets, 50 m, to T90): ``random_walk``, ``rep_att_ideal``,
``rep_att_noisy_q40``; ``scale_1000`` (Rep-Att ideal, 1,000 robots at the paper's density,
``world.start_mode: uniform``, 20 simulated seconds; only for revisions whose ``config/params.yaml``
has that start mode; ``scale_1000_noisy``: the same with noisy sound, Q 40: the receiver grid's
sound sums); ``cold_start`` (seconds, lower is better); ``tiny`` (8 robots, 30 s: for the tests).

Cases of the other paths a user waits on (``--cases reader``, ``--cases ros``, or by name),
each run once per round and revision (no seeds), the order rotated the same way:

* the log reader, on one log (``--log FILE``, or recorded once per invocation by the first
  revision's tree: ``repatt-swarm`` of the paper scenario, 36 robots, for ``--log-seconds``
  s of sim time, ``--record``; ``--log-by last``: by the last revision), read by every tree
  through its own modules: ``replay_summary`` (``repatt-replay summary LOG --json``),
  ``replay_check`` (``check LOG --robot 0 --json``; exit 1, a divergence, counts as a run:
  an old controller may decide differently on a new log), ``replay_render`` (``render LOG
  --out DIR --every 1e9``: one frame) and ``mcap_topic`` (``read_messages(LOG,
  ["/robot_0/odom"], decode=False)`` counted, the MCAP reading of one topic); seconds of the
  process (wall, or with ``--clock cpu`` its user + system CPU time), lower is better;
* the ROS stack (bench/ros_swarm.py's :data:`AB_SWARMS`, lockstep, composed in one process,
  seed 1): ``ros_36`` (36 robots, 50 m, 200 targets, ``--ros-sim-time`` s, default 60),
  ``ros_36_record`` (the same, every topic recorded) and ``ros_100`` (100 robots, 100 m, 556
  targets, ``--scale-sim-time`` s, default 20); the real-time factor (wall: the run's
  ``real_time_factor``, after start-up; ``--clock cpu``: simulated s / the process's CPU s,
  start-up included); one warm-up swarm of 4 robots per revision first; not pinned (DDS
  and the executor run threads); every child gets ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``
  and ``ROS_DOMAIN_ID`` ``--domain-id`` (default: the environment's, else 53).

Each tree runs the module it has: the first of :data:`MODULES` whose file it holds
(``repatt_ros/tools/replay/cli.py``, else the older ``repatt_ros/tools/replay_cli.py``;
``repatt_ros/tools/mcap/log.py``, else ``repatt_ros/tools/mcap_log.py``); a tree with none
is ``skipped`` for the case, the reason naming the paths it lacks.

Printed per case: each revision's median, min and max over the rounds and its ratio to
the first revision's median (the first that has the case: its ``baseline``; ``ratio``: > 1
is faster for a real-time factor; for ``cold_start`` the ratio is first / this, so > 1 is
faster too), and the CPU model.
``--clock cpu``: the engine's timer reads the child's CPU time, the cold start the process's
user + system CPU time (for a machine shared with other work), instead of the wall clock.
``--json`` keys: ``cpu``, ``cores``, ``pinned_cpu``, ``python``, ``clock``, ``rounds``, ``seeds``,
``log`` (``path``, ``bytes``, ``recorded_by``: a revision's name, or None for ``--log``; absent
without a reader case), ``ros`` (``domain_id``, ``sim_time``, ``scale_sim_time``),
``revisions`` (``name``, ``commit``, ``tree``), ``cases`` (per case: ``unit``,
``higher_is_better``, ``args``, ``baseline``, ``per_revision`` (per name: ``median``, ``min``, ``max``,
``samples``, ``ratio``, or ``skipped`` with the reason), and ``modules_run`` (per revision: the
module it ran) for the reader and ROS cases), ``modules`` (per revision: the file of each
imported project module, relative to its tree), ``wall_seconds``.
Exit status 2 with one line on stderr for a bad revision or argument.
"""
from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import platform
import re
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

WORKTREE = "WORKTREE"
PAPER = ["--distribution", "two_clusters", "--robots", "36", "--targets", "200", "--world-size", "50"]
SCALE = ["--distribution", "uniform", "--robots", "1000", "--targets", "5556", "--world-size", "263.5231",
         "--variant", "rep_att", "--time-cap", "20", "--set", "world.start_mode=uniform"]
#: case -> (command-line arguments, unit); every case but cold_start takes a --seed per run
CASES = {
    "random_walk": (PAPER + ["--variant", "random_walk"], "rtf"),
    "rep_att_ideal": (PAPER + ["--variant", "rep_att", "--comm", "ideal"], "rtf"),
    "rep_att_noisy_q40": (PAPER + ["--variant", "rep_att", "--comm", "noisy_sound", "--queue", "40"], "rtf"),
    "scale_1000": (SCALE + ["--comm", "ideal"], "rtf"),
    "scale_1000_noisy": (SCALE + ["--comm", "noisy_sound", "--queue", "40"], "rtf"),
    "cold_start": ([], "s"),
    "tiny": (["--distribution", "uniform", "--robots", "8", "--targets", "20", "--world-size", "20",
              "--variant", "random_walk", "--time-cap", "30"], "rtf"),
}
DEFAULT_CASES = ("random_walk", "rep_att_ideal", "rep_att_noisy_q40", "scale_1000", "cold_start")
sys.path.insert(0, str(Path(__file__).resolve().parent))
import ros_swarm  # noqa: E402 - bench/ros_swarm.py beside this file: the swarms of the ros_* cases

#: the log reader's cases: (kind of module, arguments; {log} and {out} filled in per run)
READER = {
    "replay_summary": ("replay", ["summary", "{log}", "--json"]),
    "replay_check": ("replay", ["check", "{log}", "--robot", "0", "--json"]),
    "replay_render": ("replay", ["render", "{log}", "--out", "{out}", "--every", "1e9"]),
    "mcap_topic": ("mcap", ["{log}", "/robot_0/odom"]),
}
ROS = tuple(ros_swarm.AB_SWARMS)
CASES.update({c: (args, "s") for c, (_, args) in READER.items()})
CASES.update({c: ([f"{k}={v}" for k, v in kw.items()], "rtf") for c, kw in ros_swarm.AB_SWARMS.items()})
#: names for several cases at once (``--cases reader``)
GROUPS = {"engine": DEFAULT_CASES, "reader": tuple(READER), "ros": ROS}
#: kind of module -> (path in a tree, module) in the order tried: each tree runs the first it has
MODULES = {
    "replay": (("repatt_ros/tools/replay/cli.py", "repatt_ros.tools.replay.cli"),
               ("repatt_ros/tools/replay_cli.py", "repatt_ros.tools.replay_cli")),
    "mcap": (("repatt_ros/tools/mcap/log.py", "repatt_ros.tools.mcap.log"),
             ("repatt_ros/tools/mcap_log.py", "repatt_ros.tools.mcap_log")),
    "swarm": (("repatt_ros/tools/swarm/__main__.py", "repatt_ros.tools.swarm"),
              ("repatt_ros/tools/swarm.py", "repatt_ros.tools.swarm")),
}
#: the mcap_topic case: the tree's read_messages over one topic, the messages counted
TOPIC_CODE = """
import importlib, sys
read_messages = importlib.import_module(MODULE).read_messages
print(sum(1 for _ in read_messages(sys.argv[1], topics=[sys.argv[2]], decode=False)))
"""
#: case -> (a pattern of a line of the tree's config/params.yaml it needs, what it says)
NEEDS = dict.fromkeys(("scale_1000", "scale_1000_noisy"),
                      (r"^\s*start_mode:.*\buniform\b", "world.start_mode: uniform"))

# Runs sim_world.cli of the working directory as __main__; afterwards (also on an exit) writes
# the files of the project's imported modules to stderr.
BOOT = """
import importlib.util, json, os, runpy, sys, time
cli = importlib.util.find_spec("sim_world.cli").origin   # the file runpy runs as __main__
if os.environ.get("REPATT_AB_CLOCK") == "cpu":
    time.perf_counter = time.process_time   # the engine's timer reads this process's CPU time
sys.argv = ["repatt-sim"] + sys.argv[1:]
try:
    runpy.run_module("sim_world.cli", run_name="__main__", alter_sys=True)
finally:
    mods = {k: getattr(m, "__file__", None) for k, m in list(sys.modules.items())
            if k.split(".")[0] in ("repatt_ros", "sim_world")}
    mods["sim_world.cli"] = cli
    sys.stderr.write("\\nAB_MODULES " + json.dumps(mods) + "\\n")
"""

# Runs module REPATT_AB_MODULE of the working directory as __main__ (or the code REPATT_AB_CODE,
# MODULE bound to that name); afterwards writes the files of the project's imported modules to stderr.
BOOT_ANY = """
import importlib.util, json, os, runpy, sys
mod, code = os.environ["REPATT_AB_MODULE"], os.environ.get("REPATT_AB_CODE")
spec = importlib.util.find_spec(mod)              # the file runpy runs as __main__ (a package's __main__)
if spec.submodule_search_locations is not None:
    spec = importlib.util.find_spec(mod + ".__main__")
sys.argv = [mod] + sys.argv[1:]
try:
    if code:
        exec(compile(code, "<ab>", "exec"), {"__name__": "__main__", "MODULE": mod})
    else:
        runpy.run_module(mod, run_name="__main__", alter_sys=True)
finally:
    mods = {k: getattr(m, "__file__", None) for k, m in list(sys.modules.items())
            if k.split(".")[0] in ("repatt_ros", "sim_world")}
    mods[spec.name] = spec.origin
    sys.stderr.write("\\nAB_MODULES " + json.dumps(mods) + "\\n")
"""


class ABError(RuntimeError):
    """A revision cannot be exported or a child misbehaved: reported in one line."""


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _git(repo: Path, *args, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(["git", "-C", str(repo), *args], capture_output=True, check=False, **kw)


def export(repo: Path, rev: str, dest: Path) -> str:
    """Write revision ``rev`` of ``repo`` (or the working tree) into ``dest``; return its commit."""
    dest.mkdir(parents=True)
    if rev == WORKTREE:
        head = _git(repo, "rev-parse", "HEAD", text=True).stdout.strip()
        names = _git(repo, "ls-files", "-z", "--cached", "--others", "--exclude-standard").stdout
        for name in filter(None, names.decode().split("\0")):
            src = repo / name
            if src.is_file():
                (dest / name).parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(src, dest / name)
        dirty = _git(repo, "status", "--porcelain", text=True).stdout.strip()
        return head + ("+dirty" if dirty else "")
    proc = _git(repo, "rev-parse", "--verify", "--quiet", rev + "^{commit}", text=True)
    if proc.returncode != 0:
        raise ABError(f"{rev!r} is not a revision of {repo}")
    commit = proc.stdout.strip()
    archive = _git(repo, "archive", "--format=tar", commit)
    if archive.returncode != 0:
        raise ABError(f"git archive {rev} failed: {archive.stderr.decode().strip()}")
    subprocess.run(["tar", "-x", "-C", str(dest)], input=archive.stdout, check=True)
    return commit


class Revision:
    """One exported revision: its tree, its own numba cache, and the runs of its CLI."""

    def __init__(self, name: str, commit: str, tree: Path, cache: Path, cpu, no_jit: bool,
                 clock: str = "wall"):
        self.name, self.commit, self.tree, self.cache = name, commit, tree, cache
        self.cpu, self.no_jit, self.clock = cpu, no_jit, clock
        self.modules: dict = {}

    def has(self, case: str) -> bool:
        return self.missing(case) is None

    def missing(self, case: str) -> str | None:
        """Return why this tree cannot run ``case`` (None: it can)."""
        kind = READER[case][0] if case in READER else "swarm" if case in ROS else None
        if kind is not None:
            return self.missing_kind(kind) if self.module(kind) is None else None
        need = NEEDS.get(case)
        if need is None:
            return None
        cfg = self.tree / "config" / "params.yaml"
        if cfg.exists() and re.search(need[0], cfg.read_text(), re.MULTILINE) is not None:
            return None
        return f"the revision has no {need[1]}"

    def module(self, kind: str) -> str | None:
        """Return the module of ``kind`` (:data:`MODULES`) this tree has, or None."""
        return next((mod for path, mod in MODULES[kind] if (self.tree / path).is_file()), None)

    def run_any(self, kind: str, args: list, pin: bool = True, code: str | None = None,
                ok=(0,), domain: int = 53) -> tuple:
        """Run the tree's module of ``kind`` with ``args``; return (stdout, wall s, CPU s).

        CPU s: the child's user + system time (and that of the processes it waited for).
        ``code``: run this instead, with ``MODULE`` the module's name.  ``ok``: the exit
        statuses taken as a run.
        """
        mod = self.module(kind)
        if mod is None:
            raise ABError(f"{self.name}: {self.missing_kind(kind)}")
        env = self.env()
        env.update(REPATT_AB_MODULE=mod, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                   ROS_DOMAIN_ID=str(domain))
        env.pop("REPATT_AB_CODE", None)
        if code is not None:
            env["REPATT_AB_CODE"] = code
        cpu = self.cpu if pin else None

        def pin_it():
            if cpu is not None:
                os.sched_setaffinity(0, {cpu})

        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, "-c", BOOT_ANY, *map(str, args)], cwd=self.tree, env=env,
                              capture_output=True, text=True, preexec_fn=pin_it)
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        used = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        mods = None
        for line in proc.stderr.splitlines():
            if line.startswith("AB_MODULES "):
                mods = json.loads(line[len("AB_MODULES "):])
        if proc.returncode not in ok or mods is None:
            tail = [ln for ln in proc.stderr.strip().splitlines() if not ln.startswith("AB_MODULES ")][-3:]
            raise ABError(f"{self.name}: python -m {mod} {' '.join(map(str, args))} exited "
                          f"{proc.returncode}: " + " | ".join(tail))
        self._check_modules(mods)
        return proc.stdout, wall, used

    def missing_kind(self, kind: str) -> str:
        return "the revision has no " + " nor ".join(p for p, _ in MODULES[kind])

    def env(self) -> dict:
        env = dict(os.environ)
        env.pop("REPATT_CONFIG_DIR", None)
        env["REPATT_NUMBA_CACHE"] = str(self.cache)
        env["NUMBA_NUM_THREADS"] = "1"
        env["PYTHONPATH"] = str(self.tree)
        env["MPLBACKEND"] = "Agg"
        env["REPATT_AB_CLOCK"] = self.clock
        if self.no_jit:
            env["REPATT_NO_JIT"] = "1"
        else:
            env.pop("REPATT_NO_JIT", None)
        return env

    def run(self, args: list) -> tuple:
        """Run the tree's ``repatt-sim ARGS --json``; return (result dict, process seconds).

        Process seconds: its wall time, or with ``--clock cpu`` its user + system CPU time.
        """
        cpu = self.cpu

        def pin():
            if cpu is not None:
                os.sched_setaffinity(0, {cpu})

        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, "-c", BOOT, *args, "--json"], cwd=self.tree,
                              env=self.env(), capture_output=True, text=True, preexec_fn=pin)
        wall = time.perf_counter() - t0
        if self.clock == "cpu":
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            wall = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        mods = None
        for line in proc.stderr.splitlines():
            if line.startswith("AB_MODULES "):
                mods = json.loads(line[len("AB_MODULES "):])
        if proc.returncode != 0 or mods is None:
            tail = proc.stderr.strip().splitlines()[-3:]
            raise ABError(f"{self.name}: repatt-sim {' '.join(args)} exited {proc.returncode}: "
                          + " | ".join(tail))
        self._check_modules(mods)
        try:
            return json.loads(proc.stdout), wall
        except json.JSONDecodeError:
            raise ABError(f"{self.name}: repatt-sim --json printed no single JSON document: "
                          f"{proc.stdout[:200]!r}") from None

    def _check_modules(self, mods: dict) -> None:
        root = self.tree.resolve()
        for name, path in mods.items():
            if path is None:
                continue
            p = Path(path).resolve()
            if root not in p.parents:
                raise ABError(f"{self.name}: module {name} came from {p}, outside its tree {root}")
            self.modules[name] = p.relative_to(root).as_posix()

    def clear_cache(self) -> None:
        shutil.rmtree(self.cache, ignore_errors=True)
        for pyc in self.tree.rglob("__pycache__"):
            shutil.rmtree(pyc, ignore_errors=True)


def _say(quiet: bool, text: str) -> None:
    if not quiet:
        print(text, file=sys.stderr, flush=True)


def rotated(items: list, k: int) -> list:
    """Return ``items`` rotated left by ``k`` (k = 1: B C A): the order of the k-th turn."""
    k %= max(len(items), 1)
    return items[k:] + items[:k]


def measure(revs: list, cases: list, rounds: int, seeds: list, cold_rounds: int, quiet: bool,
            ctx: dict | None = None) -> dict:
    """Return the samples per case and revision name (the module docstring gives the order).

    ``ctx``: what the reader and ROS cases need: ``log`` (a path; None: record one into
    ``work`` by ``log_by``), ``log_seconds``, ``work`` (a folder for their files), ``domain``,
    ``ros_sim_time``, ``scale_sim_time``, ``clock``; ``log`` and ``recorded_by`` are set here.
    """
    ctx = {} if ctx is None else ctx
    samples = {c: {r.name: [] for r in revs if r.has(c)} for c in cases}
    if "cold_start" in cases:
        for k in range(cold_rounds):
            for r in revs:
                r.clear_cache()
                _, wall = r.run(["--seed", "1"])
                samples["cold_start"][r.name].append(wall)
                _say(quiet, f"  cold start {k + 1}/{cold_rounds} {r.name}: {wall:.1f} s")
    engine = [c for c in cases if c != "cold_start" and c not in READER and c not in ROS]
    other = [c for c in cases if c in READER or c in ROS]
    if any(c in READER for c in cases):
        _reader_log(revs, ctx, quiet)
    for c in engine:
        for r in revs:
            if r.has(c):
                r.run(CASES[c][0] + ["--seed", "0"])     # warm-up: compile or load this case's kernels
        _say(quiet, f"  warmed {c}")
    if any(c in ROS for c in cases):
        for r in revs:                                   # warm-up: the numba cache of the ROS stack
            if r.has(ROS[0]):
                r.run_any("swarm", ros_swarm.swarm_args(4, 1.0, world_size=10.0, targets=8), pin=False,
                          domain=ctx.get("domain", 53))
        _say(quiet, "  warmed the ROS stack")
    for c in other:
        if c in READER:
            for r in revs:
                if r.has(c):
                    _other_sample(r, c, ctx)             # warm-up: the page cache, the trees' .pyc
            _say(quiet, f"  warmed {c}")
    turn = 0
    for k in range(rounds):
        for c in engine:
            sim = {r.name: 0.0 for r in revs}
            wall = {r.name: 0.0 for r in revs}
            for seed in seeds:
                for r in rotated(revs, turn):
                    if not r.has(c):
                        continue
                    res, _ = r.run(CASES[c][0] + ["--seed", str(seed)])
                    sim[r.name] += res["sim_time"]
                    wall[r.name] += res["wall_time"]
                turn += 1
            for name in samples[c]:
                samples[c][name].append(sim[name] / wall[name])
            line = ", ".join(f"{n} {v[-1]:,.0f}x" for n, v in samples[c].items())
            _say(quiet, f"  round {k + 1}/{rounds} {c}: {line}")
        for c in other:
            for r in rotated(revs, turn):
                if r.has(c):
                    samples[c][r.name].append(_other_sample(r, c, ctx))
            turn += 1
            unit = " s" if CASES[c][1] == "s" else "x"
            line = ", ".join(f"{n} {v[-1]:.2f}{unit}" for n, v in samples[c].items())
            _say(quiet, f"  round {k + 1}/{rounds} {c}: {line}")
    return samples


def _reader_log(revs: list, ctx: dict, quiet: bool) -> None:
    """Set ``ctx["log"]``: the log the reader cases read (given, or recorded once now by one revision)."""
    if ctx.get("log"):
        ctx["recorded_by"] = None
        if not Path(ctx["log"]).is_file():
            raise ABError(f"--log {ctx['log']}: no such file")
        return
    by = revs[-1] if ctx.get("log_by") == "last" else revs[0]
    path = Path(ctx["work"]) / "reader_log" / "run.mcap"
    path.parent.mkdir(parents=True, exist_ok=True)
    _say(quiet, f"  recording the reader cases' log with {by.name}: 36 robots, "
                f"{ctx.get('log_seconds', 60.0):g} s of sim time")
    by.run_any("swarm", ["--distribution", "two_clusters"]
               + ros_swarm.swarm_args(36, ctx.get("log_seconds", 60.0), record=path),
               pin=False, domain=ctx.get("domain", 53))
    ctx["log"], ctx["recorded_by"] = str(path), by.name
    _say(quiet, f"  recorded {path} ({path.stat().st_size / 1e6:.1f} MB)")


def _other_sample(r: "Revision", case: str, ctx: dict) -> float:
    """Run one reader or ROS case on revision ``r``; its sample (s, or a real-time factor)."""
    cpu_clock = ctx.get("clock") == "cpu"
    r.modules_run = getattr(r, "modules_run", {})
    domain = ctx.get("domain", 53)
    if case in READER:
        kind, template = READER[case]
        out = Path(tempfile.mkdtemp(prefix=f"{case}-", dir=ctx["work"]))
        try:
            args = [a.format(log=ctx["log"], out=out / "frames") for a in template]
            _, wall, cpu = r.run_any(kind, args, code=TOPIC_CODE if case == "mcap_topic" else None,
                                     ok=(0, 1) if case == "replay_check" else (0,), domain=domain)
        finally:
            shutil.rmtree(out, ignore_errors=True)
        r.modules_run[case] = r.module(kind)
        return cpu if cpu_clock else wall
    kw = dict(ros_swarm.AB_SWARMS[case])
    sim_time = ctx.get("scale_sim_time", 20.0) if kw["robots"] > 36 else ctx.get("ros_sim_time", 60.0)
    out = Path(tempfile.mkdtemp(prefix=f"{case}-", dir=ctx["work"]))
    try:
        kw["record"] = out / "run.mcap" if kw.get("record") else None
        stdout, _, cpu = r.run_any("swarm", ros_swarm.swarm_args(sim_time=sim_time, **kw), pin=False,
                                   domain=domain)
    finally:
        shutil.rmtree(out, ignore_errors=True)
    r.modules_run[case] = r.module("swarm")
    at = 0 if stdout.startswith("{") else stdout.find("\n{") + 1   # (an old rclpy printed a line first)
    try:
        res = json.loads(stdout[at:])
    except json.JSONDecodeError:
        raise ABError(f"{r.name}: repatt-swarm --json printed no single JSON document: "
                      f"{stdout[:200]!r}") from None
    return res["sim_time"] / cpu if cpu_clock else res["real_time_factor"]


def summarise(revs: list, cases: list, samples: dict) -> dict:
    out = {}
    first = revs[0].name
    for c in cases:
        args, unit = CASES[c]
        higher = unit == "rtf"
        per = {}
        have = [r.name for r in revs if samples[c].get(r.name)]
        base_name = have[0] if have else first   # the first revision that has the case
        base = statistics.median(samples[c][base_name]) if have else None
        for r in revs:
            vals = samples[c].get(r.name)
            if vals is None:
                per[r.name] = {"skipped": r.missing(c)}
                continue
            if not vals:
                per[r.name] = {"skipped": "no rounds"}
                continue
            med = statistics.median(vals)
            ratio = None
            if base:
                ratio = med / base if higher else base / med
            per[r.name] = {"median": med, "min": min(vals), "max": max(vals), "samples": vals,
                           "ratio": ratio}
            if c in READER or c in ROS:
                per[r.name]["module"] = getattr(r, "modules_run", {}).get(c)
        out[c] = {"unit": unit, "higher_is_better": higher, "args": args, "baseline": base_name,
                  "per_revision": per}
    return out


def table(result: dict) -> str:
    lines = [f"A/B of {len(result['revisions'])} revisions on {result['cpu']} "
             f"({result['cores']} cores, children pinned to cpu {result['pinned_cpu']}), "
             f"{result['rounds']} rounds, seeds {result['seeds']}, {result['clock']} clock",
             "ratio: this revision's median against the first's that has the case (> 1: faster)"]
    if any(c in ROS for c in result["cases"]):
        lines.append("the ROS cases' children are not pinned (DDS and the executor run threads)")
    if result.get("log"):
        log = result["log"]
        by = f"recorded by {log['recorded_by']}" if log["recorded_by"] else "given with --log"
        lines.append(f"reader cases' log: {log['path']} ({log['bytes'] / 1e6:.1f} MB, {by})")
    lines += [
             f"{'case':<18} {'revision':<16} {'median':>10} {'min':>10} {'max':>10} {'ratio':>7}"]
    for c, row in result["cases"].items():
        unit = "x" if row["unit"] == "rtf" else " s"
        for name, v in row["per_revision"].items():
            if "skipped" in v:
                lines.append(f"{c:<18} {name:<16} skipped: {v['skipped']}")
                continue
            ratio = "" if v["ratio"] is None else f"{v['ratio']:.3f}"
            fmt = (lambda x: f"{x:,.0f}{unit}" if x >= 100 else f"{x:.2f}{unit}") if unit == "x" \
                else (lambda x: f"{x:.2f}{unit}")
            lines.append(f"{c:<18} {name:<16} {fmt(v['median']):>10} {fmt(v['min']):>10} "
                         f"{fmt(v['max']):>10} {ratio:>7}" + (f"  {v['module']}" if v.get("module") else ""))
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("revisions", nargs="+", metavar="REV",
                    help=f"commits to compare, the first is the baseline; {WORKTREE}: the working tree")
    ap.add_argument("--cases", default=",".join(DEFAULT_CASES),
                    help=f"comma-separated, of {', '.join(CASES)}, or the groups {', '.join(GROUPS)} "
                         f"(default: {','.join(DEFAULT_CASES)})")
    ap.add_argument("--log", help="the MCAP log the reader cases read (default: record one, see --log-by)")
    ap.add_argument("--log-by", choices=("first", "last"), default="first",
                    help="which revision's tree records the reader cases' log (default: the first)")
    ap.add_argument("--log-seconds", type=float, default=60.0,
                    help="s of sim time of the recorded log (36 robots, the paper scenario; default 60)")
    ap.add_argument("--ros-sim-time", type=float, default=60.0,
                    help="s of sim time of ros_36 and ros_36_record (default 60)")
    ap.add_argument("--scale-sim-time", type=float, default=20.0,
                    help="s of sim time of ros_100 (default 20)")
    ap.add_argument("--domain-id", type=int,
                    help="ROS_DOMAIN_ID of every child (default: the environment's, else 53)")
    ap.add_argument("--rounds", type=int, default=5, help="interleaved rounds (default 5, at least 1)")
    ap.add_argument("--seeds", type=int, default=3, help="seeds 1..N per case and round (default 3)")
    ap.add_argument("--cold-rounds", type=int, default=3, help="cold starts per revision (default 3)")
    ap.add_argument("--repo", default=str(Path(__file__).resolve().parent.parent),
                    help="the git repository (default: this file's)")
    ap.add_argument("--keep", help="export the trees into this folder and keep them "
                                   "(default: a temporary one)")
    ap.add_argument("--clock", choices=("wall", "cpu"), default="wall",
                    help="what the engine's timer reads: the wall clock (default), or the child's CPU time "
                         "(time.process_time: steadier while other work shares the cores)")
    ap.add_argument("--no-jit", action="store_true",
                    help="children run without numba (REPATT_NO_JIT=1; tests)")
    ap.add_argument("--json", action="store_true", help="print one JSON document on stdout")
    return ap


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    cases = []
    for c in (c.strip() for c in args.cases.split(",")):
        for name in GROUPS.get(c, (c,) if c else ()):
            if name not in cases:
                cases.append(name)
    bad = [c for c in cases if c not in CASES]
    if bad or not cases or args.rounds < 1 or args.seeds < 1 or args.cold_rounds < 0:
        what = (f"unknown case(s) {', '.join(bad)}" if bad
                else "--rounds and --seeds need >= 1, --cold-rounds >= 0")
        print(f"ab.py: error: {what}", file=sys.stderr)
        return 2
    repo = Path(args.repo).resolve()
    cpu = None
    if hasattr(os, "sched_getaffinity"):
        cpu = max(os.sched_getaffinity(0))
    t0 = time.perf_counter()
    work = Path(args.keep).resolve() if args.keep else Path(tempfile.mkdtemp(prefix="repatt-ab-"))
    try:
        revs = []
        for k, rev in enumerate(args.revisions):
            name = rev if args.revisions.count(rev) == 1 else f"{rev}#{k}"
            tree = work / f"rev{k}" / "tree"
            commit = export(repo, rev, tree)
            revs.append(Revision(name, commit, tree, work / f"rev{k}" / "numba", cpu, args.no_jit,
                                 args.clock))
            _say(args.json, f"  exported {name} ({commit[:12]}) to {tree}")
        domain = args.domain_id if args.domain_id is not None else int(os.environ.get("ROS_DOMAIN_ID") or 53)
        ctx = {"log": args.log, "log_by": args.log_by, "log_seconds": args.log_seconds, "work": str(work),
               "domain": domain, "ros_sim_time": args.ros_sim_time,
               "scale_sim_time": args.scale_sim_time, "clock": args.clock}
        samples = measure(revs, cases, args.rounds, list(range(1, args.seeds + 1)), args.cold_rounds,
                          args.json, ctx)
        log = None
        if ctx.get("log") and any(c in READER for c in cases):
            log = {"path": ctx["log"], "bytes": Path(ctx["log"]).stat().st_size,
                   "recorded_by": ctx.get("recorded_by")}
    except (ABError, subprocess.CalledProcessError) as exc:
        print(f"ab.py: error: {exc}", file=sys.stderr)
        return 2
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)
    result = {
        "cpu": cpu_model(), "cores": os.cpu_count(), "pinned_cpu": cpu, "python": platform.python_version(),
        "clock": args.clock, "rounds": args.rounds, "seeds": list(range(1, args.seeds + 1)),
        "revisions": [{"name": r.name, "commit": r.commit, "tree": str(r.tree)} for r in revs],
        "cases": summarise(revs, cases, samples),
        **({"log": log} if log else {}),
        "ros": {"domain_id": domain, "sim_time": args.ros_sim_time, "scale_sim_time": args.scale_sim_time},
        "modules": {r.name: r.modules for r in revs},
        "wall_seconds": time.perf_counter() - t0,
    }
    if args.json:
        print(json.dumps(result))
    else:
        print(table(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
