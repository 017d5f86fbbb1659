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

Order: first the cold start (empty cache, the first ``repatt-sim --json`` of the tree,
the process's whole wall time) ``--cold-rounds`` times, revisions alternating; then one
warm-up run of every case per revision (compiles or loads the case's kernels); then
``--rounds`` rounds, in each of which every case runs each of ``--seeds`` seeds on every
revision in turn, the order rotated by one each round and each seed (A B C, B C A, C A B,
...; the same seeds for every revision): a revision run in the same slot every time read
4-6 % slower than its own copy in the first slot, so no revision keeps a slot.  A case's sample
of one round is its real-time factor over the round's seeds: total simulated seconds /
total engine wall seconds (``wall_time`` of ``repatt-sim --json``: the stepping only,
not the process start).

Cases (``--cases``): the three of ``bench/engine.py`` on the paper scenario (two
clusters, 36 robots, 200 targets, 50 m, to T90): ``random_walk``, ``rep_att_ideal``,
``rep_att_noisy_q40``; ``scale_1000`` (Rep-Att ideal, 1,000 robots at the paper's
density, ``world.start_mode: uniform``, 20 simulated seconds; only for revisions whose
``config/params.yaml`` has that start mode); ``cold_start`` (seconds, lower is
better); ``tiny`` (8 robots, 30 simulated seconds: for the tests).

Printed per case: each revision's median, min and max over the rounds and its ratio to
the first revision's median (the first that has the case: its ``baseline``; ``ratio``: > 1
is faster for a real-time factor; for ``cold_start`` the ratio is first / this, so > 1 is
faster too), and the CPU model.
``--clock cpu`` makes the engine's timer read the child's CPU time instead of the wall
clock (for a machine shared with other work; the cold start is always wall time).
``--json`` keys: ``cpu``, ``cores``, ``pinned_cpu``, ``python``, ``clock``, ``rounds``, ``seeds``,
``revisions`` (``name``, ``commit``, ``tree``), ``cases`` (per case: ``unit``,
``higher_is_better``, ``args``, ``baseline``, ``per_revision`` (per name: ``median``, ``min``, ``max``,
``samples``, ``ratio``, or ``skipped`` with the reason)), ``modules`` (per revision: the
file of each imported project module, relative to its tree), ``wall_seconds``.
Exit status 2 with one line on stderr for a bad revision or argument.
"""
from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import platform
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

WORKTREE = "WORKTREE"
PAPER = ["--distribution", "two_clusters", "--robots", "36", "--targets", "200",
         "--world-size", "50"]
#: case -> (command-line arguments, unit); every case but cold_start takes a --seed per run
CASES = {
    "random_walk": (PAPER + ["--variant", "random_walk"], "rtf"),
    "rep_att_ideal": (PAPER + ["--variant", "rep_att", "--comm", "ideal"], "rtf"),
    "rep_att_noisy_q40": (PAPER + ["--variant", "rep_att", "--comm", "noisy_sound", "--queue", "40"],
                          "rtf"),
    "scale_1000": (["--distribution", "uniform", "--robots", "1000", "--targets", "5556",
                    "--world-size", "263.5231", "--variant", "rep_att", "--comm", "ideal",
                    "--time-cap", "20", "--set", "world.start_mode=uniform"], "rtf"),
    "cold_start": ([], "s"),
    "tiny": (["--distribution", "uniform", "--robots", "8", "--targets", "20", "--world-size", "20",
              "--variant", "random_walk", "--time-cap", "30"], "rtf"),
}
DEFAULT_CASES = ("random_walk", "rep_att_ideal", "rep_att_noisy_q40", "scale_1000", "cold_start")
#: case -> (a pattern of a line of the tree's config/params.yaml it needs, what it says)
NEEDS = {"scale_1000": (r"^\s*start_mode:.*\buniform\b", "world.start_mode: uniform")}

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
        need = NEEDS.get(case)
        if need is None:
            return True
        cfg = self.tree / "config" / "params.yaml"
        return cfg.exists() and re.search(need[0], cfg.read_text(), re.MULTILINE) is not None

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
        """Run the tree's ``repatt-sim ARGS --json``; return (result dict, process wall seconds)."""
        cpu = self.cpu

        def pin():
            if cpu is not None:
                os.sched_setaffinity(0, {cpu})

        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, "-c", BOOT, *args, "--json"], cwd=self.tree,
                              env=self.env(), capture_output=True, text=True, preexec_fn=pin)
        wall = time.perf_counter() - t0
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


def measure(revs: list, cases: list, rounds: int, seeds: list, cold_rounds: int, quiet: bool) -> dict:
    """Return the samples per case and revision name (the module docstring gives the order)."""
    samples = {c: {r.name: [] for r in revs if r.has(c)} for c in cases}
    if "cold_start" in cases:
        for k in range(cold_rounds):
            for r in revs:
                r.clear_cache()
                _, wall = r.run(["--seed", "1"])
                samples["cold_start"][r.name].append(wall)
                _say(quiet, f"  cold start {k + 1}/{cold_rounds} {r.name}: {wall:.1f} s")
    timed = [c for c in cases if c != "cold_start"]
    for c in timed:
        for r in revs:
            if r.has(c):
                r.run(CASES[c][0] + ["--seed", "0"])     # warm-up: compile or load this case's kernels
        _say(quiet, f"  warmed {c}")
    turn = 0
    for k in range(rounds):
        for c in timed:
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
    return samples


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
                per[r.name] = {"skipped": f"the revision has no {NEEDS[c][1]}"}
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
        out[c] = {"unit": unit, "higher_is_better": higher, "args": args, "baseline": base_name,
                  "per_revision": per}
    return out


def table(result: dict) -> str:
    lines = [f"A/B of {len(result['revisions'])} revisions on {result['cpu']} "
             f"({result['cores']} cores, children pinned to cpu {result['pinned_cpu']}), "
             f"{result['rounds']} rounds, seeds {result['seeds']}, {result['clock']} clock",
             "ratio: this revision's median against the first's that has the case (> 1: faster)",
             f"{'case':<18} {'revision':<16} {'median':>10} {'min':>10} {'max':>10} {'ratio':>7}"]
    for c, row in result["cases"].items():
        unit = "x" if row["unit"] == "rtf" else " s"
        for name, v in row["per_revision"].items():
            if "skipped" in v:
                lines.append(f"{c:<18} {name:<16} skipped: {v['skipped']}")
                continue
            ratio = "" if v["ratio"] is None else f"{v['ratio']:.3f}"
            fmt = (lambda x: f"{x:,.0f}{unit}") if unit == "x" else (lambda x: f"{x:.2f}{unit}")
            lines.append(f"{c:<18} {name:<16} {fmt(v['median']):>10} {fmt(v['min']):>10} "
                         f"{fmt(v['max']):>10} {ratio:>7}")
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("revisions", nargs="+", metavar="REV",
                    help=f"commits to compare, the first is the baseline; {WORKTREE}: the working tree")
    ap.add_argument("--cases", default=",".join(DEFAULT_CASES),
                    help=f"comma-separated, of {', '.join(CASES)} (default: {','.join(DEFAULT_CASES)})")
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
    cases = [c.strip() for c in args.cases.split(",") if c.strip()]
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
        samples = measure(revs, cases, args.rounds, list(range(1, args.seeds + 1)), args.cold_rounds,
                          args.json)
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
