"""Power of the reproduction checks, and the repetitions a decision needs.

Every ratio check is decided on log(a / b) with the standard error se(n) of two samples
of n runs each; from the committed 30-run cells, se(n) = se(30) sqrt(30 / n) (the
per-run spread kept, normal approximation).  A one-sided decision at level
:data:`reproduction_checks.ALPHA_ONE` (the side of the 95 % CI) of a true log effect
``d`` away from the edge it must clear has power

    Phi(d / se - z),   z = Phi^-1(1 - 0.025) = 1.96,

and TOST inside [L, U] around a true ratio r has power
Phi(log(U / r) / se - z) + Phi(log(r / L) / se - z) - 1 (at least 0).  The smallest
effect a one-sided decision detects with 80 % power is exp((z + z_0.8) se(n)).

:func:`check_power` gives, for one evaluated check, the power at n = 30 to detect the
paper's effect where the paper states one (a value: the paper's number; C3, C4, C5),
else the smallest effect detectable at 80 %, and the n that gives 80 % power
(:data:`MAX_N` at most) at the paper's effect, or at the effect observed here where the
paper states none.
"""
from __future__ import annotations

import math

from scipy import stats as _st

from repatt_ros.tools.experiments.reproduction.checks import ALPHA_ONE, TOLERANCE

POWER = 0.80
MAX_N = 500
BASE_N = 30
_Z = float(_st.norm.ppf(1.0 - ALPHA_ONE))
_Z_POWER = float(_st.norm.ppf(POWER))


def se_at(se_30: float, n: int, base_n: int = BASE_N) -> float:
    """Return the standard error of a log ratio at n runs per side, from its value at ``base_n``."""
    return se_30 * math.sqrt(base_n / n)


def one_sided_power(d: float, se: float) -> float:
    """Power of a one-sided test at ALPHA_ONE for a true log effect ``d`` (>= 0) beyond its edge."""
    return float(_st.norm.cdf(abs(d) / se - _Z)) if se > 0 else 1.0


def tost_power(r: float, lo: float, hi: float, se: float) -> float:
    """Power of TOST (both one-sided tests at ALPHA_ONE) inside [lo, hi] at a true ratio ``r``."""
    if not lo < r < hi:
        return 0.0
    p = _st.norm.cdf(math.log(hi / r) / se - _Z) + _st.norm.cdf(math.log(r / lo) / se - _Z) - 1.0
    return float(max(0.0, p))


def n_for(power_at, target: float = POWER, max_n: int = MAX_N) -> int | None:
    """Smallest n in [2, max_n] with ``power_at(n) >= target``; None when even max_n falls short."""
    if power_at(max_n) < target:
        return None
    lo, hi = 2, max_n
    while lo < hi:
        mid = (lo + hi) // 2
        if power_at(mid) >= target:
            hi = mid
        else:
            lo = mid + 1
    return lo


def check_power(check) -> dict | None:
    """Power facts of one evaluated ratio check; None for a check with no ratio (or untested).

    Returns ``kind``, ``effect`` (the true ratio assumed, and ``effect_from``: "paper" or
    "observed"), ``power_30`` (at the paper's effect; None where the paper states none),
    ``detectable_30`` (the smallest ratio a one-sided decision detects with 80 % power at
    30, as a ratio above 1), ``n80`` (None: more than :data:`MAX_N`).
    """
    se30 = check.se_log
    if se30 is None or not check.effect or check.outcome == "untested":
        return None
    kind = check.spec.get("kind")
    est = check.effect[0]
    detectable = math.exp((_Z + _Z_POWER) * se30)
    out = {"kind": kind, "detectable_30": detectable, "power_30": None}
    if kind == "ratio_value":
        paper, tol = float(check.spec["paper"]), float(check.spec.get("tolerance", TOLERANCE))
        lo, hi = paper * (1 - tol), paper * (1 + tol)

        def power(n, r=paper):
            return tost_power(r, lo, hi, se_at(se30, n))
        out.update(effect=paper, effect_from="paper", power_30=power(BASE_N), n80=n_for(power))
        return out
    if kind == "ratio_bound":
        bound = float(check.spec["paper"])
        d = math.log(est / bound)          # the paper states a bound, not the ratio: the observed one

        def power(n):
            return one_sided_power(d, se_at(se30, n))
        out.update(effect=est, effect_from="observed", n80=n_for(power))
        return out
    d = math.log(est)                       # faster, grows: against 1, at the observed effect

    def power(n):
        return one_sided_power(d, se_at(se30, n))
    out.update(effect=est, effect_from="observed", n80=n_for(power))
    return out
