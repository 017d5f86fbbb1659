"""Markdown report and figures of one experiment's results (SPEC section 6).

:func:`write_report` turns the rows of a ``results.csv`` into ``REPORT.md`` (tables of
per-cell T90 in seconds, 95 % CI, values normalised by the reference level, censored
counts and Welch t-tests), ``cell_stats.csv`` and figures in PNG and SVG:

- ``<name>_bars``: normalised T90 per distribution (x) and level (bars), 95 % CI
  error bars, plus an "idealized" bar where eq 6 values are given;
- ``<name>_queue`` (only for a queue-size axis: levels ``q1``, ``q5``, ... or a
  numeric ``q`` column): normalised T90 vs Q with reference lines for Random Walk
  and noiseless Rep-Att;
- ``<name>_survival`` (only where a run is censored): Kaplan-Meier curves of T90 per
  level in each x group holding a censored run
  (:mod:`repatt_ros.tools.experiments.reports.survival_figure`).

Censored runs never enter a mean and are never hidden: every table gives their count,
a normalised mean resting on survivors only (censored runs in the cell or in its
reference) is marked, and each cell also gets the censoring-aware mean of min(T90, cap)
over every run (censored runs at the cap) and its ratio to the reference's; in the bar
figure such cells are hatched, with that restricted mean as a marker.

Levels, distributions and groups are all taken from the rows.  Figures use
matplotlib's object API (Agg canvas), so no global backend is switched.
"""
from __future__ import annotations

import csv
from dataclasses import dataclass
import json
import math
from pathlib import Path

import matplotlib
from matplotlib.figure import Figure
from scipy.stats import fisher_exact

from repatt_ros.tools.experiments.reports.platform_section import platform_section
from repatt_ros.tools.experiments.reports.survival_figure import survival_figure
from repatt_ros.tools.experiments.stats.multiple import holm
from repatt_ros.tools.experiments.stats.summary import (
    axis_columns, cell_stats, check_one_cell, compare, group_rows, is_q_level, normalise, number,
    ordered_levels, q_value, restricted_mean, same, summarise)

DEFAULT_PAIRS = (("rep_att", "random_walk"), ("rep_att", "repeller"))
MATCH = ("distribution", "world_size")


# --------------------------------------------------------------------------- helpers
def _get(definition, key, default=None):
    if definition is None:
        return default
    if isinstance(definition, dict):
        return definition.get(key, default)
    return getattr(definition, key, default)


def _fmt(value, digits=1):
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    return f"{value:.{digits}f}"


def _fmt_p(p):
    if p is None or math.isnan(p):
        return "n/a"
    return f"{p:.3g}"


def _world(value):
    v = number(value)
    if isinstance(v, float):
        return f"{v:g}"
    return "" if v is None else str(v)


def _table(header, body) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in body]
    return lines


def _level_key(rows) -> str:
    """Return the axis whose levels a report compares: ``algorithm``, else the first other axis.

    The distribution and the world size are never the level axis (every table has them as
    its x groups); without another axis the levels are the variants.
    """
    axes = [a for a in axis_columns(rows) if a not in MATCH]
    if "algorithm" in axes:
        return "algorithm"
    others = [a for a in axes if a not in ("q",)]
    return others[0] if others else ("q" if "q" in axes else "variant")


def _ideal(idealized, distribution, world, form="t_min"):
    """Eq 6 seconds for a distribution and world; values are seconds or dicts of forms."""
    for (d, w), value in (idealized or {}).items():
        if d == distribution and same(w, world):
            if isinstance(value, dict):
                return None if value.get(form) is None else float(value[form])
            return float(value) if form == "t_min" else None
    return None


# --------------------------------------------------------------------------- figures
def _save(fig, out_dir: Path, stem: str) -> list[Path]:
    paths = [out_dir / f"{stem}.png", out_dir / f"{stem}.svg"]
    fig.savefig(paths[0], dpi=150, metadata={"Software": None})
    with matplotlib.rc_context({"svg.fonttype": "none"}):      # text stays searchable
        fig.savefig(paths[1], metadata={"Date": None})
    return paths


