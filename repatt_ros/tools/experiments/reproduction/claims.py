"""The checks of each of the paper's claims C1 ... C8, as specs of :mod:`reproduction_checks`.

Each builder takes the claim's paper numbers and the bands of the numbers it judges
(``paper`` of ``config/claims.yaml`` and ``rules.bands`` there, both keyed by the number's
name: a band is a relative band, or ``{"tolerance": ..., "band_on": the quantity}``; a
number without one uses :data:`reproduction_checks.TOLERANCE` on the quantity the check
shows) and returns the claim's parts, ``[(part name, [check spec, ...])]``.  A bound and
a value of the same number take the same band (issue 32 item 3).  The algorithms are
picked by selectors on the standard columns (see :data:`ALGORITHMS`), the experiments by
the names of their committed tables (``reports/NAME/results.csv``).  Times are T90 in
seconds; the worlds are 50 m and 100 m squares, the distributions the paper's five
(:data:`sim_world.layouts.PAPER_DISTRIBUTIONS`, not the layout registry: a registered
layout is no part of the paper's claims).
"""
from __future__ import annotations

from sim_world.layouts import PAPER_DISTRIBUTIONS

EXP1, EXP2, EXP3, EXP4 = "exp1_idealised", "exp2_noise_queue", "exp3_realistic_sound", "exp4_large_world"
EXP5, EXP5_ROS = "exp5_source_localisation", "exp5_ros"

#: Selectors of the compared algorithms (columns of every results.csv row).
ALGORITHMS = {
    "random_walk": {"variant": "random_walk"},          # hears nothing: any comm
    "repeller": {"variant": "repeller", "comm": "ideal"},
    "selective_repulsion": {"variant": "selective_repulsion", "comm": "ideal"},
    "selective_attraction": {"variant": "selective_attraction", "comm": "ideal"},
    "rep_att": {"variant": "rep_att", "comm": "ideal"},
    "global_detector": {"variant": "global_detector", "comm": "ideal"},
    "random_walk_sound": {"variant": "random_walk"},
    "rep_att_noiseless": {"variant": "rep_att", "comm": "sound", "queue": 1},
    "rep_att_noisy_q40": {"variant": "rep_att", "comm": "noisy_sound", "queue": 40},
}
NAMES = {"random_walk": "Random Walk", "repeller": "Repeller", "selective_repulsion": "Sel. Repulsion",
         "selective_attraction": "Sel. Attraction", "rep_att": "Rep-Att",
         "global_detector": "Global Detector",
         "random_walk_sound": "Random Walk", "rep_att_noiseless": "noiseless Q1",
         "rep_att_noisy_q40": "noisy Q40"}
DIST_NAMES = {"one_cluster": "one cluster", "two_clusters": "two clusters", "four_clusters": "four clusters",
              "uniform": "uniform", "half_cluster": "half cluster"}


def noisy_q(q) -> dict:
    """Selector of noisy Rep-Att with queue size ``q``."""
    return {"variant": "rep_att", "comm": "noisy_sound", "queue": q}


def pair(kind, table, dist, a, b, world=50, **extra) -> dict:
    """Return a check spec comparing algorithm ``a`` with ``b`` (:data:`ALGORITHMS` names or selectors)."""
    sa = ALGORITHMS[a] if isinstance(a, str) else a
    sb = ALGORITHMS[b] if isinstance(b, str) else b
    where = {"world_size": world}
    if dist:
        where["distribution"] = dist
    return {"kind": kind, "table": table, "where": where, "a": sa, "b": sb, **extra}


def _name(a):
    return NAMES.get(a, a) if isinstance(a, str) else f"noisy Q{a['queue']:g}"


def faster(table, dist, a, b, world=50, label=None) -> dict:
    """Spec: ``a`` significantly faster than ``b`` on ``dist`` (Welch)."""
    where = f"{DIST_NAMES.get(dist, dist)}: " if dist else ""
    return pair("faster", table, dist, a, b, world, label=label or f"{where}{_name(a)} < {_name(b)}",
                paper_text="faster, p < 0.05")


