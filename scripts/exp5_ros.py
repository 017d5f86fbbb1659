#!/usr/bin/env python3
r"""Experiment 5 (single-robot sound-source localisation) on the ROS 2 + pybullet stack.

A thin wrapper: the runs are ``repatt-experiments`` runs of
config/experiments/exp5_source_localisation.yaml with ``--platform ros`` (one
``repatt-swarm`` per run, the orchestrator's seeds, table, resumption and Dask), and
the report puts the fast engine's rows (reports/exp5_source_localisation) beside them::

    python scripts/exp5_ros.py [--reps 30] [--workers 2] [--out reports/exp5_ros] [--report-only]

is::

    repatt-experiments run exp5_source_localisation --platform ros --out reports/exp5_ros
    repatt-experiments report exp5_source_localisation --platform ros --out reports/exp5_ros \
        --beside reports/exp5_source_localisation
"""
from __future__ import annotations

import argparse
import sys

from repatt_ros.tools.experiments.cli import main as experiments

NAME, OUT, ENGINE = "exp5_source_localisation", "reports/exp5_ros", "reports/exp5_source_localisation"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--reps", type=int)
    ap.add_argument("--workers", type=int)
    ap.add_argument("--out", default=OUT)
    ap.add_argument("--report-only", action="store_true")
    args = ap.parse_args(argv)
    if not args.report_only:
        run = ["run", NAME, "--platform", "ros", "--out", args.out]
        run += ["--reps", str(args.reps)] if args.reps else []
        run += ["--workers", str(args.workers)] if args.workers else []
        code = experiments(run)
        if code:
            return code
    return experiments(["report", NAME, "--platform", "ros", "--out", args.out, "--beside", ENGINE])


if __name__ == "__main__":
    sys.exit(main())
