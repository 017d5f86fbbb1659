"""Reading a results.csv row: the values ``csv.DictReader`` gives as strings, as numbers.

``t90`` (seconds) is ``""`` for a censored run and ``censored`` is ``"True"`` / ``"False"``;
levels compare as numbers where they read as numbers (``"50"`` == ``"50.0"``).  Used by the
T90 summaries (:mod:`.summary`) and the survival estimators (:mod:`.survival`) alike.
"""
from __future__ import annotations

import math


def truthy(value) -> bool:
    """Read a CSV flag: ``"True"``, ``"1"``, ``"yes"`` (any case) or a true value."""
    if isinstance(value, str):
        return value.strip().lower() in ("true", "1", "yes")
    return bool(value)


def t90_of(row):
    """T90 of one row in seconds, or None when the run is censored (or t90 is empty)."""
    if truthy(row.get("censored", False)):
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