def _bar_figure(stats, level_key, x_keys, levels, idealized, normalised, title):
    """Draw grouped bars: x = combinations of ``x_keys``, one bar per level (+ idealized)."""
    xs = []
    for s in stats:
        x = tuple(s.get(k) for k in x_keys)
        if x not in xs:
            xs.append(x)
    series = list(levels)
    ideal = {}
    if idealized:
        for x in xs:
            members = [s for s in stats if tuple(s.get(k) for k in x_keys) == x]
            seconds = _ideal(idealized, members[0].get("distribution"), members[0].get("world_size"))
            if seconds is not None:
                ref = next((s["ref_mean_t90"] for s in members if s.get("ref_mean_t90")), None)
                ideal[x] = seconds / ref if normalised and ref else (None if normalised else seconds)
        if any(v is not None for v in ideal.values()):
            series.append("idealized")
    width = 0.8 / max(1, len(series))
    n_bars = len(xs) * max(1, len(series))
    fig = Figure(figsize=(min(14.0, max(6.0, 0.18 * n_bars + 3.0)), 4.5), layout="constrained")
    ax = fig.add_subplot()
    marked = []                                      # (x, restricted value, censored) per hatched bar
    for j, level in enumerate(series):
        pos, hts, errs, cens = [], [], [], []
        for i, x in enumerate(xs):
            s = None
            if level == "idealized":
                h, e = ideal.get(x), 0.0
            else:
                s = next((s for s in stats if s.get(level_key) == level
                          and tuple(s.get(k) for k in x_keys) == x), None)
                if s is None:
                    continue
                h = s["norm_mean"] if normalised else s["mean_t90"]
                e = s["norm_ci"] if normalised else s["ci_t90"]
            if h is None:
                continue
            pos.append(i - 0.4 + width * (j + 0.5))
            hts.append(h)
            errs.append(e or 0.0)
            cens.append(s is not None and _censored_mark(s))
            if cens[-1]:
                marked.append((pos[-1], s["norm_rmean"] if normalised else s["rmean_t90"], s["n_censored"]))
        bars = ax.bar(pos, hts, width, yerr=None if level == "idealized" else errs, capsize=2,
                      label=str(level), color="0.25" if level == "idealized" else None)
        for bar, c in zip(bars, cens):
            if c:
                bar.set_hatch("///")
                bar.set_edgecolor("black")
    for x, value, n_cens in marked:
        if value is not None:
            ax.plot([x], [value], marker="D", ms=4, color="black", ls="none")
        ax.annotate(f"{n_cens} cens.", (x, 0), textcoords="offset points", xytext=(0, 2), rotation=90,
                    fontsize=6, ha="center", va="bottom")
    if marked:
        ax.plot([], [], marker="D", ms=4, color="black", ls="none",
                label="hatched: mean of survivors;\nmarker: mean of min(T90, cap)")
    crowded = len(xs) > 6
    labels = [(" / " if crowded else "\n").join(
        _world(v) if k == "world_size" else str(v) for k, v in zip(x_keys, x)) for x in xs]
    ax.set_xticks(range(len(xs)), labels, fontsize=7 if crowded else 8,
                  rotation=40 if crowded else 0, ha="right" if crowded else "center")
    if normalised:
        ax.axhline(1.0, color="0.5", lw=0.8, ls="--")
    ax.set_ylabel("T90 / Random Walk T90" if normalised else "T90 (s)")
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    return fig


def _queue_rows(rows, level_key):
    """(Q -> rows of the noisy curve, [rows of other levels]) or None if no Q axis."""
    q_col = "q" if "q" in axis_columns(rows) and level_key != "q" else None

    def q_of(row):
        if q_col:
            return q_value(row.get(q_col))
        level = row.get(level_key)
        return q_value(level) if is_q_level(level) else None

    noisy = any(r.get("comm") == "noisy_sound" for r in rows)
    curve, rest = [], []
    for r in rows:
        q = q_of(r)
        if (q is not None and r.get("variant") != "random_walk"
                and (not noisy or r.get("comm") == "noisy_sound")):
            curve.append((q, r))
        else:
            rest.append(r)
    if len({q for q, _ in curve}) < 2:
        return None
    return curve, rest


