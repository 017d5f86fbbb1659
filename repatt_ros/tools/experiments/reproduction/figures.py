"""Figures and per-claim tables of the reproduction report (reports/REPRODUCTION.md).

- ``reproduction/c4_queue.png``: exp 2's noisy Rep-Att T90 / Random Walk T90 against the
  queue size Q (95 % CI, delta method), Random Walk and noiseless Rep-Att as lines, and
  the paper's marks (Q = 1 about 5x, Q = 40 best);
- ``reproduction/effects.png``: every check's ratio with its 95 % CI on a log axis (a
  forest plot), coloured by outcome, with the paper's number where it quotes one;
- ``reproduction/censored_km_NAME.png``: Kaplan-Meier curves (the share of runs not yet
  at 90 % against time) of every cell of a sensitivity table NAME with censored runs,
  beside the default's;
- ``reproduction/paper_EXP.png``: one figure per experiment laid out like the paper's
  (:mod:`.paper_figures`).

Each is drawn again alone by the command the report prints under it (:mod:`.draw`).

Figures use matplotlib's object API (Agg canvas) and carry no date, like the report.
"""
from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure
from matplotlib.ticker import NullFormatter

from repatt_ros.tools.experiments.reproduction import claims as rc
from repatt_ros.tools.experiments.reproduction import paper_figures
from repatt_ros.tools.experiments.reproduction.checks import (compare_pair, evaluate, fmt, fmt_p, md_table,
                                                              NOT_DECIDABLE, select)
from repatt_ros.tools.experiments.stats import survival
from repatt_ros.tools.experiments.stats.summary import (
    q_value, ratio_ci, reached_t90, restricted_mean, summarise, welch_test)

COLOURS = {"holds": "#1a9850", "differs": "#fdae61", "no difference": "#9970ab", "not shown": "#878787",
           NOT_DECIDABLE: "#c7c7c7", "opposite": "#d73027"}
#: the module whose ``python -m`` draws one figure (:mod:`.draw`; named here, not imported: it imports this)
DRAW = "repatt_ros.tools.experiments.reproduction.draw"


def _save(fig, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130, metadata={"Software": None})
    return path


def _ratio_cell(a, b) -> str:
    """Format "r (lo to hi), p" of mean T90 a / b, or "n/a"."""
    r, w = ratio_ci(a, b), welch_test(a, b)
    if r is None or w is None:
        return "n/a"
    return f"{fmt(r['ratio'])} ({fmt(r['lo'])} to {fmt(r['hi'])}), p = {fmt_p(w['p'])}"


def _t90(rows, dist, name, world=50):
    return reached_t90(select(rows, {"distribution": dist, "world_size": world}, rc.ALGORITHMS[name]))


# --------------------------------------------------------------------------- tables
def c1_lines(result) -> list[str]:
    """Largest p of each part (of the difference, Welch) against the paper's largest p (0.028)."""
    lines = []
    for name, checks in result["parts"]:
        ps = [(c.p_difference if c.p_difference is not None else c.p, c.label) for c in checks
              if c.p is not None]
        if ps:
            p, label = max(ps)
            lines.append(f"Largest p {name}: {fmt_p(p)} ({label.split(':')[0]}); the paper's: "
                         f"{result['paper']['largest_p']}.")
    return lines + [""] if lines else []


def c2_lines(tables) -> list[str]:
    """Tabulate the four gains of exp 1 per distribution: each behaviour added and alone."""
    rows = tables.get(rc.EXP1)
    if rows is None:
        return ["exp1_idealised not yet run.", ""]
    body = []
    for d in rc.PAPER_DISTRIBUTIONS:
        t = {n: _t90(rows, d, n) for n in ("random_walk", "selective_repulsion", "selective_attraction",
                                           "rep_att")}
        body.append([rc.DIST_NAMES[d], _ratio_cell(t["selective_attraction"], t["rep_att"]),
                     _ratio_cell(t["selective_repulsion"], t["rep_att"]),
                     _ratio_cell(t["random_walk"], t["selective_repulsion"]),
                     _ratio_cell(t["random_walk"], t["selective_attraction"])])
    head = ["distribution", "repulsion added to attraction (Sel. Attraction / Rep-Att)",
            "attraction added to repulsion (Sel. Repulsion / Rep-Att)",
            "repulsion alone (Random Walk / Sel. Repulsion)",
            "attraction alone (Random Walk / Sel. Attraction)"]
    return (["Gains (time ratios above 1: the behaviour saves time; Welch p of the two T90 samples):", ""]
            + md_table(head, body) + [""])


