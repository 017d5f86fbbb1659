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

Censoring-aware: :func:`restricted_mean` (mean of min(T90, cap) over every run).  The
estimators of the reproduction report (reports/REPRODUCTION.md): :func:`welch_test`
(t, Welch-Satterthwaite df, p), :func:`ratio_ci` (ratio of means, delta method on its
log), :func:`ratio_of_ratios` (delta method, z-test) and its fixed-seed bootstrap
:func:`bootstrap_ratio_of_ratios`.
"""
from __future__ import annotations

import math
import re

import numpy as np
from scipy import stats as _st

from repatt_ros.core.variants import VARIANTS
from repatt_ros.tools.experiments.stats import survival
from repatt_ros.tools.experiments.stats.rows import number, reached_t90, same, t90_of, truthy
from sim_world.layouts import LAYOUTS

STAT_KEYS = ("n", "n_reached", "n_censored", "mean_t90", "std_t90", "ci_t90",
             "norm_mean", "norm_ci", "ref_mean_t90", "ref_censored", "rmean_t90", "rmean_ci", "cap",
             "norm_rmean")
# Columns every results.csv row has; any other column is an experiment axis.
STANDARD_COLUMNS = ("experiment", "cell", "rep", "seed", "distribution", "variant", "comm",
                    "queue", "world_size", "robots", "targets", "t90", "censored",
                    "delivered", "total_targets", "sim_time", "wall_time", "config_hash",
                    "version", "commit", "tree_clean", "platform", "real_time_factor", "plugins")
_Q_LEVEL = re.compile(r"^q(\d+(?:\.\d+)?)$", re.IGNORECASE)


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
    """Tell whether ``level`` is a queue-size level name such as ``"q40"``."""
    return level is not None and bool(_Q_LEVEL.match(str(level).strip()))


def cell_levels(row) -> dict:
    """``{axis: level}`` of a row, read from its ``cell`` key (``"robots=6|queue=1"``).

    The key is what the definition wrote for the row's cell (every axis, in the definition's
    order), so it names the cell even where an axis shares its name with a table column
    (``robots``, ``queue``, ``distribution``, ...) whose value the run's result sets.  An
    empty key (a definition without axes) has no levels.
    """
    key = row.get("cell") or ""
    return dict(part.partition("=")[::2] for part in key.split("|") if part)


def axis_columns(rows) -> list[str]:
    """Experiment-axis columns of ``rows``, in the definition's order.

    The axes of each row's cell key (:func:`cell_levels`), also those named like a standard
    column (``robots: [6, 12]``), then any other non-standard column (a table made by hand
    may have no cell key).  ``platform`` comes first where the rows ran on more than one
    platform.
    """
    seen: list[str] = []
    for row in rows:
        for name in [*cell_levels(row), *(k for k in row if k not in STANDARD_COLUMNS)]:
            if name is not None and name not in seen:
                seen.append(name)
    if len({row.get("platform") or "engine" for row in rows}) > 1:
        seen = ["platform"] + [a for a in seen if a != "platform"]
    return seen


class PooledCellError(ValueError):
    """Rows of more than one cell or resolved configuration would be summarised as one."""


def check_one_cell(members, label: str) -> None:
    """Refuse (:class:`PooledCellError`, one line) a group holding rows of several cells or configurations.

    ``members``: the rows of one report cell; ``label``: how the report names that cell.  Rows
    of several cell keys are named by the axes whose levels differ; rows of several config
    hashes by the table columns that differ, else by the commits they ran at.
    """
    keys = sorted({r.get("cell") for r in members if r.get("cell") is not None})
    hashes = sorted({r.get("config_hash") for r in members if r.get("config_hash")})
    if len(keys) <= 1 and len(hashes) <= 1:
        return
    if len(keys) > 1:
        levels = [cell_levels({"cell": k}) for k in keys]
        differ = [a for a in dict.fromkeys(a for lv in levels for a in lv)
                  if len({lv.get(a) for lv in levels}) > 1]
        what = (f"cells {', '.join(keys)} (levels of {', '.join(differ)} differ, their values "
                "in the table do not)")
    else:
        skip = {"rep", "seed", "t90", "censored", "delivered", "sim_time", "wall_time",
                "real_time_factor", "config_hash", "tree_clean"}
        cols = [c for c in dict.fromkeys(k for r in members for k in r)
                if c not in skip and len({str(r.get(c)) for r in members}) > 1]
        detail = "; ".join(f"{c}: {', '.join(sorted({str(r.get(c)) for r in members}))}"
                           for c in cols) or "no column of the table (parameters it does not hold)"
        what = f"{len(hashes)} configurations (config_hash {', '.join(hashes)}) that differ in {detail}"
    raise PooledCellError(f"cell {label}: its rows are of {what}; refusing to pool them")


def algorithm_order() -> tuple[str, ...]:
    """Return the algorithms in report order: the variant registry's (repatt_ros.core.variants)."""
    return tuple(VARIANTS)