def _queue_figure(rows, level_key, reference, title):
    curve, rest = _queue_rows(rows, level_key)
    fig = Figure(figsize=(8.0, 4.5), layout="constrained")
    ax = fig.add_subplot()
    styles = iter(["--", ":", "-.", (0, (5, 1, 1, 1))] * 8)
    normalised_all = True

    def where(r):
        return tuple(r.get(k) for k in MATCH)

    for (d, w), _ in group_rows([r for _, r in curve], MATCH):
        group = [(q, r) for q, r in curve if where(r) == (d, w)]
        others = [r for r in rest if where(r) == (d, w)]
        ref_rows = [r for r in others if r.get(level_key) == reference] or \
                   [r for r in others if r.get("variant") == "random_walk"]
        ref = summarise(ref_rows)["mean_t90"] if ref_rows else None
        scale = ref if ref else 1.0
        normalised_all &= bool(ref)
        qs = sorted({q for q, _ in group})
        stats = [summarise([r for q2, r in group if q2 == q]) for q in qs]
        pts = [(q, s["mean_t90"] / scale, (s["ci_t90"] or 0.0) / scale, s["n_censored"])
               for q, s in zip(qs, stats) if s["mean_t90"] is not None]
        label = f"{d}, {_world(w)} m" if d else "noisy Rep-Att"
        line = ax.errorbar([p[0] for p in pts], [p[1] for p in pts], yerr=[p[2] for p in pts],
                           marker="o", capsize=3, label=f"noisy Rep-Att ({label})")
        color = line.lines[0].get_color()
        for q, y, _, n_cens in pts:
            if n_cens:
                ax.annotate(f"{n_cens} censored (mean of survivors)", (q, y), textcoords="offset points",
                            xytext=(4, 6), fontsize=6, color=color)
        refs = []
        if ref_rows:
            refs.append((ref_rows[0].get(level_key) or "random_walk", ref_rows))
        noiseless = [r for r in others if r.get("variant") == "rep_att"
                     and r.get("comm") != "noisy_sound"]
        for lvl in ordered_levels([r.get(level_key) for r in noiseless]):
            refs.append((lvl, [r for r in noiseless if r.get(level_key) == lvl]))
        for lvl, members_ in refs:
            m = summarise(members_)["mean_t90"]
            if m is not None:
                ax.axhline(m / scale, color=color, ls=next(styles), lw=1.0, label=f"{lvl} ({label})")
    ax.set_xlabel("queue size Q")
    ax.set_ylabel("T90 / Random Walk T90" if normalised_all else "T90 (s)")
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    return fig


