"""Paper-style figures of the reproduction report, one per experiment (issue 32 item 8).

Laid out like the paper's: per distribution, each algorithm's T90 normalised by Random
Walk's (the ratio of mean T90, 95 % CI by the delta method; restricted means where a cell
has a censored run, :func:`reproduction_checks.compare_pair`), with the numbers the
paper's text quotes marked where it quotes one (C3's 17.77 % and 17.96 % over the Global
Detector, C5's 52.27 % and 10.38 % less time than Random Walk and its 39.30 % bound).
Experiment 5 has no T90: its figure is the fraction of time within 1 m of the source
per algorithm and platform.  Experiment 2's figure is C4's queue figure
(:func:`reproduction_figures.queue_figure`).

Each figure is drawn again by one command, printed under it in the report
(:mod:`.draw`: ``python -m repatt_ros.tools.experiments.reproduction.draw NAME``), which
reads only the committed tables; ``repatt-experiments reproduce`` draws them all.
"""
from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure
import numpy as np

from repatt_ros.tools.experiments.reports.bands import within_test
from repatt_ros.tools.experiments.reproduction import claims as rc
from repatt_ros.tools.experiments.reproduction.checks import compare_pair, select

#: the algorithms of each T90 experiment's figure, as selectors of :data:`claims.ALGORITHMS`
EXP1_ALGS = ("repeller", "selective_repulsion", "selective_attraction", "rep_att", "global_detector")
SOUND_ALGS = ("rep_att_noiseless", "rep_att_noisy_q40")
COLOURS = ("#8c510a", "#d8b365", "#5ab4ac", "#2166ac", "#636363")


def _normalised(rows, dist, world, alg, rw="random_walk"):
    """(ratio, lo, hi) of ``alg``'s T90 over Random Walk's on ``dist``, or None."""
    where = {"distribution": dist, "world_size": world}
    pair = compare_pair(select(rows, where, rc.ALGORITHMS[alg]), select(rows, where, rc.ALGORITHMS[rw]))
    return None if pair is None else (pair.ratio["ratio"], pair.ratio["lo"], pair.ratio["hi"])


def _bars(ax, rows, algs, world, rw="random_walk"):
    """Draw grouped bars per distribution; return {(dist, alg): (x, ratio)}."""
    width = 0.8 / len(algs)
    at = {}
    for j, alg in enumerate(algs):
        xs, ys, lo, hi = [], [], [], []
        for i, d in enumerate(rc.PAPER_DISTRIBUTIONS):
            r = _normalised(rows, d, world, alg, rw)
            if r is None:
                continue
            x = i + (j - (len(algs) - 1) / 2) * width
            xs.append(x)
            ys.append(r[0])
            lo.append(r[0] - r[1])
            hi.append(r[2] - r[0])
            at[(d, alg)] = (x, r[0])
        ax.bar(xs, ys, width * 0.92, yerr=[lo, hi], capsize=2, color=COLOURS[j % len(COLOURS)],
               edgecolor="black", linewidth=0.4, label=rc.NAMES.get(alg, alg), error_kw={"lw": 0.8})
    ax.axhline(1.0, color="0.2", ls="--", lw=0.9, label="Random Walk")
    ax.set_xticks(range(len(rc.PAPER_DISTRIBUTIONS)), [rc.DIST_NAMES[d] for d in rc.PAPER_DISTRIBUTIONS])
    ax.set_ylabel("T90 / Random Walk T90 (95 % CI)")
    return at


def _mark(ax, x, y, text, first):
    ax.plot([x], [y], marker="*", ms=11, color="#d73027", ls="none", zorder=5,
            label="the paper's number" if first else None)
    ax.annotate(text, (x, y), textcoords="offset points", xytext=(4, 5), fontsize=6.5, color="#d73027")


def exp1_figure(rows, paper_c3):
    """Exp 1: every algorithm over Random Walk per distribution; C3's numbers over the Global Detector."""
    fig = Figure(figsize=(9.0, 4.6), layout="constrained")
    ax = fig.add_subplot()
    at = _bars(ax, rows, EXP1_ALGS, 50)
    first = True
    for d in ("two_clusters", "four_clusters"):
        if d in paper_c3 and (d, "global_detector") in at and (d, "rep_att") in at:
            x = at[(d, "rep_att")][0]
            y = at[(d, "global_detector")][1] * (1 + paper_c3[d] / 100.0)
            _mark(ax, x, y, f"GD +{paper_c3[d]:.2f} %", first)
            first = False
    ax.set_title("Experiment 1 (idealised communication, 50 m): T90 over Random Walk's\n"
                 "the paper (stars): Rep-Att +17.77 % / +17.96 % over the Global Detector (C3)", fontsize=9)
    ax.legend(fontsize=7, ncol=4, loc="upper left", frameon=False)
    return fig


