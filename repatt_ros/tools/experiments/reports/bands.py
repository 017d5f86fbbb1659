"""Report of a source-localisation experiment (metric ``bands``, SPEC 6.5).

Each run's row holds the fraction of its time spent in each distance band from the
static source (``time_lt_0.5``, ``time_0.5_1``, ...).  The report gives, per level of
the experiment's axis (e.g. ``algorithm``), the mean fraction per band with a 95 %
t-interval, stacked bars of those means (PNG + SVG), and a Welch t-test that one
level spends more of its time within 1 m of the source than another.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

from matplotlib.figure import Figure
import numpy as np
from scipy import stats as sps

from repatt_ros.tools.experiments.reports.cells import _get, _save, _table
from repatt_ros.tools.experiments.stats.summary import check_one_cell, ordered_levels


def _band_columns(rows):
    return [c for c in (rows[0] if rows else {}) if c.startswith("time_")]


def _label(col):
    parts = col[len("time_"):].split("_")
    if parts[0] == "lt":
        return f"< {parts[1]} m"
    if parts[0] == "gt":
        return f"> {parts[1]} m"
    return f"{parts[0]}–{parts[1]} m"


def _within(col, limit):
    """Tell whether the band of column ``col`` lies within ``limit`` metres."""
    parts = col[len("time_"):].split("_")
    return parts[0] != "gt" and float(parts[1]) <= limit + 1e-12   # upper edge of the band


def band_stats(rows, level_key="algorithm"):
    """{level: {band column: (mean, 95 % half-width, n)}} of the time fractions."""
    cols = _band_columns(rows)
    out = {}
    for level in ordered_levels([r[level_key] for r in rows]):
        sel = [r for r in rows if r[level_key] == level]
        check_one_cell(sel, f"{level_key}={level}")   # a level is one cell: never pool several
        out[level] = {}
        for c in cols:
            x = np.array([float(r[c]) for r in sel])
            half = float(sps.t.ppf(0.975, len(x) - 1) * x.std(ddof=1) / math.sqrt(len(x))) \
                if len(x) > 1 else None
            out[level][c] = (float(x.mean()), half, len(x))
    return out


def within_test(rows, a, b, limit=1.0, level_key="algorithm"):
    """Welch t-test that level ``a`` spends a larger fraction of time within ``limit`` m than ``b``.

    Returns dict with the two means, t, the two-sided p and the one-sided p (a > b).
    """
    cols = [c for c in _band_columns(rows) if _within(c, limit)]
    frac = {lvl: np.array([sum(float(r[c]) for c in cols) for r in rows if r[level_key] == lvl])
            for lvl in (a, b)}
    two = sps.ttest_ind(frac[a], frac[b], equal_var=False)
    one = sps.ttest_ind(frac[a], frac[b], equal_var=False, alternative="greater")
    return {"a": a, "b": b, "limit": limit, "mean_a": float(frac[a].mean()),
            "mean_b": float(frac[b].mean()), "n_a": len(frac[a]), "n_b": len(frac[b]),
            "t": float(two.statistic), "p_two_sided": float(two.pvalue),
            "p_greater": float(one.pvalue)}


def band_figure(name, rows, st, levels, cols, level_key="algorithm"):
    """Stacked mean fractions per level (left) and per-band means with 95 % CI (right)."""
    fig = Figure(figsize=(5.0 + 1.6 * len(levels), 4.6), layout="constrained")
    ax, ax2 = fig.subplots(1, 2, width_ratios=[1.0, 1.6])
    bottom = np.zeros(len(levels))
    colours = ["#b2182b", "#ef8a62", "#fddbc7", "#d1e5f0", "#67a9cf", "#2166ac"]
    for j, c in enumerate(cols):
        vals = np.array([st[lvl][c][0] for lvl in levels])
        ax.bar(levels, vals, bottom=bottom, label=_label(c), color=colours[j % len(colours)],
               edgecolor="black", linewidth=0.5)
        bottom += vals
    ax.set_ylabel("fraction of time")
    ax.set_ylim(0, 1)
    ax.set_title("mean time per band (stacked)", fontsize=9)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.08), fontsize=7, ncol=2, title="distance",
              title_fontsize=7, frameon=False)
    groups = [(_label(c), [c]) for c in cols] + [("< 1 m (all)", [c for c in cols if _within(c, 1.0)])]
    width = 0.8 / max(1, len(levels))
    for j, lvl in enumerate(levels):
        sel = [r for r in rows if r[level_key] == lvl]
        means, halves = [], []
        for _, members in groups:
            x = np.array([sum(float(r[c]) for c in members) for r in sel])
            means.append(float(x.mean()))
            halves.append(float(sps.t.ppf(0.975, len(x) - 1) * x.std(ddof=1) / math.sqrt(len(x)))
                          if len(x) > 1 else 0.0)
        ax2.bar(np.arange(len(groups)) - 0.4 + width * (j + 0.5), means, width, yerr=halves, capsize=3,
                label=str(lvl), edgecolor="black", linewidth=0.5)
    ax2.set_xticks(range(len(groups)), [g for g, _ in groups], fontsize=8)
    ax2.set_ylabel("fraction of time (mean, 95 % CI)")
    ax2.set_title("per band, 95 % t-interval over the runs", fontsize=9)
    ax2.legend(fontsize=8, frameon=False)
    n = min(st[lvl][cols[0]][2] for lvl in levels)
    fig.suptitle(f"{name}: fraction of time per distance band from the source "
                 f"({', '.join(levels)}; {n} runs each)", fontsize=10)
    return fig


#: what each platform of a row (its ``platform`` column; empty: the engine) is called in a report
PLATFORM_NAMES = {"engine": "the fast engine", "ros": "the ROS 2 + pybullet stack"}


def platforms_line(rows) -> str:
    """Return the sentence naming where the rows ran: ``Runs on the fast engine (platform engine).``."""
    names = ordered_levels([r.get("platform") or "engine" for r in rows])
    return "Runs on " + " and on ".join(f"{PLATFORM_NAMES.get(p, p)} (platform {p})" for p in names) + "."


def write_band_report(name, rows, out_dir, definition=None, meta=None, level_key="algorithm"):
    """REPORT.md and ``<name>_bands.png/.svg`` for a bands experiment; returns the paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    cols = _band_columns(rows)
    if not cols:
        raise ValueError("the rows hold no time_* band columns")
    st = band_stats(rows, level_key)
    levels = list(st)
    lines = [f"# Experiment {name}", ""]
    desc = _get(definition, "description")
    if desc:
        lines += [str(desc).strip(), ""]
    lines += [platforms_line(rows), ""]
    for k, v in (meta or {}).items():
        lines.append(f"- **{k}**: {v if isinstance(v, (str, int, float)) or v is None else json.dumps(v)}")
    lines += ["", f"{len(rows)} runs. Fraction of simulated time spent in each distance band "
              "from the source (robot centre to source centre), mean ± 95 % t-interval.", ""]
    head = [level_key, "n"] + [_label(c) for c in cols]
    body = [[lvl, st[lvl][cols[0]][2]]
            + [f"{m:.3f} ± {h:.3f}" if h is not None else f"{m:.3f}"
               for m, h, _ in (st[lvl][c] for c in cols)]
            for lvl in levels]
    lines += ["## Time per distance band", ""] + _table(head, body) + [""]
    compare = [tuple(p) for p in (_get(definition, "compare") or [("rep_att", "random_walk")])]
    compare = [p for p in compare if p[0] in levels and p[1] in levels]
    if compare:
        lines += ["## Time within 1 m of the source", "",
                  "Welch's t-test on each run's fraction of time within 1 m; "
                  "one-sided p for A spending more time there than B.", ""]
        body = []
        for a, b in compare:
            r = within_test(rows, a, b, 1.0, level_key)
            body.append([a, b, r["n_a"], r["n_b"], f"{r['mean_a']:.3f}", f"{r['mean_b']:.3f}",
                         f"{r['t']:.3f}", f"{r['p_two_sided']:.3g}", f"{r['p_greater']:.3g}",
                         "yes" if r["p_greater"] < 0.05 else "no"])
        lines += _table(["A", "B", "n A", "n B", "within 1 m A", "within 1 m B", "t", "p (two-sided)",
                         "p (A > B)", "A more within 1 m"], body) + [""]
    png, svg = _save(band_figure(name, rows, st, levels, cols, level_key), out_dir, f"{name}_bands")
    lines += ["## Figures", "", f"![time per distance band]({png.name})", "",
              f"Left: stacked bars of the mean time fraction per band; right: the same means per band "
              f"and the time within 1 m, with 95 % t-intervals: `{png.name}`, vector `{svg.name}`.", ""]
    report = out_dir / "REPORT.md"
    report.write_text("\n".join(lines))
    return [report, png, svg]


def write_platform_band_report(name, rows, out_dir, definition=None, meta=None):
    """:func:`write_band_report` of rows from one platform or two (``platform`` column).

    From two platforms the levels are ``platform/algorithm`` (``ros/rep_att``,
    ``engine/rep_att``) and the comparisons each of the definition's pairs per platform,
    then each algorithm across the platforms (ROS against the engine).
    """
    platforms = ordered_levels([r.get("platform") or "engine" for r in rows])
    if len(platforms) < 2:
        return write_band_report(name, rows, out_dir, definition=definition, meta=meta)
    key = "level"
    rows = [{**r, key: f"{r.get('platform') or 'engine'}/{r['algorithm']}"} for r in rows]
    algorithms = ordered_levels([r["algorithm"] for r in rows])
    pairs = [tuple(p) for p in (_get(definition, "compare") or [("rep_att", "random_walk")])]
    compare = [[f"{p}/{a}", f"{p}/{b}"] for p in platforms for a, b in pairs]
    compare += [[f"{platforms[1]}/{a}", f"{platforms[0]}/{a}"] for a in algorithms]
    view = {"description": _get(definition, "description"), "compare": compare}
    return write_band_report(name, rows, out_dir, definition=view, meta=meta, level_key=key)