def ordered_levels(values) -> list:
    """Return the distinct values in a stable order.

    Known names first (algorithms, then layouts: the registries' orders), numbers ascending, then others by
    first appearance.
    """
    distinct: list = []
    for v in values:
        if not any(v == d for d in distinct):
            distinct.append(v)
    known = algorithm_order() + tuple(LAYOUTS)        # disjoint name sets; registered ones too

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
    """Add normalised means to each dict, in place; return ``stats``.

    ``norm_mean`` = mean / reference mean and ``norm_ci`` = ci / reference mean
    (dimensionless), and ``ref_mean_t90`` (s).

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
    """Test ``a_level`` against ``b_level`` per combination of ``match`` values.

    Each dict: the match values, mean_a, mean_b (s), n_a, n_b (reached runs), c_a, c_b
    (censored runs), t, p, significant (p < 0.05), ``test`` and ``basis``.  Without a
    censored run: Welch's t-test on T90, means of T90 (``basis`` "mean T90").  With one on
    either side, no run is dropped: the log-rank test (``t`` is its z), and the means are
    restricted mean times to the cap, the largest censoring time (``basis`` "restricted
    mean", :mod:`repatt_ros.tools.experiments.stats.survival`).  Combinations holding neither level are
    skipped.
    """
    match = tuple(match)
    out = []
    for key, members in group_rows(rows, match):
        ra = [r for r in members if r.get(level_key) == a_level]
        rb = [r for r in members if r.get(level_key) == b_level]
        if not ra and not rb:
            continue
        sa, sb = summarise(ra), summarise(rb)
        mean_a, mean_b, kind, basis = sa["mean_t90"], sb["mean_t90"], "Welch", "mean T90"
        both = survival.compare_rows(ra, rb) if sa["n_censored"] or sb["n_censored"] else None
        if both is not None:
            mean_a, mean_b, lr = both["a"]["rmst"], both["b"]["rmst"], both["logrank"]
            t, p = (lr["z"], lr["p"]) if lr else (None, None)
            kind, basis = "log-rank", "restricted mean"
        else:
            test = welch(ra, rb)
            t, p = test if test else (None, None)
        out.append({**dict(zip(match, key)), "a": a_level, "b": b_level,
                    "mean_a": mean_a, "mean_b": mean_b,
                    "n_a": sa["n_reached"], "n_b": sb["n_reached"],
                    "c_a": sa["n_censored"], "c_b": sb["n_censored"], "t": t, "p": p, "test": kind,
                    "basis": basis,
                    "significant": bool(p is not None and not math.isnan(p) and p < 0.05)})
    return out


# --------------------------------------------------------------------------- censoring-aware
def cap_of(rows, default=None):
    """Time cap (s) of a group: the sim_time of its censored runs, else ``default``.

    A censored run stops at the cap, so its ``sim_time`` is the cap; with no censored run
    the cap is unknown from the rows and ``default`` (the definition's ``time_cap``) is used.
    """
    caps = [float(r["sim_time"]) for r in rows
            if truthy(r.get("censored", False)) and r.get("sim_time") not in (None, "")]
    return max(caps) if caps else (None if default is None else float(default))


def restricted_mean(rows, cap=None) -> dict:
    """Mean of min(T90, cap) over every run, censored runs counted at the cap (RMST-like).

    Unlike the mean over the reached runs it never drops a run: it is a lower bound of the
    true mean when some runs are censored, equal to it when none is.  Returns ``rmean``
    (s), ``rmean_ci`` (95 % t half-width, s; None when fewer than 2 runs), ``cap`` (s) and
    ``n``; ``rmean`` is None when a run is censored and no cap is known.
    """
    rows = list(rows)
    cap = cap_of(rows, cap)
    values = []
    for r in rows:
        t = t90_of(r)
        if t is None:
            if cap is None:
                return {"rmean": None, "rmean_ci": None, "cap": None, "n": len(rows)}
            t = cap
        values.append(min(t, cap) if cap is not None else t)
    x = np.asarray(values, dtype=float)
    out = {"rmean": float(x.mean()) if x.size else None, "rmean_ci": None, "cap": cap, "n": len(rows)}
    if x.size >= 2:
        out["rmean_ci"] = float(_st.t.ppf(0.975, x.size - 1) * x.std(ddof=1) / math.sqrt(x.size))
    return out


# --------------------------------------------------------------------------- two-sample estimators
def welch_test(a, b) -> dict:
    """Run Welch's t-test on two samples; None when a side has fewer than 2 values.

    Returns ``t``, ``df`` (Welch-Satterthwaite), two-sided ``p``, ``p_less`` (one-sided,
    mean a < mean b), the means and sizes.

    t = (ma - mb) / sqrt(va/na + vb/nb), df = (va/na + vb/nb)^2 / ((va/na)^2/(na-1) +
    (vb/nb)^2/(nb-1)), with sample variances (ddof = 1).  Equals scipy's ``ttest_ind(...,
    equal_var=False)``.
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.size < 2 or b.size < 2:
        return None
    va, vb = a.var(ddof=1) / a.size, b.var(ddof=1) / b.size
    se = math.sqrt(va + vb)
    if se == 0.0:
        return None
    t = float((a.mean() - b.mean()) / se)
    df = float((va + vb) ** 2 / (va ** 2 / (a.size - 1) + vb ** 2 / (b.size - 1)))
    return {"t": t, "df": df, "p": float(2.0 * _st.t.sf(abs(t), df)), "p_less": float(_st.t.cdf(t, df)),
            "mean_a": float(a.mean()), "mean_b": float(b.mean()), "n_a": int(a.size), "n_b": int(b.size)}


def _log_mean_var(x):
    """(log of the mean, delta-method variance of that log) of a sample: var = s^2 / (n m^2)."""
    x = np.asarray(x, dtype=float)
    m = float(x.mean())
    return math.log(m), float(x.var(ddof=1) / (x.size * m * m))


def ratio_ci(a, b, level=0.95) -> dict:
    """Ratio of means r = mean(a) / mean(b) with a CI by the delta method on log r.

    se(log r)^2 = s_a^2 / (n_a m_a^2) + s_b^2 / (n_b m_b^2); the interval is
    exp(log r +- t * se) with t of Welch-Satterthwaite df of the two terms, so it stays
    positive and is asymmetric around r.  ``percent`` = 100 (r - 1) with ``percent_lo`` /
    ``percent_hi``.  None when a side has fewer than 2 values.
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.size < 2 or b.size < 2:
        return None
    la, va = _log_mean_var(a)
    lb, vb = _log_mean_var(b)
    se = math.sqrt(va + vb)
    df = (va + vb) ** 2 / (va ** 2 / (a.size - 1) + vb ** 2 / (b.size - 1)) if se > 0 else math.inf
    q = float(_st.t.ppf(0.5 + level / 2.0, df))
    r, lo, hi = math.exp(la - lb), math.exp(la - lb - q * se), math.exp(la - lb + q * se)
    return {"ratio": r, "lo": lo, "hi": hi, "se_log": se, "df": float(df),
            "percent": 100.0 * (r - 1.0), "percent_lo": 100.0 * (lo - 1.0),
            "percent_hi": 100.0 * (hi - 1.0)}


def ratio_of_ratios(a1, b1, a2, b2, level=0.95, from_logs=False) -> dict:
    """(mean a2 / mean b2) / (mean a1 / mean b1) with a delta-method CI and z-test on its log.

    E.g. a = Random Walk, b = Rep-Att, 1 = 50 m, 2 = 100 m: the advantage at 100 m over
    the advantage at 50 m.  se(log)^2 is the sum of the four s^2 / (n m^2) terms (four
    independent samples); ``z`` = log / se, ``p`` two-sided, ``p_greater`` one-sided for a
    ratio above 1 (normal approximation, n >= 30 per sample).  ``from_logs``: each argument
    is already (log of its mean, variance of that log), e.g. of a restricted mean time.
    """
    parts = [tuple(x) if from_logs else _log_mean_var(x) for x in (a1, b1, a2, b2)]
    log_rr = (parts[2][0] - parts[3][0]) - (parts[0][0] - parts[1][0])
    se = math.sqrt(sum(v for _, v in parts))
    q = float(_st.norm.ppf(0.5 + level / 2.0))
    z = log_rr / se if se > 0 else math.inf
    return {"ratio": math.exp(log_rr), "lo": math.exp(log_rr - q * se), "hi": math.exp(log_rr + q * se),
            "se_log": se, "z": z, "p": float(2.0 * _st.norm.sf(abs(z))),
            "p_greater": float(_st.norm.sf(z)),
            "ratio_1": math.exp(parts[0][0] - parts[1][0]), "ratio_2": math.exp(parts[2][0] - parts[3][0])}


def bootstrap_ratio_of_ratios(a1, b1, a2, b2, n_boot=10000, seed=0, level=0.95) -> dict:
    """Percentile bootstrap of :func:`ratio_of_ratios` (each sample resampled on its own).

    ``rng = numpy.random.default_rng(seed)``; returns ``ratio`` (of the data), ``lo``, ``hi``
    (percentiles of the resampled ratios) and ``p_greater`` (share of resampled ratios <= 1,
    the one-sided bootstrap p of a ratio above 1).
    """
    rng = np.random.default_rng(seed)
    samples = [np.asarray(x, dtype=float) for x in (a1, b1, a2, b2)]
    means = [rng.choice(x, size=(n_boot, x.size), replace=True).mean(axis=1) for x in samples]
    rr = (means[2] / means[3]) / (means[0] / means[1])
    point = (samples[2].mean() / samples[3].mean()) / (samples[0].mean() / samples[1].mean())
    alpha = (1.0 - level) / 2.0
    return {"ratio": float(point), "lo": float(np.quantile(rr, alpha)),
            "hi": float(np.quantile(rr, 1.0 - alpha)), "p_greater": float(np.mean(rr <= 1.0))}
