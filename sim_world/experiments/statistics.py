"""Statistics of experiment results (SPEC sections 4 and 6): T90 means, 95 % CI, t-tests.

Input rows are dicts as ``csv.DictReader`` reads them from a ``results.csv``, so
every value may be a string: ``t90`` (seconds) is ``""`` for a censored run and
``censored`` is ``"True"`` / ``"False"``.  Censored runs never enter a mean but
are always counted (``n_censored``).  Each experiment axis is one column whose
values are level names (e.g. ``algorithm`` = ``rep_att``).

Summary keys of a group (all times in seconds of simulated time):

=========== ================================================================
n           rows in the group
n_reached   runs that reached 90 % (not censored)
n_censored  runs censored at the time cap
mean_t90    mean T90 of the reached runs (None when n_reached == 0)
std_t90     sample standard deviation, ddof = 1 (None when n_reached < 2)
ci_t90      95 % CI half-width, t.ppf(0.975, n-1) * s / sqrt(n) (None when < 2)
=========== ================================================================
"""
from __future__ import annotations

import math
import re

import numpy as np
from scipy import stats as _st

from sim_world.layouts import DISTRIBUTIONS

ALGORITHM_ORDER = ("random_walk", "repeller", "selective_repulsion", "selective_attraction",
                   "rep_att", "global_detector")
STAT_KEYS = ("n", "n_reached", "n_censored", "mean_t90", "std_t90", "ci_t90",
             "norm_mean", "norm_ci", "ref_mean_t90")
# Columns every results.csv row has; any other column is an experiment axis.
STANDARD_COLUMNS = ("experiment", "cell", "rep", "seed", "distribution", "variant", "comm",
                    "queue", "world_size", "robots", "targets", "t90", "censored",
                    "delivered", "total_targets", "sim_time", "wall_time", "config_hash",
                    "version")
_Q_LEVEL = re.compile(r"^q(\d+(?:\.\d+)?)$", re.IGNORECASE)


# --------------------------------------------------------------------------- parsing
def _truthy(value) -> bool:
    if isinstance(value, str):
        return value.strip().lower() in ("true", "1", "yes")
    return bool(value)


def t90_of(row):
    """T90 of one row in seconds, or None when the run is censored (or t90 is empty)."""
    if _truthy(row.get("censored", False)):
        return None
    value = row.get("t90", "")
    if value is None or (isinstance(value, str) and value.strip() in ("", "None", "nan")):
        return None
    value = float(value)
    return None if math.isnan(value) else value


def reached_t90(rows) -> list[float]:
    """T90 values (seconds) of the rows that reached 90 %, in row order."""
    return [t for t in map(t90_of, rows) if t is not None]


def number(value):
    """``value`` as a float when it reads as one (``"50.0"`` -> 50.0), else unchanged."""
    try:
        return float(value)
    except (TypeError, ValueError):
        return value


def same(a, b) -> bool:
    """Level equality that treats ``"50"``, ``"50.0"`` and 50.0 as the same value."""
    return a == b or (number(a) == number(b) and not isinstance(number(a), str))


def q_value(level):
    """Queue size of a level name ``"q40"`` or numeric string ``"40"``; None otherwise."""
    if level is None:
        return None
    if isinstance(level, (int, float)):
        return float(level)
    m = _Q_LEVEL.match(str(level).strip())
    if m:
        return float(m.group(1))
    v = number(level)
    return v if isinstance(v, float) and not math.isnan(v) else None


def is_q_level(level) -> bool:
    """True for a queue-size level name such as ``"q40"``."""
    return level is not None and bool(_Q_LEVEL.match(str(level).strip()))


def axis_columns(rows) -> list[str]:
    """Experiment-axis columns of ``rows`` (non-standard columns, first-seen order)."""
    seen: list[str] = []
    for row in rows:
        for key in row:
            if key not in STANDARD_COLUMNS and key not in seen and key is not None:
                seen.append(key)
    return seen


def ordered_levels(values) -> list:
    """Distinct values in a stable order: known names first (algorithms, distributions),
    numbers ascending, then others by first appearance."""
    distinct: list = []
    for v in values:
        if not any(v == d for d in distinct):
            distinct.append(v)
    known = ALGORITHM_ORDER + DISTRIBUTIONS          # disjoint name sets

    def rank(item):
        i, v = item
        if v in known:
            return (0, known.index(v), 0.0, i)
        q = q_value(v)
        if q is not None:
            return (1, 0, q, i)
        return (2, 0, 0.0, i)

    return [v for _, v in sorted(enumerate(distinct), key=rank)]