# --------------------------------------------------------------------------- report
def choice_effects(rows, level_key="algorithm", baseline="default") -> list[str]:
    """Markdown section: each choice against ``baseline`` per distribution and level.

    T90 of the reached runs by Welch's t-test, the share of censored runs by Fisher's
    exact test; a choice changes the outcome when either p < 0.05, and "after Holm" when
    either Holm-adjusted p (:func:`repatt_ros.tools.experiments.stats.multiple.holm`, one family: every
    test of the table, less the Fisher tests with no censored run on either side, which
    cannot reject) is below 0.05.  A choice with no runs for a level (left out by the
    definition's ``exclude``) has no row there.
    """
    choices = [c for c in ordered_levels([r.get("choice") for r in rows]) if c != baseline]
    match = ("distribution", "world_size", level_key)
    tests = []
    for choice in choices:
        for c in compare(rows, choice, baseline, "choice", match):
            sel = lambda lvl: [r for r in rows if r.get("choice") == lvl and all(  # noqa: E731
                same(r.get(k), c[k]) for k in match)]
            ca, cb = summarise(sel(choice)), summarise(sel(baseline))
            if ca["n"] == 0:
                continue
            _, p_cens = fisher_exact([[ca["n_censored"], ca["n_reached"]],
                                      [cb["n_censored"], cb["n_reached"]]])
            informative = ca["n_censored"] + cb["n_censored"] > 0
            tests.append((choice, c, ca, cb, p_cens, informative))
    adjusted = holm([t[1]["p"] for t in tests] + [t[4] if t[5] else None for t in tests])
    body, changed, changed_holm = [], {}, {}
    for j, (choice, c, ca, cb, p_cens, informative) in enumerate(tests):
        p_holm, p_cens_holm = adjusted[j], adjusted[len(tests) + j]
        sig = c["significant"] or p_cens < 0.05
        sig_holm = any(q is not None and q < 0.05 for q in (p_holm, p_cens_holm))
        where = f"{c['distribution']}/{c[level_key]}"
        if sig:
            changed.setdefault(choice, []).append(where)
        if sig_holm:
            changed_holm.setdefault(choice, []).append(where)
        ratio = (c["mean_a"] / c["mean_b"]) if c["mean_a"] and c["mean_b"] else None
        body.append([choice, c["distribution"], c[level_key], _fmt(c["mean_a"]), _fmt(c["mean_b"]),
                     _fmt(ratio, 3), _fmt_p(c["p"]), _fmt_p(p_holm), f"{ca['n_censored']}/{cb['n_censored']}",
                     _fmt_p(p_cens), _fmt_p(p_cens_holm) if informative else "n/a",
                     "yes" if sig else "no", "yes" if sig_holm else "no"])
    m = sum(q is not None for q in adjusted)
    lines = ["## Effect of each choice", "",
             f"Each choice against `{baseline}` for the same distribution and {level_key}: mean T90 "
             "(Welch's t-test) or, where either side has censored runs, the restricted mean time "
             "to the cap with every run kept (the log-rank test), and the share of censored runs "
             "(Fisher's exact test); the outcome changes when either p < 0.05. With many comparisons "
             "about one in "
             "twenty is significant by chance: the Holm columns correct for the "
             f"{m} tests of this table as one family (Fisher tests with no censored run on either "
             'side are left out: they cannot reject), and "after Holm" keeps the family-wise '
             "error rate at 5 %. Where the seeds are common to all choices, a "
             "choice that cannot act on an algorithm gives identical runs (p n/a).", ""]
    lines += _table(["choice", "distribution", level_key, "mean (s)", f"mean {baseline} (s)",
                     "ratio", "p (T90: Welch; log-rank where censored)", "Holm p (T90)",
                     f"censored (choice/{baseline})", "p (censored)",
                     "Holm p (censored)", "changes outcome", "after Holm"], body) + [""]
    if changed:
        lines += ["Choices that change the outcome significantly (uncorrected):", ""]
        lines += [f"- `{ch}`: {', '.join(where)}" for ch, where in changed.items()] + [""]
    if changed_holm:
        lines += ["Choices that change the outcome after Holm's correction:", ""]
        lines += [f"- `{ch}`: {', '.join(where)}" for ch, where in changed_holm.items()] + [""]
    unchanged = [c for c in choices if c not in changed]
    if unchanged:
        lines += ["No significant change: " + ", ".join(f"`{c}`" for c in unchanged) + ".", ""]
    return lines


