#!/usr/bin/env python3
"""Do the fast engine and the ROS 2 + pybullet stack agree?  The same scenario on both platforms.

A thin wrapper: the runs are ``repatt-experiments`` runs of the definitions with a
platform axis, config/experiments/agreement.yaml (reduced: 8 robots, T50) and
agreement_paper.yaml (the paper scenario, T90); the report compares the platforms'
distributions (Mann-Whitney U, Kolmogorov-Smirnov, strip plot and empirical CDFs)::

    python scripts/agreement.py [--scenario reduced|paper] [--runs 20] [--workers 2] [--out DIR]

is::

    repatt-experiments run agreement [--reps 20] && repatt-experiments report agreement
"""
from __future__ import annotations

import argparse
import sys

from repatt_ros.tools.experiments.cli import main as experiments

DEFINITIONS = {"reduced": "agreement", "paper": "agreement_paper"}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenario", choices=sorted(DEFINITIONS), default="reduced")
    ap.add_argument("--runs", type=int, help="runs per platform (default: the definition's)")
    ap.add_argument("--workers", type=int)
    ap.add_argument("--out", help="default reports/agreement or reports/agreement_paper")
    args = ap.parse_args(argv)
    name = DEFINITIONS[args.scenario]
    common = ["--out", args.out] if args.out else []
    run = ["run", name] + common
    run += ["--reps", str(args.runs)] if args.runs else []
    run += ["--workers", str(args.workers)] if args.workers else []
    code = experiments(run)
    return code or experiments(["report", name] + common)


if __name__ == "__main__":
    sys.exit(main())
