"""One figure of the reproduction report, drawn again from the committed tables (issue 32 item 8).

    python -m repatt_ros.tools.experiments.reproduction.draw NAME [--reports DIR]

NAME is a figure's file name under ``reports/reproduction/`` without ``.png``
(``paper_exp1_idealised``, ``c4_queue``, ``effects``, ``censored_km_sens_gd``, ...; the
report prints this command under each figure).  It reads the tables as
``repatt-experiments reproduce`` does, evaluates the claims (the effects figure needs
them) and writes that one figure, nothing else; stdout names the file.
"""
from __future__ import annotations

import argparse
from pathlib import Path
import sys

from repatt_ros.tools.experiments.reproduction.figures import draw_figures
from repatt_ros.tools.experiments.reproduction.report import evaluate_claims, load_tables
from repatt_ros.tools.experiments.reproduction.rules import load_doc

MODULE = "repatt_ros.tools.experiments.reproduction.draw"


def command(name: str) -> str:
    """Return the one command that draws figure ``name`` (its file's stem) again."""
    return f"python -m {MODULE} {name}"


def main(argv=None) -> int:
    """Draw the figure named on the command line; 1 when the report has no figure of that name."""
    ap = argparse.ArgumentParser(prog=f"python -m {MODULE}", description=__doc__.split("\n")[0])
    ap.add_argument("name", help="the figure's file name under REPORTS/reproduction/, without .png")
    ap.add_argument("--reports", default="reports", help="folder of the committed tables (default reports)")
    args = ap.parse_args(argv)
    reports = Path(args.reports)
    tables, _, extras = load_tables(reports)
    doc = load_doc()
    results = evaluate_claims(doc["claims"], tables, doc.get("rules") or {})
    figs, written = draw_figures(results, tables, reports / "reproduction", reports, extras=extras,
                                 only=[args.name], claims=doc["claims"])
    if not written:
        listed, _ = draw_figures(results, tables, reports / "reproduction", reports, draw=False,
                                 extras=extras, claims=doc["claims"])
        known = [Path(rel).stem for _, rel, _ in listed]
        print(f"no figure {args.name!r} (the report's: {', '.join(known)})", file=sys.stderr)
        return 1
    for path in written:
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