def _add_restricted(stats, rows, group_by, reference, level_key, cap=None) -> None:
    """Add the censoring-aware figures to each cell's dict, in place.

    ``rmean_t90`` / ``rmean_ci`` (s): mean of min(T90, cap) over all runs, censored ones at
    the cap (:func:`restricted_mean`); ``cap`` (s); ``ref_censored``: censored runs of the
    reference cell the mean was normalised by (None for the reference itself);
    ``norm_rmean``: rmean / the reference's.
    """
    members = dict(group_rows(rows, group_by))
    for s in stats:
        rm = restricted_mean(members[tuple(s.get(k) for k in group_by)], cap)
        s.update(rmean_t90=rm["rmean"], rmean_ci=rm["rmean_ci"], cap=rm["cap"])
    for s in stats:
        ref = next((r for r in stats if r.get(level_key) == reference and r.get("mean_t90") is not None
                    and r["mean_t90"] == s.get("ref_mean_t90")
                    and all(same(r.get(k), s.get(k)) for k in MATCH)), None)
        s["ref_censored"] = ref["n_censored"] if ref is not None and ref is not s else None
        s["norm_rmean"] = (s["rmean_t90"] / ref["rmean_t90"] if ref and ref.get("rmean_t90")
                           and s["rmean_t90"] is not None else None)


def _censored_mark(s) -> bool:
    """Tell whether a cell's normalised mean rests on survivors only (it or its reference censored)."""
    return bool(s.get("n_censored")) or bool(s.get("ref_censored"))


@dataclass(frozen=True)
class _Cells:
    """What every section of a report reads: the rows and their per-cell statistics.

    ``level_key``: the axis whose levels are compared (bars, columns); ``other_axes``: the
    remaining axis columns; ``x_keys``: the columns of one x group (distribution, the world
    size where there are several, the other axes); ``stats``: one dict per cell, normalised
    by ``reference`` within the same distribution and world (T90 in seconds).
    """

    rows: list
    level_key: str
    reference: str
    other_axes: list
    group_by: tuple
    stats: list
    levels: list
    have_ref: bool
    x_keys: tuple

    @classmethod
    def of(cls, rows, definition) -> "_Cells":
        rows = list(rows)
        level_key = _level_key(rows)
        reference = _get(definition, "reference") or "random_walk"
        other_axes = [a for a in axis_columns(rows) if a != level_key and a not in MATCH]
        group_by = ("distribution", "world_size", *other_axes, level_key)
        for key, members in group_rows(rows, group_by):   # one cell of the definition each
            check_one_cell(members, ", ".join(f"{k}={v}" for k, v in zip(group_by, key)))
        stats = normalise(cell_stats(rows, group_by), reference, level_key, MATCH)
        _add_restricted(stats, rows, group_by, reference, level_key, _get(definition, "time_cap"))
        levels = ordered_levels([r.get(level_key) for r in rows])
        worlds = ordered_levels([r.get("world_size") for r in rows])
        x_keys = ("distribution",) + (("world_size",) if len(worlds) > 1 else ()) + tuple(other_axes)
        return cls(rows, level_key, reference, other_axes, group_by, stats, levels,
                   reference in levels, x_keys)


def _header_section(name, cells: _Cells, definition, meta) -> list[str]:
    """Title, description, the run facts of ``meta`` and one paragraph on the cells."""
    lines = [f"# Experiment {name}", ""]
    description = _get(definition, "description")
    if description:
        lines += [str(description).strip(), ""]
    if meta:
        for k, v in meta.items():
            text = v if isinstance(v, (str, int, float)) or v is None else json.dumps(v, default=str)
            lines.append(f"- **{k}**: {text}")
        lines.append("")
    n_cens = sum(s["n_censored"] for s in cells.stats)
    lines += [f"{len(cells.rows)} runs in {len(cells.stats)} cells; level axis `{cells.level_key}`, "
              f"reference level `{cells.reference}`; {n_cens} censored run(s) (excluded from the "
              "means, counted below). T90 in seconds of simulated time; 95 % CI are "
              "t-distribution half-widths over the runs that reached 90 %.", ""]
    return lines