def _queue_stats(rows):
    """[(Q, rows)] of exp 2's noisy Rep-Att cells, by Q ascending."""
    noisy = select(rows, sel={"variant": "rep_att", "comm": "noisy_sound"})
    qs = sorted({q_value(r["queue"]) for r in noisy})
    return [(q, [r for r in noisy if q_value(r["queue"]) == q]) for q in qs]


def c4_lines(tables) -> list[str]:
    """Exp 2 per Q: runs, censored, mean T90 of the reached runs, normalised, restricted mean."""
    rows = tables.get(rc.EXP2)
    if rows is None:
        return ["exp2_noise_queue not yet run.", ""]
    rw = select(rows, sel=rc.ALGORITHMS["random_walk_sound"])
    cells = [("Random Walk", rw), ("noiseless Q1", select(rows, sel=rc.ALGORITHMS["rep_att_noiseless"]))]
    cells += [(f"noisy Q{q:g}", members) for q, members in _queue_stats(rows)]
    body = []
    for label, members in cells:
        s, rm = summarise(members), restricted_mean(members)
        r = ratio_ci(reached_t90(members), reached_t90(rw))
        body.append([label, s["n"], s["n_censored"], fmt(s["mean_t90"], 1),
                     f"{fmt(r['ratio'])} ({fmt(r['lo'])} to {fmt(r['hi'])})" if r else "n/a",
                     (f"{fmt(rm['rmean'], 1)} (cap {fmt(rm['cap'], 0)})" if rm["cap"]
                      else fmt(rm["rmean"], 1))])
    head = ["cell", "runs", "censored", "mean T90 of reached runs (s)", "/ Random Walk (95 % CI)",
            "mean of min(T90, cap) (s)"]
    return ["exp 2 per queue size (the figure `reproduction/c4_queue.png` draws the ratio column):", ""] + \
        md_table(head, body) + [""]


def c6_lines(tables) -> list[str]:
    """Tabulate the advantage Random Walk / Rep-Att per distribution at 50 m (exp 3) and 100 m (exp 4)."""
    e3, e4 = tables.get(rc.EXP3), tables.get(rc.EXP4)
    if e3 is None or e4 is None:
        return ["exp3 or exp4 not yet run.", ""]
    body = []
    for d in rc.PAPER_DISTRIBUTIONS:
        row = [rc.DIST_NAMES[d]]
        for alg in ("rep_att_noiseless", "rep_att_noisy_q40"):
            for rows, world in ((e3, 50), (e4, 100)):
                r = ratio_ci(_t90(rows, d, "random_walk_sound", world), _t90(rows, d, alg, world))
                row.append(f"{fmt(r['ratio'], 2)} ({fmt(r['lo'], 2)} to {fmt(r['hi'], 2)})" if r else "n/a")
        body.append(row)
    head = ["distribution", "noiseless Q1, 50 m", "noiseless Q1, 100 m", "noisy Q40, 50 m",
            "noisy Q40, 100 m"]
    return (["Advantage Random Walk T90 / Rep-Att T90 (above 1: Rep-Att faster; the paper expects no "
             "growth on uniform, shown here but not a check):", ""] + md_table(head, body) + [""])


#: the three Rep-Att cells of the sensitivity study that separate the filter from the noise
FILTER_CELLS = {"noisy40": {"variant": "rep_att", "comm": "noisy_sound", "queue": 40, "choice": "default"},
                "free40": {"variant": "rep_att", "comm": "sound", "queue": 40},
                "free1": {"variant": "rep_att", "comm": "sound", "queue": 1}}


def filter_costs(extras) -> dict:
    """{distribution: {"filter", "noise", "both"}: Pair or None} of the sensitivity study (50 m).

    filter: noise-free Q40 / noise-free Q1 (the delay of averaging 40 readings); noise:
    noisy Q40 / noise-free Q40; both: noisy Q40 / noise-free Q1
    (:func:`reproduction_checks.compare_pair`: censored runs kept).  Empty without the study.
    """
    found = (extras or {}).get("sensitivity")
    if not found:
        return {}
    rows = found[1]
    out = {}
    for d in rc.PAPER_DISTRIBUTIONS:
        side = {k: select(rows, {"distribution": d}, v) for k, v in FILTER_CELLS.items()}
        if len(side["free40"]) < 2 or len(side["free1"]) < 2:
            continue
        out[d] = {"filter": compare_pair(side["free40"], side["free1"]),
                  "noise": compare_pair(side["noisy40"], side["free40"]) if side["noisy40"] else None,
                  "both": compare_pair(side["noisy40"], side["free1"]) if side["noisy40"] else None}
    return out