def c1(paper, tol=None) -> list:
    """Rep-Att vs Random Walk and vs Repeller on every distribution (exp 1)."""
    return [(f"vs {NAMES[b]}", [faster(EXP1, d, "rep_att", b) for d in PAPER_DISTRIBUTIONS])
            for b in ("random_walk", "repeller")]


def _gain_growth(behaviour, without, at, over) -> dict:
    """Return the spec: gain of ``behaviour`` (``without`` / Rep-Att) larger on ``at`` than ``over``."""
    def side(d):
        return {"table": EXP1, "where": {"distribution": d, "world_size": 50},
                "a": ALGORITHMS[without], "b": ALGORITHMS["rep_att"]}
    return {"kind": "grows", "first": side(over), "second": side(at),
            "label": f"gain of {behaviour}: {DIST_NAMES[at]} > {DIST_NAMES[over]}",
            "paper_text": "larger gain"}


def c2(paper, tol=None) -> list:
    """Check adding repulsion to attraction (and vice versa): where it helps, where it helps most."""
    rep = [faster(EXP1, d, "rep_att", "selective_attraction",
                  label=f"{DIST_NAMES[d]}: adding repulsion helps") for d in ("four_clusters", "uniform")]
    rep += [_gain_growth("repulsion", "selective_attraction", d, "one_cluster")
            for d in ("four_clusters", "uniform")]
    att = [faster(EXP1, "one_cluster", "rep_att", "selective_repulsion",
                  label="one cluster: adding attraction helps")]
    att += [_gain_growth("attraction", "selective_repulsion", "one_cluster", d)
            for d in ("four_clusters", "uniform")]
    return [("repulsion on spread targets", rep), ("attraction on one cluster", att)]


def _tol(tol, key) -> dict:
    """Return the band keys of the number ``key`` (``tolerance``, ``band_on``) where the rules give one."""
    if not tol or key not in tol:
        return {}
    band = tol[key]
    if isinstance(band, dict):
        return {k: (float(v) if k == "tolerance" else v) for k, v in band.items()
                if k in ("tolerance", "band_on")}
    return {"tolerance": float(band)}


def c3(paper, tol=None) -> list:
    """Rep-Att's extra time over the Global Detector, two and four clusters (exp 1)."""
    return [(DIST_NAMES[d], [pair("ratio_value", EXP1, d, "rep_att", "global_detector", show="percent",
                                  paper=1 + paper[d] / 100.0, paper_text=f"+{paper[d]:.2f} %", **_tol(tol, d),
                                  label=f"{DIST_NAMES[d]}: Rep-Att over Global Detector")])
            for d in ("two_clusters", "four_clusters")]


def c4(paper, tol=None) -> list:
    """Noisy Q = 1 against Random Walk, the filter's repair, Q = 40 against its neighbours (exp 2)."""
    q1, q40, d = noisy_q(1), noisy_q(40), "two_clusters"
    five = [faster(EXP2, d, "random_walk_sound", q1, label="Random Walk < noisy Q1 (Q1 slower)"),
            pair("ratio_value", EXP2, d, q1, "random_walk_sound", show="ratio", paper=paper["q1_ratio"],
                 paper_text=f"about {paper['q1_ratio']:g}x", label="two clusters: noisy Q1 / Random Walk",
                 **_tol(tol, "q1_ratio"))]
    repair = [faster(EXP2, d, q40, q1), faster(EXP2, d, q40, "random_walk_sound")]
    best = [faster(EXP2, d, q40, noisy_q(q)) for q in (20, 60)]
    return [("Q = 1 about five times slower", five), ("the filter repairs it", repair),
            ("Q = 40 is best", best)]