def _cell_table_section(cells: _Cells) -> list[str]:
    """Write "T90 per cell": one row per cell, T90 (s), CI (s) and normalised values."""
    other_axes, level_key = cells.other_axes, cells.level_key
    head = ["distribution", "world (m)", *other_axes, level_key, "n", "reached", "censored",
            "mean T90 (s)", "std (s)", "95 % CI (s)", "normalised", "normalised 95 % CI",
            "mean of min(T90, cap) (s)", "normalised, restricted"]
    body = [[s["distribution"], _world(s["world_size"]), *(s.get(a) for a in other_axes),
             s[level_key], s["n"], s["n_reached"], s["n_censored"], _fmt(s["mean_t90"]),
             _fmt(s["std_t90"]), _fmt(s["ci_t90"]),
             _fmt(s["norm_mean"], 3) + (" *" if _censored_mark(s) and s["norm_mean"] is not None else ""),
             _fmt(s["norm_ci"], 3), _fmt(s["rmean_t90"]), _fmt(s["norm_rmean"], 3)]
            for s in cells.stats]
    lines = ["## T90 per cell", "", "Mean, std and CI are over the runs that reached 90 %; "
             "\\* marks a normalised mean over survivors only (censored runs in the cell or in its "
             "reference). The censoring-aware figure is the mean of min(T90, cap) over every run "
             "(censored runs counted at the time cap: a lower bound of the true mean), and its ratio "
             "to the reference's.", ""]
    return lines + _table(head, body) + [""]


def _wide(cells: _Cells, cell) -> list[list]:
    """Rows of a wide table: one per x group, then ``cell(stats)`` per level ("" if absent)."""
    out, seen = [], []
    for s in cells.stats:
        x = tuple(s.get(k) for k in cells.x_keys)
        if x in seen:
            continue
        seen.append(x)
        row = [_world(v) if k == "world_size" else v for k, v in zip(cells.x_keys, x)]
        for lvl in cells.levels:
            s2 = next((t for t in cells.stats if t[cells.level_key] == lvl
                       and tuple(t.get(k) for k in cells.x_keys) == x), None)
            row.append(cell(s2) if s2 else "")
        out.append(row)
    return out


def _normalised_section(cells: _Cells) -> list[str]:
    """Write "Normalised T90": mean T90 / the reference's mean, ± normalised 95 % CI."""
    lines = ["## Normalised T90", ""]
    if not cells.have_ref:
        return lines + [f"No `{cells.reference}` level in the rows: nothing to normalise by.", ""]
    lines += [f"Mean T90 / mean T90 of `{cells.reference}` in the same distribution and world, "
              "± normalised 95 % CI.", ""]
    if any(_censored_mark(s) for s in cells.stats):
        lines += ["Where runs are censored (in the cell or its reference) the mean is over the "
                  "survivors only and is followed by the censored counts and the restricted ratio "
                  "(mean of min(T90, cap), censored runs at the cap).", ""]
    return lines + _table([*cells.x_keys, *cells.levels], _wide(cells, _normalised_cell)) + [""]


def _normalised_cell(s) -> str:
    """Format "mean ± CI", with the censored counts and the restricted ratio where runs are censored."""
    if s["norm_mean"] is None:
        text = "n/a"
    else:
        text = f"{s['norm_mean']:.3f} ± {_fmt(s['norm_ci'], 3)}"
    if _censored_mark(s):
        ref = f", reference {s['ref_censored']} censored" if s.get("ref_censored") else ""
        text += (f" (survivors; {s['n_censored']}/{s['n']} censored{ref}; "
                 f"restricted {_fmt(s['norm_rmean'], 3)})")
    return text


def _censored_section(cells: _Cells) -> list[str]:
    """Write "Censored runs": censored / total runs per cell."""
    lines = ["## Censored runs", "", "Censored / total runs per cell.", ""]
    return lines + _table([*cells.x_keys, *cells.levels],
                          _wide(cells, lambda s: f"{s['n_censored']}/{s['n']}")) + [""]