def sound_figure(rows, world, paper_c5=None):
    """Exp 3 (50 m) or exp 4 (100 m): noiseless Q1 and noisy Q40 over Random Walk; C5's numbers at 50 m."""
    fig = Figure(figsize=(8.0, 4.4), layout="constrained")
    ax = fig.add_subplot()
    at = _bars(ax, rows, SOUND_ALGS, world, "random_walk_sound")
    quoted = []
    if paper_c5:
        for d, key in (("one_cluster", "beats_rw_one_cluster"), ("uniform", "beats_rw_uniform")):
            if (d, "rep_att_noisy_q40") in at and key in paper_c5:
                quoted.append((at[(d, "rep_att_noisy_q40")][0], 1 - paper_c5[key] / 100.0,
                               f"{paper_c5[key]:.2f} % less"))
        bound = paper_c5.get("worse_than_noiseless_max")
        if bound is not None and ("one_cluster", "rep_att_noiseless") in at:
            quoted.append((at[("one_cluster", "rep_att_noisy_q40")][0],
                           at[("one_cluster", "rep_att_noiseless")][1] * (1 + bound / 100.0),
                           f"noiseless +{bound:.2f} % (at most)"))
    for k, (x, y, text) in enumerate(quoted):
        _mark(ax, x, y, text, k == 0)
    exp = "3, realistic sound" if world == 50 else "4, realistic sound, the large world"
    note = ("the paper (stars): noisy Q40 52.27 % / 10.38 % less time than Random Walk, at most 39.30 % "
            "over noiseless (C5)" if quoted else "the paper's text quotes no number here (C6)")
    ax.set_title(f"Experiment {exp} ({world:g} m): T90 over Random Walk's\n{note}", fontsize=9)
    ax.legend(fontsize=7, ncol=4, loc="upper left", frameon=False)
    return fig


def exp5_figure(engine_rows, ros_rows):
    """Exp 5: the fraction of time within 1 m of the source, Rep-Att and Random Walk, per platform."""
    fig = Figure(figsize=(6.0, 4.2), layout="constrained")
    ax = fig.add_subplot()
    platforms = [(n, rows) for n, rows in (("fast engine", engine_rows), ("ROS 2 + pybullet", ros_rows))
                 if rows]
    for i, (name, rows) in enumerate(platforms):
        r = within_test(rows, "rep_att", "random_walk", 1.0)
        for j, (alg, mean, n) in enumerate((("random_walk", r["mean_b"], r["n_b"]),
                                            ("rep_att", r["mean_a"], r["n_a"]))):
            cols = [c for c in rows[0] if c.startswith("time_") and not c.startswith("time_gt")
                    and not c.startswith("time_1")]
            vals = np.array([sum(float(x[c]) for c in cols) for x in rows if x["algorithm"] == alg])
            half = 1.96 * vals.std(ddof=1) / np.sqrt(vals.size) if vals.size > 1 else 0.0
            ax.bar(i + (j - 0.5) * 0.38, mean, 0.35, yerr=half, capsize=3, color=COLOURS[3 if j else 4],
                   edgecolor="black", linewidth=0.4, label=rc.NAMES[alg] if i == 0 else None)
        ax.annotate(f"p = {r['p_two_sided']:.2g}", (i, max(r["mean_a"], r["mean_b"]) + 0.05), ha="center",
                    fontsize=7)
    ax.set_xticks(range(len(platforms)), [n for n, _ in platforms])
    ax.set_ylabel("fraction of time within 1 m of the source (95 % CI)")
    ax.set_ylim(0, 1)
    ax.set_title("Experiment 5 (one robot, a static source): the paper quotes no number (C7)", fontsize=9)
    ax.legend(fontsize=7, frameon=False)
    return fig


#: figure name -> (caption, the tables it reads)
FIGURES = {
    "exp1_idealised": ("Experiment 1 as the paper lays it out: every algorithm's T90 over Random Walk's per "
                       "distribution (95 % CI), C3's numbers marked", (rc.EXP1,)),
    "exp3_realistic_sound": ("Experiment 3 as the paper lays it out: noiseless Q1 and noisy Q40 over Random "
                             "Walk per distribution (95 % CI), C5's numbers marked", (rc.EXP3,)),
    "exp4_large_world": ("Experiment 4 as the paper lays it out: the same at 100 m (95 % CI)", (rc.EXP4,)),
    "exp5_source_localisation": ("Experiment 5: the time within 1 m of the source per algorithm and platform "
                                 "(95 % CI)", (rc.EXP5, rc.EXP5_ROS)),
}


def figure_of(name, tables, paper):
    """Return the Figure ``name`` of :data:`FIGURES` from ``tables``, or None without its tables.

    ``paper``: {claim id: its ``paper`` numbers} of ``config/claims.yaml``.
    """
    need = FIGURES[name][1]
    if tables.get(need[0]) is None:
        return None
    if name == "exp1_idealised":
        return exp1_figure(tables[rc.EXP1], paper.get("C3") or {})
    if name == "exp3_realistic_sound":
        return sound_figure(tables[rc.EXP3], 50, paper.get("C5") or {})
    if name == "exp4_large_world":
        return sound_figure(tables[rc.EXP4], 100)
    return exp5_figure(tables[rc.EXP5], tables.get(rc.EXP5_ROS))


def draw(tables, paper, fig_dir: Path, save, names=None, draw_them=True):
    """Draw the figures ``names`` (default all) into ``fig_dir`` by ``save(figure, path)``.

    Returns ([(name, caption, path)], [written paths]); a figure without its table is left out.
    """
    out, written = [], []
    for name in names or FIGURES:
        if tables.get(FIGURES[name][1][0]) is None:
            continue
        path = Path(fig_dir) / f"paper_{name}.png"
        if draw_them:
            written.append(save(figure_of(name, tables, paper), path))
        out.append((name, FIGURES[name][0], path))
    return out, written