def c5(paper, tol=None) -> list:
    """Noisy Q40 against noiseless Q1 and against Random Walk, per distribution (exp 3)."""
    bound = paper["worse_than_noiseless_max"]
    worse = [pair("ratio_bound", EXP3, d, "rep_att_noisy_q40", "rep_att_noiseless", show="percent",
                  paper=1 + bound / 100.0, paper_text=f"at most +{bound:.2f} %",
                  label=f"{DIST_NAMES[d]}: noisy Q40 over noiseless Q1",
                  **_tol(tol, "worse_than_noiseless_max"))
             for d in PAPER_DISTRIBUTIONS]
    worse.append(pair("ratio_value", EXP3, "one_cluster", "rep_att_noisy_q40", "rep_att_noiseless",
                      show="percent", paper=1 + bound / 100.0, paper_text=f"+{bound:.2f} %",
                      label="one cluster: the paper's maximum", **_tol(tol, "worse_than_noiseless_max")))
    beats = [faster(EXP3, d, "rep_att_noisy_q40", "random_walk_sound") for d in PAPER_DISTRIBUTIONS]
    for d, key in (("uniform", "beats_rw_uniform"), ("one_cluster", "beats_rw_one_cluster")):
        beats.append(pair("ratio_value", EXP3, d, "rep_att_noisy_q40", "random_walk_sound", show="reduction",
                          paper=1 - paper[key] / 100.0, paper_text=f"{paper[key]:.2f} % less time",
                          label=f"{DIST_NAMES[d]}: noisy Q40 less time than Random Walk", **_tol(tol, key)))
    return [("at most 39.30 % worse than noiseless", worse), ("beats Random Walk", beats)]


def _advantage(table, dist, world, alg) -> dict:
    """One side of a growth check: Random Walk over ``alg`` on ``dist`` in a ``world`` m world."""
    return {"table": table, "where": {"distribution": dist, "world_size": world},
            "a": ALGORITHMS["random_walk_sound"], "b": ALGORITHMS[alg]}


def c6(paper, tol=None) -> list:
    """Check the advantage Random Walk / Rep-Att at 100 m against 50 m; noisy vs noiseless at 100 m."""
    grows = []
    for alg in ("rep_att_noiseless", "rep_att_noisy_q40"):
        for d in PAPER_DISTRIBUTIONS:
            if d == "uniform":
                continue
            grows.append({"kind": "grows", "first": _advantage(EXP3, d, 50, alg),
                          "second": _advantage(EXP4, d, 100, alg),
                          "label": f"{DIST_NAMES[d]}: advantage of {NAMES[alg]}, 100 m / 50 m",
                          "paper_text": "grows (> 1)"})
    but = [{"kind": "no_growth", "first": _advantage(EXP3, "uniform", 50, alg),
            "second": _advantage(EXP4, "uniform", 100, alg),
            "label": f"uniform: advantage of {NAMES[alg]}, 100 m / 50 m, no growth",
            "paper_text": "no growth (at most 1)", **_tol(tol, "no_growth_on_uniform")}
           for alg in ("rep_att_noiseless", "rep_att_noisy_q40")]
    beats = [faster(EXP4, d, "rep_att_noisy_q40", "rep_att_noiseless", world=100)
             for d in ("four_clusters", "uniform")]
    return [("advantage grows with the world", grows), ("but not on uniform", but),
            ("noisy Q40 beats noiseless Q1 at 100 m", beats)]


def c7(paper, tol=None) -> list:
    """Time within 1 m of the source, Rep-Att against Random Walk, per platform (exp 5)."""
    sim = [{"kind": "within", "table": EXP5, "level_key": "algorithm", "a": "rep_att", "b": "random_walk",
            "label": "fast engine: Rep-Att > Random Walk within 1 m"},
           {"kind": "within", "table": EXP5_ROS, "level_key": "algorithm", "a": "rep_att",
            "b": "random_walk", "label": "ROS 2 + pybullet: Rep-Att > Random Walk within 1 m"}]
    hardware = [{"kind": "untested", "label": "Turtlebot2: Rep-Att > Random Walk within 1 m",
                 "paper_text": "a > b, p < 0.05", "reason": "no hardware runs committed"}]
    return [("in simulation", sim), ("on hardware", hardware)]


def c8(paper, tol=None) -> list:
    """Check the sound model fitted to recordings (exp 6): no recordings, untested."""
    text = ", ".join(f"{k} = {v}" for k, v in paper.items())
    return [("the fit", [{"kind": "untested", "label": "A0, alpha, Ae and the noise ratio",
                          "paper_text": text, "reason": "no recordings committed"}])]


BUILDERS = {"C1": c1, "C2": c2, "C3": c3, "C4": c4, "C5": c5, "C6": c6, "C7": c7, "C8": c8}
