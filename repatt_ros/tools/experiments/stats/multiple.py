"""Corrections for multiple comparisons (the sensitivity study's many tests).

:func:`holm` is Holm's step-down method: with m tests ordered by p-value,
``p_(1) <= ... <= p_(m)``, the adjusted values are
``p'_(j) = min(1, max over i <= j of (m - i + 1) p_(i))``; rejecting every test with
``p' < alpha`` keeps the family-wise error rate at most alpha for any dependence
between the tests.  Tests without a p-value (None or nan) are not in the family.
"""
from __future__ import annotations

import math


def _missing(p) -> bool:
    return p is None or (isinstance(p, float) and math.isnan(p))


def holm(pvalues) -> list:
    """Holm-adjusted p-values in the order given; None (or nan) stays None and is not counted.

    ``pvalues``: an iterable of p in [0, 1] or None.  Ties keep their input order.
    """
    ps = list(pvalues)
    family = sorted((i for i, p in enumerate(ps) if not _missing(p)), key=lambda i: ps[i])
    m = len(family)
    out: list = [None] * len(ps)
    running = 0.0
    for rank, i in enumerate(family):
        running = max(running, min(1.0, (m - rank) * float(ps[i])))
        out[i] = running
    return out