def _pair_cell(pair) -> str:
    if pair is None:
        return "n/a"
    r = pair.ratio
    return f"{fmt(r['ratio'])} ({fmt(r['lo'])} to {fmt(r['hi'])}), p = {fmt_p(pair.faster[0])}"


def filter_lines(extras) -> list[str]:
    """Tabulate the filter's effect apart from the noise's (sensitivity study, Rep-Att, 50 m).

    Noisy Q = 40 (the default choice), noise-free Q = 40 and noise-free Q = 1 per
    distribution, as ratios with 95 % CI and p (:func:`filter_costs`).
    """
    found = (extras or {}).get("sensitivity")
    if not found:
        return ["The filter apart from the noise (noise-free Q = 40 against noise-free Q = 1): the "
                "sensitivity study `sens_choices` is not yet run.", ""]
    costs = filter_costs(extras)
    if not costs:
        return [f"The filter apart from the noise: `{found[0]}` has no noise-free Q = 40 and Q = 1 runs.", ""]
    body = [[rc.DIST_NAMES[d], _pair_cell(c["filter"]), _pair_cell(c["noise"]), _pair_cell(c["both"])]
            for d, c in costs.items()]
    head = ["distribution", "the filter alone (noise-free Q40 / noise-free Q1)",
            "the noise at Q = 40 (noisy Q40 / noise-free Q40)", "both (noisy Q40 / noise-free Q1)"]
    return ([f"The filter apart from the noise (`{found[0]}`, Rep-Att, ratios of mean T90 with 95 % CI "
             "and the two-sided p; above 1: slower):", ""] + md_table(head, body) + [""])


def other_reading_lines(result, tables) -> list[str]:
    """C5's bound under both readings of "at most 39.30 % worse" (the headline uses the first).

    First: 100 (T_noisy / T_noiseless - 1) <= 39.30, a bound 1.393 on the ratio; second:
    100 (1 - T_noiseless / T_noisy) <= 39.30, a bound 1 / (1 - 0.393) = 1.647 on it.
    """
    bound = result["paper"]["worse_than_noiseless_max"] / 100.0
    body = []
    for d in rc.PAPER_DISTRIBUTIONS:
        spec = rc.pair("ratio_bound", rc.EXP3, d, "rep_att_noisy_q40", "rep_att_noiseless", paper=1 + bound)
        first = evaluate(spec, tables)
        if first.outcome == "untested":
            continue
        second = evaluate(dict(spec, paper=1.0 / (1.0 - bound)), tables)
        body.append([rc.DIST_NAMES[d], first.project, f"{first.outcome} ({first.test})",
                     f"{second.outcome} ({second.test})"])
    if not body:
        return []
    head = ["distribution", "noisy Q40 / noiseless Q1 (95 % CI)",
            f"T_noisy / T_noiseless - 1 <= {100 * bound:.2f} % (ratio <= {1 + bound:.3f}; the headline)",
            f"1 - T_noiseless / T_noisy <= {100 * bound:.2f} % (ratio <= {1 / (1 - bound):.3f})"]
    return (['The bound "at most 39.30 % worse than noiseless" under both readings:', ""]
            + md_table(head, body) + [""])


def extra_sections(results, tables, extras=None) -> dict:
    """Return {claim id: extra markdown lines} printed after the claim's evidence."""
    by_id = {r["id"]: r for r in results}
    out = {"C2": c2_lines(tables), "C4": c4_lines(tables), "C6": c6_lines(tables) + filter_lines(extras)}
    if "C5" in by_id:
        out["C5"] = other_reading_lines(by_id["C5"], tables) + filter_lines(extras)
    if "C1" in by_id:
        out["C1"] = c1_lines(by_id["C1"])
    return out


