#!/usr/bin/env python3
"""How much a cold start compiles: numba IR statements per compiled function, and the step loop's LLVM.

    python bench/compile_size.py                 # a table
    python bench/compile_size.py --json
    python bench/compile_size.py -- --variant random_walk     # repatt-sim's own arguments after --

Runs one ``repatt-sim --json`` (the default run, or the arguments after ``--``) in this
process with an empty numba cache of its own (a temporary folder, removed after), and
counts, for every function numba lowers, the statements of its numba IR as it enters
lowering (after inlining: the step loop ``advance`` holds the controller, observe, requests
and move), and the lines of ``advance``'s optimised LLVM IR and assembly.  Unlike the cold
start's seconds (which spread by a quarter on a shared VM), these counts are the same on
every run of one tree: a change that takes code out of the cold compile shows here exactly,
and ``bench/ab.py --cases cold_start`` then says what it is worth in seconds.

``--json``: ``total_statements``, ``functions`` (name -> statements, largest first),
``advance_llvm_lines``, ``advance_asm_lines``, ``cpu_s`` (this process's CPU time), ``argv``.
"""
from __future__ import annotations

import os  # noqa: I100
import sys  # noqa: I100
import tempfile  # noqa: I100

_CACHE = tempfile.TemporaryDirectory(prefix="repatt-compile-size-")
os.environ["REPATT_NUMBA_CACHE"] = _CACHE.name      # before the package reads it: an empty cache
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse  # noqa: E402, I100
import collections  # noqa: E402
import contextlib  # noqa: E402
import io  # noqa: E402
import json  # noqa: E402
import resource  # noqa: E402


def count_statements(run) -> collections.Counter:
    """Run ``run()`` counting each lowered function's numba IR statements (by qualified name)."""
    from numba.core import typed_passes
    counts: collections.Counter = collections.Counter()
    plain = typed_passes.NativeLowering.run_pass

    def run_pass(self, state):
        counts[state.func_ir.func_id.func_qualname] += sum(len(b.body) for b in state.func_ir.blocks.values())
        return plain(self, state)

    typed_passes.NativeLowering.run_pass = run_pass
    try:
        run()
    finally:
        typed_passes.NativeLowering.run_pass = plain
    return counts


def measure(sim_args: list) -> dict:
    """Return the counts of one cold ``repatt-sim --json SIM_ARGS`` run here (see the module docstring)."""
    from sim_world.cli import main as sim_main

    def run():
        with contextlib.redirect_stdout(io.StringIO()):
            code = sim_main([*sim_args, "--json"])
        if code not in (0, None):
            raise SystemExit(f"repatt-sim {' '.join(sim_args)} --json exited {code}")

    counts = count_statements(run)
    from sim_world.engine import kernels
    llvm = sum(len(text.splitlines()) for text in kernels.advance.inspect_llvm().values())
    asm = sum(len(text.splitlines()) for text in kernels.advance.inspect_asm().values())
    use = resource.getrusage(resource.RUSAGE_SELF)
    return {"total_statements": sum(counts.values()), "functions": dict(counts.most_common()),
            "advance_llvm_lines": llvm, "advance_asm_lines": asm,
            "cpu_s": round(use.ru_utime + use.ru_stime, 2), "argv": sim_args}


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    sim_args = argv[argv.index("--") + 1:] if "--" in argv else []
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--json", action="store_true", help="one JSON object on stdout")
    ap.add_argument("--top", type=int, default=12, help="functions listed in the table (default 12)")
    args = ap.parse_args(argv[:argv.index("--")] if "--" in argv else argv)
    try:
        out = measure(sim_args)
    finally:
        _CACHE.cleanup()
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"numba IR statements lowered: {out['total_statements']:,} "
          f"(advance: LLVM {out['advance_llvm_lines']:,} lines, assembly {out['advance_asm_lines']:,}; "
          f"{out['cpu_s']} s CPU)")
    for name, n in list(out["functions"].items())[:args.top]:
        print(f"{n:8,d}  {name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