# --------------------------------------------------------------------------- summaries
def summarise(rows) -> dict:
    """n, n_reached, n_censored, mean_t90, std_t90, ci_t90 (seconds) of one group of rows."""
    rows = list(rows)
    t = np.asarray(reached_t90(rows), dtype=float)          # [n_reached] s
    n_reached = int(t.size)
    out = {"n": len(rows), "n_reached": n_reached, "n_censored": len(rows) - n_reached,
           "mean_t90": float(t.mean()) if n_reached else None, "std_t90": None, "ci_t90": None}
    if n_reached >= 2:
        s = float(t.std(ddof=1))
        out["std_t90"] = s
        out["ci_t90"] = float(_st.t.ppf(0.975, n_reached - 1) * s / math.sqrt(n_reached))
    return out


def group_rows(rows, group_by) -> list[tuple[tuple, list]]:
    """[(key values, rows)] per distinct combination of ``group_by``, in a stable order."""
    groups: dict[tuple, list] = {}
    for row in rows:
        groups.setdefault(tuple(row.get(k) for k in group_by), []).append(row)
    keys = list(groups)
    for i in reversed(range(len(group_by))):              # stable multi-key sort
        order = ordered_levels([k[i] for k in keys])
        keys.sort(key=lambda k: next(j for j, v in enumerate(order) if v == k[i]))
    return [(k, groups[k]) for k in keys]


def cell_stats(rows, group_by=("distribution", "algorithm", "world_size")) -> list[dict]:
    """One dict per group: the ``group_by`` values plus the summary keys (seconds)."""
    group_by = tuple(group_by)
    return [{**dict(zip(group_by, key)), **summarise(members)}
            for key, members in group_rows(rows, group_by)]


def _matches(a: dict, b: dict, keys) -> bool:
    return all(same(a.get(k), b.get(k)) for k in keys)


def normalise(stats, reference_level="random_walk", level_key="algorithm",
              match=("distribution", "world_size")) -> list[dict]:
    """Add ``norm_mean`` = mean / reference mean and ``norm_ci`` = ci / reference mean
    (dimensionless) and ``ref_mean_t90`` (s) to each dict, in place; returns ``stats``.

    The reference is the group with the same ``match`` values whose ``level_key`` is
    ``reference_level``; where several qualify, the one agreeing on the most other
    group keys wins.  Values are None where the reference (or the group's mean) is missing.
    """
    refs = [s for s in stats if s.get(level_key) == reference_level]
    for s in stats:
        candidates = [r for r in refs if _matches(r, s, match) and r.get("mean_t90")]
        ref = None
        if candidates:
            others = [k for k in s if k not in STAT_KEYS and k not in match and k != level_key]
            ref = max(candidates, key=lambda r: sum(same(r.get(k), s.get(k)) for k in others))
        ref_mean = ref["mean_t90"] if ref else None
        s["ref_mean_t90"] = ref_mean
        s["norm_mean"] = s["mean_t90"] / ref_mean if ref_mean and s["mean_t90"] is not None else None
        s["norm_ci"] = s["ci_t90"] / ref_mean if ref_mean and s["ci_t90"] is not None else None
    return stats


def welch(rows_a, rows_b):
    """Welch's t-test on the reached T90 values: (t, two-sided p); None when a side has < 2."""
    a, b = reached_t90(rows_a), reached_t90(rows_b)
    if len(a) < 2 or len(b) < 2:
        return None
    res = _st.ttest_ind(a, b, equal_var=False)
    return float(res.statistic), float(res.pvalue)


def compare(rows, a_level, b_level, level_key="algorithm",
            match=("distribution", "world_size")) -> list[dict]:
    """Welch tests of ``a_level`` vs ``b_level`` per combination of ``match`` values.

    Each dict: the match values, mean_a, mean_b (s), n_a, n_b (reached runs), t, p,
    significant (p < 0.05).  Combinations holding neither level are skipped.
    """
    match = tuple(match)
    out = []
    for key, members in group_rows(rows, match):
        ra = [r for r in members if r.get(level_key) == a_level]
        rb = [r for r in members if r.get(level_key) == b_level]
        if not ra and not rb:
            continue
        sa, sb = summarise(ra), summarise(rb)
        test = welch(ra, rb)
        t, p = test if test else (None, None)
        out.append({**dict(zip(match, key)), "a": a_level, "b": b_level,
                    "mean_a": sa["mean_t90"], "mean_b": sb["mean_t90"],
                    "n_a": sa["n_reached"], "n_b": sb["n_reached"], "t": t, "p": p,
                    "significant": bool(p is not None and not math.isnan(p) and p < 0.05)})
    return out