# --------------------------------------------------------------------------- figures
def queue_figure(rows, paper_q1=5.0):
    """Noisy Rep-Att T90 / Random Walk T90 vs Q with the paper's marks (exp 2 rows)."""
    rw = reached_t90(select(rows, sel=rc.ALGORITHMS["random_walk_sound"]))
    pts = []
    for q, members in _queue_stats(rows):
        r = ratio_ci(reached_t90(members), rw)
        if r:
            pts.append((q, r["ratio"], r["ratio"] - r["lo"], r["hi"] - r["ratio"],
                        summarise(members)["n_censored"]))
    fig = Figure(figsize=(7.5, 4.5), layout="constrained")
    ax = fig.add_subplot()
    ax.errorbar([p[0] for p in pts], [p[1] for p in pts], yerr=[[p[2] for p in pts], [p[3] for p in pts]],
                marker="o", capsize=3, color="#2166ac", label="noisy Rep-Att (this project, 95 % CI)")
    for q, y, _, _, cens in pts:
        if cens:
            ax.annotate(f"{cens} censored", (q, y), textcoords="offset points", xytext=(4, 6), fontsize=7)
    ax.axhline(1.0, color="0.3", ls="--", lw=1, label="Random Walk")
    noiseless = ratio_ci(reached_t90(select(rows, sel=rc.ALGORITHMS["rep_att_noiseless"])), rw)
    if noiseless:
        ax.axhline(noiseless["ratio"], color="#1a9850", ls=":", lw=1.2, label="noiseless Rep-Att (Q = 1)")
    ax.plot([1], [paper_q1], marker="*", ms=14, color="#d73027", ls="none",
            label=f"paper: Q = 1 about {paper_q1:g}x Random Walk")
    ax.axvline(40, color="#d73027", ls=(0, (2, 3)), lw=0.9, label="paper: Q = 40 best")
    ax.set_xscale("log")
    ax.set_xticks([p[0] for p in pts], [f"{p[0]:g}" for p in pts])
    ax.set_xlabel("queue size Q (readings, 40 Hz)")
    ax.set_ylabel("T90 / Random Walk T90")
    ax.set_ylim(0, max(paper_q1, max(p[1] + p[3] for p in pts)) * 1.1)
    ax.set_title("C4 (exp 2, two clusters): noisy Rep-Att against the queue size Q", fontsize=10)
    ax.legend(fontsize=7, loc="upper center", frameon=False)
    return fig