def _idealized_section(cells: _Cells, idealized) -> list[str]:
    """Write "Idealized foraging": eq 6 lower bound (s), normalised by the reference's mean."""
    forms = {v.get("form") for v in idealized.values() if isinstance(v, dict)} - {None}
    counts = {(v.get("n_targets"), v.get("n_all")) for v in idealized.values() if isinstance(v, dict)}
    counts = sorted(c for c in counts if c[0] is not None)
    lines = ["## Idealized foraging", "", "Eq 6 lower bound (s) and normalised by the "
             f"`{cells.reference}` mean" + (f" (form `{', '.join(sorted(forms))}`), beside the "
                                            "printed form of eq 6" if forms else "") + ".", ""]
    if counts:
        n_goal, n_all = counts[0]
        lines += [f"N_T in eq 6 is the goal count, {n_goal} targets: the 90 % of the {n_all} that T90 "
                  "measures (`sim_world.rules.goal_count`), so the bound is of the same quantity as "
                  f"T90. The N_T = {n_all} form (every target, as eq 6 reads with the paper's N_T) "
                  "is given beside it.", ""]
    all_cols = bool(counts)
    body = []
    for (d, w), _ in group_rows(cells.rows, MATCH):
        seconds = _ideal(idealized, d, w)
        if seconds is None:
            continue
        printed = _ideal(idealized, d, w, "printed")
        cell = next((s for s in cells.stats if s["distribution"] == d
                     and same(s["world_size"], w) and s.get("ref_mean_t90")), None)
        ref = cell["ref_mean_t90"] if cell else None
        own = bool(cell) and cell.get(cells.level_key) == cells.reference and bool(cell["n_censored"])
        mark = " *" if cell and (cell.get("ref_censored") or own) else ""   # reference over survivors
        row = [d, _world(w), _fmt(seconds), _fmt(seconds / ref, 3) + mark if ref else "n/a",
               _fmt(printed), _fmt(printed / ref, 3) + mark if ref and printed else "n/a"]
        if all_cols:
            every = _ideal(idealized, d, w, "t_min_all")
            every_printed = _ideal(idealized, d, w, "printed_all")
            row += [_fmt(every), _fmt(every / ref, 3) if ref and every else "n/a", _fmt(every_printed)]
        body.append(row)
    head = ["distribution", "world (m)", "T_min (s)", "normalised", "T_min printed (s)", "printed normalised"]
    if all_cols:
        n_goal, n_all = counts[0]
        head = [h.replace("(s)", f"N_T = {n_goal} (s)") if h.startswith("T_min") else h for h in head]
        head += [f"T_min N_T = {n_all} (s)", f"N_T = {n_all} normalised", f"T_min printed N_T = {n_all} (s)"]
    return lines + _table(head, body) + [""]


def _ttest_section(cells: _Cells, definition) -> list[str]:
    """Write "Welch t-tests" of the default pairs and the definition's ``compare`` pairs."""
    levels, other_axes = cells.levels, cells.other_axes
    pairs = [tuple(p) for p in DEFAULT_PAIRS] + [tuple(p) for p in (_get(definition, "compare") or [])]
    pairs = [p for i, p in enumerate(pairs) if p not in pairs[:i]
             and p[0] in levels and p[1] in levels]
    lines = ["## Welch t-tests", ""]
    if not pairs:
        return lines + ["No pair of compared levels (e.g. rep_att vs random_walk) in the rows.", ""]
    lines += ["Welch's t-test (unequal variances, two-sided) on the T90 of the runs that "
              "reached 90 % (n A, n B); where either side has censored runs none is dropped: the "
              "log-rank test (its z in the t column) and restricted mean times to the cap (the "
              "area under the Kaplan-Meier curve) as the means; significant: p < 0.05.", ""]
    match = MATCH + tuple(other_axes)
    body = []
    for a, b in pairs:
        for c in compare(cells.rows, a, b, cells.level_key, match):
            body.append([a, b, c["distribution"], _world(c["world_size"]),
                         *(c.get(k) for k in other_axes), c["n_a"], c["n_b"], f"{c['c_a']}/{c['c_b']}",
                         c["basis"], _fmt(c["mean_a"]), _fmt(c["mean_b"]), c["test"],
                         _fmt(c["t"], 3), _fmt_p(c["p"]), "yes" if c["significant"] else "no"])
    return lines + _table(["A", "B", "distribution", "world (m)", *other_axes, "n A", "n B",
                           "censored A/B", "means of", "mean A (s)", "mean B (s)", "test", "t (z)", "p",
                           "significant"], body) + [""]


