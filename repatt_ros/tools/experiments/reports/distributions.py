"""Report of an experiment compared by whole distributions (``report: distributions``).

For experiments whose question is "do these levels give the same times?" (the fast
engine against the ROS 2 stack on one scenario: ``config/experiments/agreement.yaml``):
per level of the level axis (``platform`` where the rows ran on both, else the first
axis) the runs, censored runs, mean / sd / median / 10 % / 90 % of T (s, simulated;
T50 when ``run.goal_fraction`` is 0.5); per pair of levels a two-sided Mann-Whitney U
test and a two-sample Kolmogorov-Smirnov test of the times of the runs that reached the
goal, with the ratio of the means; a figure of the times per run (strip plot, line: the
median) and their empirical CDFs (PNG + SVG).
"""
from __future__ import annotations

from itertools import combinations
import json
from pathlib import Path

from matplotlib.figure import Figure
import numpy as np
from scipy import stats as sps

from repatt_ros.tools.experiments.reports.cells import _get, _save, _table
from repatt_ros.tools.experiments.stats.summary import axis_columns, check_one_cell, ordered_levels


def level_key(rows) -> str:
    """Return the axis compared: ``platform`` where the rows ran on more than one, else the first axis."""
    axes = [a for a in axis_columns(rows) if a not in ("distribution", "world_size")]
    return axes[0] if axes else "variant"


def times(rows, key, level) -> tuple[np.ndarray, int]:
    """(T of the runs of ``level`` that reached the goal (s), how many were censored)."""
    sel = [r for r in rows if r.get(key) == level]
    t = np.array([float(r["t90"]) for r in sel if r["t90"] not in ("", None)])
    return t, sum(1 for r in sel if str(r["censored"]) == "True")


def pair_tests(a: np.ndarray, b: np.ndarray) -> dict:
    """Two-sided Mann-Whitney U and two-sample KS of ``a`` and ``b``; the ratio of means b / a."""
    u = sps.mannwhitneyu(a, b, alternative="two-sided")
    ks = sps.ks_2samp(a, b)
    return {"u": float(u.statistic), "p_mw": float(u.pvalue), "d_ks": float(ks.statistic),
            "p_ks": float(ks.pvalue), "ratio": float(b.mean() / a.mean())}


def _figure(name, label, key, levels, data):
    fig = Figure(figsize=(9, 3.8), layout="constrained")
    a1, a2 = fig.subplots(1, 2)
    rng = np.random.default_rng(0)          # jitter only: the same figure every time
    for k, lvl in enumerate(levels):
        x = data[lvl]
        a1.scatter(k + rng.uniform(-0.12, 0.12, len(x)), x, s=14)
        if len(x):
            a1.hlines(np.median(x), k - 0.25, k + 0.25, color="black")
            xs = np.sort(x)
            a2.step(xs, np.arange(1, len(xs) + 1) / len(xs), where="post", label=str(lvl))
    a1.set_xticks(range(len(levels)), [str(v) for v in levels])
    a1.set_ylabel(f"{label} (s)")
    a1.set_title(f"{label} per run (line: median)", fontsize=9)
    a2.set_xlabel(f"{label} (s)")
    a2.set_ylabel("fraction of runs")
    a2.set_title("empirical CDF", fontsize=9)
    a2.legend(fontsize=8, title=key, title_fontsize=8)
    fig.suptitle(f"{name}: {label} per {key}", fontsize=10)
    return fig


def write_distribution_report(name, rows, out_dir, definition=None, meta=None,
                              goal_fraction=0.9) -> list[Path]:
    """Write REPORT.md and ``<name>_distributions.png/.svg`` into ``out_dir``; return the paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    key = level_key(rows)
    levels = ordered_levels([r.get(key) for r in rows])
    label = f"T{round(100 * goal_fraction)}"
    data, cens = {}, {}
    for lvl in levels:      # a level is one cell of the definition: refuse to pool several
        check_one_cell([r for r in rows if r.get(key) == lvl], f"{key}={lvl}")
        data[lvl], cens[lvl] = times(rows, key, lvl)
    lines = [f"# Experiment {name}", ""]
    desc = _get(definition, "description")
    if desc:
        lines += [str(desc).strip(), ""]
    for k, v in (meta or {}).items():
        lines.append(f"- **{k}**: {v if isinstance(v, (str, int, float)) or v is None else json.dumps(v)}")
    lines += ["", f"{len(rows)} runs; {label} in seconds of simulated time (the time at which "
              f"{goal_fraction:.0%} of the targets are home), compared per `{key}`.", ""]
    body = []
    for lvl in levels:
        x = data[lvl]
        body.append([lvl, len(x) + cens[lvl], cens[lvl]] + (
            [f"{x.mean():.1f}", f"{x.std(ddof=1):.1f}" if len(x) > 1 else "n/a", f"{np.median(x):.1f}",
             f"{np.quantile(x, 0.1):.1f}", f"{np.quantile(x, 0.9):.1f}"] if len(x) else ["n/a"] * 5))
    lines += ["## Times per level", ""] + _table(
        [key, "runs", "censored", f"mean {label} (s)", "sd", "median", "10 %", "90 %"], body) + [""]
    pairs = [tuple(p) for p in (_get(definition, "compare") or []) if p[0] in levels and p[1] in levels]
    pairs = pairs or list(combinations(levels, 2))
    body = []
    for a, b in pairs:
        if len(data[a]) and len(data[b]):
            t = pair_tests(data[a], data[b])
            body.append([a, b, len(data[a]), len(data[b]), f"{t['u']:.1f}", f"{t['p_mw']:.3g}",
                         f"{t['d_ks']:.3f}", f"{t['p_ks']:.3g}", f"{t['ratio']:.3f}",
                         "no evidence they differ" if t["p_mw"] >= 0.05 else "they differ"])
    lines += ["## Do the distributions differ?", "",
              "Two-sided Mann-Whitney U test and two-sample Kolmogorov-Smirnov test on the times of "
              "the runs that reached the goal (censored runs counted above); ratio = mean B / mean A; "
              "the verdict at p < 0.05 (Mann-Whitney).", ""]
    lines += _table(["A", "B", "n A", "n B", "U", "p (Mann-Whitney)", "D (KS)", "p (KS)", "ratio B / A",
                     "verdict"], body) + [""]
    png, svg = _save(_figure(name, label, key, levels, data), out_dir, f"{name}_distributions")
    lines += ["## Figures", "", f"![{label} per {key}]({png.name})", "",
              f"Left: {label} of every run (line: the median); right: the empirical CDFs: "
              f"`{png.name}`, vector `{svg.name}`.", ""]
    report = out_dir / "REPORT.md"
    report.write_text("\n".join(lines))
    return [report, png, svg]