def effects_figure(results):
    """Forest plot: each check's ratio (log axis) with its 95 % CI, coloured by outcome."""
    items = [(r["id"], c) for r in results for _, checks in r["parts"] for c in checks if c.effect]
    fig = Figure(figsize=(8.5, 0.22 * len(items) + 1.4), layout="constrained")
    ax = fig.add_subplot()
    for i, (cid, c) in enumerate(items):
        y = len(items) - 1 - i
        est, lo, hi = c.effect
        ax.errorbar([est], [y], xerr=[[est - lo], [hi - est]], fmt="o", ms=4, capsize=2,
                    color=COLOURS.get(c.outcome, "k"))
        if c.paper_effect:
            ax.plot([c.paper_effect], [y], marker="x", color="k", ms=6, ls="none")
    ax.axvline(1.0, color="0.5", lw=0.8)
    ax.set_xscale("log")
    ticks = [t for t in (0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0)
             if min(c.effect[1] for _, c in items) / 2 <= t <= max(c.effect[2] for _, c in items) * 2]
    ax.set_xticks(ticks, [f"{t:g}" for t in ticks])
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_yticks(range(len(items)), [f"{cid} {c.label}" for cid, c in reversed(items)], fontsize=6.5)
    ax.set_xlabel("ratio (mean T90 a / b; for growth checks the ratio of two ratios), 95 % CI")
    handles = [ax.plot([], [], "o", color=col, label=o)[0] for o, col in COLOURS.items()]
    handles.append(ax.plot([], [], "x", color="k", label="paper's number")[0])
    ax.legend(handles=handles, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    ax.set_title("Every check of the claims: the project's ratio and the paper's number", fontsize=10)
    return fig


def censored_cells(rows) -> list[tuple[str, str, list[str]]]:
    """[(distribution, algorithm, [choices with a censored run])] of a sensitivity table, in order."""
    found = {}
    for r in rows:
        if str(r.get("censored", "")).strip().lower() == "true":
            found.setdefault((r["distribution"], r["algorithm"]), set()).add(r.get("choice", "default"))
    order = {d: i for i, d in enumerate(rc.PAPER_DISTRIBUTIONS)}
    keys = sorted(found, key=lambda k: (order.get(k[0], 99), k[1]))
    return [(d, a, sorted(found[(d, a)])) for d, a in keys]


def censored_figure(rows, name="sens_choices"):
    """Draw Kaplan-Meier curves of T90 per sensitivity cell with censored runs and its default (or None)."""
    cells = censored_cells(rows)
    if not cells:
        return None
    dists = list(dict.fromkeys(d for d, _, _ in cells))
    algs = list(dict.fromkeys(a for _, a, _ in cells))
    fig = Figure(figsize=(4.0 * len(algs), 2.6 * len(dists) + 0.6), layout="constrained")
    axes = fig.subplots(len(dists), len(algs), squeeze=False, sharex=True)
    for d, a, choices in cells:
        ax = axes[dists.index(d)][algs.index(a)]
        for choice in ["default", *choices]:
            members = [r for r in rows if r["distribution"] == d and r["algorithm"] == a
                       and r.get("choice", "default") == choice]
            if not members:
                continue
            t, reached = survival.observations(members)
            xs, ys = survival.kaplan_meier(t, reached)
            n_cens = int((~reached).sum())
            ax.step([0.0, *xs], [1.0, *ys], where="post", lw=1.2,
                    label=f"{choice} ({n_cens} of {t.size} censored)")
            if n_cens:
                ax.axvline(float(t[~reached].max()), color="0.6", ls=":", lw=0.8)
        ax.set_title(f"{rc.DIST_NAMES.get(d, d)}, {rc.NAMES.get(a, a)}", fontsize=9)
        ax.set_ylim(-0.02, 1.02)
        ax.legend(fontsize=6.5, frameon=False, loc="right")
    for ax in axes[-1]:
        ax.set_xlabel("time (s, simulated); dotted: the cap")
    for row in axes:
        row[0].set_ylabel("share of runs not at 90 %")
    fig.suptitle(f"Censored runs kept: Kaplan-Meier curves of T90 ({name})", fontsize=10)
    return fig


def draw_figures(results, tables, fig_dir: Path, report_dir: Path, draw=True, extras=None, only=None,
                 claims=None):
    """Draw the figures into ``fig_dir`` (only list them unless ``draw``; only those named in ``only``).

    ``only``: figure names (file stems, e.g. ``paper_exp1_idealised``), None for all;
    ``claims``: ``config/claims.yaml``'s claims (the paper's numbers the paper-style figures
    mark; default: each result's ``paper``).  Returns ([(caption, path relative to
    report_dir, the command that draws it alone)], [written paths]).
    """
    fig_dir = Path(fig_dir)
    figs, written = [], []

    def wanted(p):
        return only is None or p.stem in only

    paper_q1 = next((r["paper"].get("q1_ratio") for r in results if r["id"] == "C4"), 5.0)
    if tables.get(rc.EXP2) is not None and _queue_stats(tables[rc.EXP2]):
        p = fig_dir / "c4_queue.png"
        if wanted(p):
            if draw:
                written.append(_save(queue_figure(tables[rc.EXP2], paper_q1), p))
            figs.append(("C4: noisy Rep-Att T90 / Random Walk T90 against Q, with the paper's marks "
                         "(experiment 2 as the paper lays it out)", p))
    paper = {cid: (c.get("paper") or {}) for cid, c in (claims or {}).items()} or \
        {r["id"]: r.get("paper") or {} for r in results}
    names = [n for n in paper_figures.FIGURES if wanted(fig_dir / f"paper_{n}.png")]
    if names:
        drawn, more = paper_figures.draw(tables, paper, fig_dir, _save, names, draw_them=draw)
        figs += [(caption, p) for _, caption, p in drawn]
        written += more
    if any(c.effect for r in results for _, checks in r["parts"] for c in checks):
        p = fig_dir / "effects.png"
        if wanted(p):
            if draw:
                written.append(_save(effects_figure(results), p))
            figs.append(("Every check's ratio with its 95 % CI, coloured by outcome (x: the paper's number)",
                         p))
    for found in (extras or {}).values():
        if not found or found[0] == "precision" or not censored_cells(found[1]):
            continue
        p = fig_dir / f"censored_km_{found[0]}.png"
        if wanted(p):
            if draw:
                written.append(_save(censored_figure(found[1], found[0]), p))
            figs.append((f"Kaplan-Meier curves of every `{found[0]}` cell with censored runs, beside the "
                         "default's", p))
    listed = [(cap, p.relative_to(report_dir).as_posix(), f"python -m {DRAW} {p.stem}") for cap, p in figs]
    return listed, written