def _figures_section(name, cells: _Cells, idealized, out_dir: Path) -> tuple[list[str], list[Path]]:
    """Draw the bar figure, the queue figure (a Q axis) and the survival figure (a censored run).

    Returns the "Figures" lines and the written PNG and SVG paths.
    """
    figures = []
    title = f"{name}: T90" + (f" normalised by {cells.reference}" if cells.have_ref else " (s)")
    fig = _bar_figure(cells.stats, cells.level_key, cells.x_keys, cells.levels, idealized,
                      cells.have_ref, title)
    figures.append(("T90 per distribution and level, 95 % CI", _save(fig, out_dir, f"{name}_bars")))
    if _queue_rows(cells.rows, cells.level_key) is not None:
        fig = _queue_figure(cells.rows, cells.level_key, cells.reference, f"{name}: T90 vs queue size")
        figures.append(("T90 vs queue size Q, with reference levels",
                        _save(fig, out_dir, f"{name}_queue")))
    fig = survival_figure(cells.rows, cells.level_key, cells.levels, cells.x_keys,
                          f"{name}: Kaplan-Meier curves of T90")
    if fig is not None:
        figures.append(("Kaplan-Meier curves of T90 (the share of runs not yet at 90 %) in every group "
                        "with a censored run", _save(fig, out_dir, f"{name}_survival")))
    lines, written = ["## Figures", ""], []
    for caption, (png, svg) in figures:
        lines += [f"![{caption}]({png.name})", "", f"{caption}: `{png.name}`, vector `{svg.name}` "
                  f"([SVG]({svg.name})).", ""]
        written += [png, svg]
    return lines, written


def _write_cell_stats(cells: _Cells, out_dir: Path) -> tuple[list[str], Path]:
    """Write ``cell_stats.csv`` (the per-cell table, unrounded); the "Files" lines and its path."""
    stats_csv = out_dir / "cell_stats.csv"
    keys = list(cells.stats[0]) if cells.stats else list(cells.group_by)
    with stats_csv.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows({k: ("" if s.get(k) is None else s.get(k)) for k in keys} for s in cells.stats)
    return ["## Files", "", f"- `{stats_csv.name}`: the per-cell table above, unrounded.", ""], stats_csv


def write_report(name, rows, out_dir, definition=None, idealized=None, meta=None) -> list[Path]:
    """Write REPORT.md, cell_stats.csv and the figures (PNG + SVG) into ``out_dir``.

    ``rows``: results.csv rows (strings); ``definition``: an Experiment or a dict
    (description, reference, compare, figure); ``idealized``: {(distribution,
    world_size): T_min in seconds}; ``meta``: run facts printed at the top.
    Returns the written paths (REPORT.md first).
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    cells = _Cells.of(rows, definition)
    lines = (_header_section(name, cells, definition, meta) + _cell_table_section(cells)
             + _normalised_section(cells) + _censored_section(cells))
    if idealized:
        lines += _idealized_section(cells, idealized)
    lines += _ttest_section(cells, definition)
    if "platform" in cells.other_axes:
        pairs = [tuple(p) for p in (_get(definition, "compare") or DEFAULT_PAIRS)]
        lines += platform_section(cells.rows, cells.level_key,
                                  [p for p in pairs if p[0] in cells.levels and p[1] in cells.levels])
    if "choice" in cells.other_axes:
        lines += choice_effects(cells.rows, cells.level_key)
    figure_lines, written = _figures_section(name, cells, idealized, out_dir)
    files_lines, stats_csv = _write_cell_stats(cells, out_dir)
    lines += figure_lines + files_lines
    report = out_dir / "REPORT.md"
    report.write_text("\n".join(lines))
    return [report] + written + [stats_csv]
