#!/usr/bin/env python3
"""Instructions per robot-step of the engine's kernels, per revision: a count, not a time.

    python bench/instructions.py 8d8de9b HEAD                 # random_walk and rep_att
    python bench/instructions.py HEAD WORKTREE --variants random_walk --json

A timed A/B (``bench/ab.py``) on this machine moves by several per cent between
invocations; an instruction count does not move at all, so it tells whether a change added
work to the kernels (it does not tell time: cache misses and branch mispredictions cost
time but no instructions).  Needs ``valgrind`` (``callgrind``).

Each revision is exported as ``bench/ab.py`` exports it (a commit by ``git archive``, or
``WORKTREE``) into a tree with a numba cache of its own, compiled for a generic x86-64 CPU
(``NUMBA_CPU_NAME=generic``: valgrind's CPU has other features than the host's, so a
host-compiled cache would miss and every kernel compile under valgrind).  Per variant it
runs the paper scenario (two clusters, 36 robots, 200 targets, 50 m, ideal signals, seed 0)
under callgrind twice, to ``--short`` and to ``--long`` s of simulated time (both before
T90), and counts the instructions executed in JIT-compiled code (callgrind's objects
without a file: numba's kernels).  The difference of the two runs is the stepping of
``long - short`` seconds alone (start-up, imports, cache loading cancel out); divided by
its robot-steps it is the figure printed, and the ratio is against the first revision
(> 1: more instructions).
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path
import re
import shutil
import subprocess
import sys
import tempfile

import ab  # bench/ab.py, beside this file: the same export of a revision and the same child env

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ["--distribution", "two_clusters", "--robots", "36", "--targets", "200",
            "--world-size", "50", "--seed", "0", "--json"]
#: callgrind_annotate's line of one function: "1,234 (5.6%)  file:function [object]"
_LINE = re.compile(r"^\s*([\d,]+)\s+\([^)]*\)\s+(\S+)\s+\[(.*)\]\s*$")


def jit_instructions(out_files: list[Path]) -> int:
    """Return the instructions callgrind counted in code without an object file (JIT code)."""
    total = 0
    for f in out_files:
        text = subprocess.run(["callgrind_annotate", "--threshold=100", str(f)], capture_output=True,
                              text=True, check=True).stdout
        for line in text.splitlines():
            m = _LINE.match(line)
            if m and m.group(2).startswith("???:0x") and m.group(3) == "???":
                total += int(m.group(1).replace(",", ""))
    return total


def _env(tree: Path) -> dict:
    """Return the child environment of ``bench/ab.py`` for ``tree``, its kernels for a generic CPU."""
    env = ab.Revision(tree.name, "", tree, tree / ".numba-generic", None, False).env()
    env["NUMBA_CPU_NAME"] = "generic"
    return env


def count(tree: Path, variant: str, cap: float, work: Path) -> tuple[int, int]:
    """Return (JIT instructions, steps) of one ``repatt-sim`` run to ``cap`` s under callgrind."""
    stem = work / f"cg.{variant}.{cap:g}"
    cmd = ["valgrind", "--tool=callgrind", "--trace-children=yes", "--cache-sim=no", "--branch-sim=no",
           f"--callgrind-out-file={stem}.%p", sys.executable, "-m", "sim_world.cli", *SCENARIO,
           "--variant", variant, "--time-cap", f"{cap:g}"]
    proc = subprocess.run(cmd, cwd=tree, env=_env(tree), capture_output=True, text=True)
    if proc.returncode != 0:
        raise ab.ABError(f"{tree}: {variant} to {cap:g} s failed: {proc.stderr.strip()[-400:]}")
    steps = json.loads(proc.stdout.splitlines()[-1])["steps"]
    return jit_instructions(sorted(work.glob(stem.name + ".*"))), steps


def measure(revs: list[str], variants: list[str], short: float, long: float, quiet: bool) -> dict:
    """Return {"rows": [{revision, commit, variant, per_robot_step, ratio}], ...}."""
    rows = []
    with tempfile.TemporaryDirectory(prefix="repatt-ir-") as tmp:
        trees = {}
        for k, rev in enumerate(revs):
            tree = Path(tmp) / f"rev{k}"
            commit = ab.export(ROOT, rev, tree)
            for v in variants:     # compile (generic CPU) outside valgrind
                subprocess.run([sys.executable, "-m", "sim_world.cli", *SCENARIO, "--variant", v,
                                "--time-cap", "1"], cwd=tree, env=_env(tree), capture_output=True)
            trees[rev] = (tree, commit)
        for v in variants:
            first = None
            for rev in revs:
                tree, commit = trees[rev]
                work = tree / ".cg"
                work.mkdir(exist_ok=True)
                (ir_a, st_a), (ir_b, st_b) = count(tree, v, short, work), count(tree, v, long, work)
                per = (ir_b - ir_a) / ((st_b - st_a) * 36)
                first = per if first is None else first
                rows.append({"revision": rev, "commit": commit[:12], "variant": v,
                             "per_robot_step": round(per, 2), "ratio": round(per / first, 4)})
                if not quiet:
                    print(f"  {v} {rev}: {per:,.1f} instructions per robot-step", file=sys.stderr)
                shutil.rmtree(work)
    return {"rows": rows, "short_s": short, "long_s": long, "cpu": "generic x86-64 (valgrind)"}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("revisions", nargs="+", help="commits, or WORKTREE")
    ap.add_argument("--variants", default="random_walk,rep_att", help="comma-separated (default both)")
    ap.add_argument("--short", type=float, default=50.0, help="s of the short run (default 50)")
    ap.add_argument("--long", type=float, default=200.0, help="s of the long run, before T90 (default 200)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    if shutil.which("valgrind") is None:
        print("instructions.py: error: needs valgrind (callgrind)", file=sys.stderr)
        return 2
    if not 0 < args.short < args.long:
        print("instructions.py: error: need 0 < --short < --long", file=sys.stderr)
        return 2
    try:
        result = measure(args.revisions, args.variants.split(","), args.short, args.long, args.json)
    except ab.ABError as exc:
        print(f"instructions.py: error: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(result))
        return 0
    print(f"JIT instructions per robot-step, {args.long:g} s less {args.short:g} s of the paper "
          f"scenario, seed 0, {result['cpu']}; ratio against the first revision (> 1: more)")
    print(f"{'variant':<14} {'revision':<12} {'per robot-step':>15} {'ratio':>7}")
    for r in result["rows"]:
        print(f"{r['variant']:<14} {r['revision']:<12} {r['per_robot_step']:>15,.1f} {r['ratio']:>7.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
