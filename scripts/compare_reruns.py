#!/usr/bin/env python3
r"""Compare a rerun's distributions with the old table's: Mann-Whitney U and KS per group.

After a table is regenerated with new seeds (another seed derivation: the runs differ one
by one), the question is whether the two samples come from the same distribution::

    python scripts/compare_reruns.py OLD.csv NEW.csv --value t90 [--old-value t] \\
        [--group platform] [--where platform=ros] [--rename fast=engine] [--out FILE.md]

``--value`` (and ``--old-value``, default the same) is a column or a sum of columns
(``time_lt_0.5+time_0.5_1``: the time within 1 m); empty values (censored runs) are
counted and left out.  One row per group: n, mean old / new, the ratio, the two-sided
Mann-Whitney p and the Kolmogorov-Smirnov D and p.
"""
from __future__ import annotations

import argparse
import csv
from pathlib import Path
import sys

import numpy as np
from scipy import stats


def values(rows, expr):
    """Return (the values of ``expr`` over ``rows``, how many rows had an empty one)."""
    out, empty = [], 0
    for r in rows:
        parts = [r[c] for c in expr.split("+")]
        if any(p in ("", None) for p in parts):
            empty += 1
        else:
            out.append(sum(float(p) for p in parts))
    return np.array(out), empty


def _read(path, where, rename, group):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        for col in (group, *where):
            if col and r.get(col) in rename:
                r[col] = rename[r[col]]
    return [r for r in rows if all(r.get(k) == v for k, v in where.items())]


def compare(old_rows, new_rows, value, old_value, group) -> list[str]:
    """Markdown lines: one table row per group of ``group`` (all rows when None)."""
    keys = sorted({r.get(group, "") for r in new_rows}) if group else [""]
    lines = [f"| {group or 'rows'} | n old | n new | empty old/new | mean old | mean new | new / old | "
             "p (Mann-Whitney) | D (KS) | p (KS) |", "|---|---|---|---|---|---|---|---|---|---|"]
    for k in keys:
        a, ea = values([r for r in old_rows if not group or r.get(group) == k], old_value)
        b, eb = values([r for r in new_rows if not group or r.get(group) == k], value)
        if not len(a) or not len(b):
            continue
        u = stats.mannwhitneyu(a, b, alternative="two-sided")
        ks = stats.ks_2samp(a, b)
        lines.append(f"| {k or 'all'} | {len(a)} | {len(b)} | {ea}/{eb} | {a.mean():.4g} | {b.mean():.4g} | "
                     f"{b.mean() / a.mean():.3f} | {u.pvalue:.3g} | {ks.statistic:.3f} | {ks.pvalue:.3g} |")
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("--value", required=True)
    ap.add_argument("--old-value")
    ap.add_argument("--group")
    ap.add_argument("--where", action="append", default=[], metavar="COL=VALUE")
    ap.add_argument("--rename", action="append", default=[], metavar="OLD=NEW",
                    help="a value of the old table's group or --where column spelled otherwise")
    ap.add_argument("--out")
    args = ap.parse_args(argv)
    try:
        where = dict(w.split("=", 1) for w in args.where)
        rename = dict(w.split("=", 1) for w in args.rename)
        old = _read(args.old, where, rename, args.group)
        new = _read(args.new, where, {}, args.group)
        lines = compare(old, new, args.value, args.old_value or args.value, args.group)
    except (OSError, KeyError, ValueError) as exc:
        sys.stderr.write(f"compare_reruns: error: {exc}\n")
        return 2
    text = "\n".join([f"Old: `{args.old}`; new: `{args.new}`; value `{args.value}`"
                      + (f" (old `{args.old_value}`)" if args.old_value else "") + ".", ""] + lines) + "\n"
    if args.out:
        Path(args.out).write_text(text)
    print(text, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
