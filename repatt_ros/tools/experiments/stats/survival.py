"""Censored T90 as survival data: Kaplan-Meier, restricted mean time, log-rank.

A run that did not reach 90 % of the targets by the time cap is *censored* at its
``sim_time`` (the cap): its T90 is only known to be larger.  Dropping such runs biases a
mean towards the fast runs; these estimators keep them.  The "event" of a run is reaching
90 %; its time is T90 (s of simulated time), or the censoring time.

- :func:`observations`: (times in s, reached flags) of result rows.
- :func:`kaplan_meier`: the survival function S(t) = P(T90 > t) (``scipy.stats.ecdf`` on
  right-censored data).
- :func:`rmst`: the restricted mean time up to a cap, the area under S(t) on [0, cap], with
  its variance (the Greenwood-type sum over event times t_j <= cap,
  sum A_j^2 d_j / (n_j (n_j - d_j)), A_j = area under S from t_j to the cap;
  Klein and Moeschberger, *Survival Analysis*, section 4.5).
- :func:`rmst_ratio`: RMST_a / RMST_b with a CI by the delta method on its log (normal).
- :func:`logrank`: ``scipy.stats.logrank``, two-sided and both one-sided p.
- :func:`compare_rows`: two sides' result rows by all of these, to the cap of either side.

With no censored run and a cap above every T90, the RMST is the plain mean.
"""
from __future__ import annotations

import math

import numpy as np
from scipy import stats as _st

from repatt_ros.tools.experiments.stats.rows import number, t90_of, truthy


def observations(rows) -> tuple[np.ndarray, np.ndarray]:
    """Return (times in s, reached flags) of result rows: T90 when reached, else ``sim_time`` (the cap).

    Raises ValueError for a censored row without a ``sim_time``.
    """
    times, reached = [], []
    for r in rows:
        t = t90_of(r)
        if t is None:
            cap = number(r.get("sim_time"))
            if cap is None or not truthy(r.get("censored", True)):
                raise ValueError(f"run {r.get('cell', '?')}/{r.get('rep', '?')}: no T90 and no sim_time")
            times.append(float(cap))
            reached.append(False)
        else:
            times.append(float(t))
            reached.append(True)
    return np.asarray(times, dtype=float), np.asarray(reached, dtype=bool)


def _data(times, reached):
    times, reached = np.asarray(times, dtype=float), np.asarray(reached, dtype=bool)
    return _st.CensoredData(uncensored=times[reached], right=times[~reached])


def kaplan_meier(times, reached) -> tuple[np.ndarray, np.ndarray]:
    """(t, S(t)) of the Kaplan-Meier estimate: S just after each distinct time t (s).

    ``times``: shape (n,) s; ``reached``: shape (n,) bool (False: censored at that time).
    """
    sf = _st.ecdf(_data(times, reached)).sf
    return np.asarray(sf.quantiles, dtype=float), np.asarray(sf.probabilities, dtype=float)


def rmst(times, reached, cap: float) -> dict:
    """Restricted mean time up to ``cap`` (s): ``rmst`` (s), ``var`` (s^2), ``n``, ``n_censored``.

    RMST = integral of the Kaplan-Meier S(t) over [0, cap]; var by the Greenwood-type sum
    (see the module docstring; a last risk set that all reach, n_j = d_j, adds nothing,
    since no area is left after it).
    """
    times, reached = np.asarray(times, dtype=float), np.asarray(reached, dtype=bool)
    if times.size == 0:
        raise ValueError("rmst of no runs")
    t, s = kaplan_meier(times, reached)
    keep = t < cap
    knots = np.concatenate([[0.0], t[keep], [cap]])        # S is constant between knots
    levels = np.concatenate([[1.0], s[keep]])
    pieces = levels * np.diff(knots)
    area = float(pieces.sum())
    var = 0.0
    for j, tj in enumerate(t[keep]):
        d = int(np.sum(reached & (times == tj)))
        if d == 0:
            continue
        n_at_risk = int(np.sum(times >= tj))
        if n_at_risk == d:
            continue
        a_j = float(pieces[j + 1:].sum())               # area from t_j to the cap
        var += a_j * a_j * d / (n_at_risk * (n_at_risk - d))
    return {"rmst": area, "var": var, "n": int(times.size), "n_censored": int((~reached).sum()),
            "cap": float(cap)}


def rmst_ratio(a: dict, b: dict, level: float = 0.95) -> dict:
    """RMST_a / RMST_b (:func:`rmst` results) with a CI by the delta method on its log.

    se(log)^2 = var_a / rmst_a^2 + var_b / rmst_b^2, normal quantiles; ``se_log`` and
    ``df`` (inf: normal) for the one-sided tests of :mod:`reproduction_checks`.
    """
    log_r = math.log(a["rmst"]) - math.log(b["rmst"])
    se = math.sqrt(a["var"] / a["rmst"] ** 2 + b["var"] / b["rmst"] ** 2)
    q = float(_st.norm.ppf(0.5 + level / 2.0))
    r, lo, hi = math.exp(log_r), math.exp(log_r - q * se), math.exp(log_r + q * se)
    return {"ratio": r, "lo": lo, "hi": hi, "se_log": se, "df": math.inf,
            "percent": 100.0 * (r - 1.0), "percent_lo": 100.0 * (lo - 1.0), "percent_hi": 100.0 * (hi - 1.0)}


def logrank(a_times, a_reached, b_times, b_reached) -> dict:
    """Log-rank test of a against b: ``p`` (two-sided), ``p_sooner`` (a reaches 90 % sooner), ``p_later``.

    ``scipy.stats.logrank``: its "greater" alternative is a's event rate above b's (a's
    runs reach 90 % sooner), "less" the reverse.  ``z``: scipy's statistic (> 0: a sooner);
    all nan when the samples leave the test no variance (e.g. the same times on both sides).
    """
    x, y = _data(a_times, a_reached), _data(b_times, b_reached)
    with np.errstate(invalid="ignore", divide="ignore"):     # no variance (identical samples): nan
        two = _st.logrank(x, y)
        sooner = _st.logrank(x, y, alternative="greater")
        later = _st.logrank(x, y, alternative="less")
    return {"z": float(two.statistic), "p": float(two.pvalue), "p_sooner": float(sooner.pvalue),
            "p_later": float(later.pvalue)}


def compare_rows(rows_a, rows_b) -> dict | None:
    """Compare two sides' result rows as survival data, to the largest censoring time (the cap).

    Returns ``cap`` (s), ``a`` and ``b`` (:func:`rmst` of each), ``logrank`` (:func:`logrank`,
    None when no run of either side reached 90 %), ``n`` (runs per side); None when a side
    has no runs.
    """
    if not rows_a or not rows_b:
        return None
    (ta, ea), (tb, eb) = observations(rows_a), observations(rows_b)
    cap = float(max(ta[~ea].max(initial=0.0), tb[~eb].max(initial=0.0)))
    return {"cap": cap, "a": rmst(ta, ea, cap), "b": rmst(tb, eb, cap), "n": (ta.size, tb.size),
            "logrank": logrank(ta, ea, tb, eb) if ea.any() or eb.any() else None}
