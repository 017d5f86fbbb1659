"""A claim re-evaluated under each condition of a robustness or sensitivity table.

A condition is one combination of the table's axes other than the distribution and the
algorithm (``choice=timeout_30s``, ``setup=fixed_rings``); :func:`reevaluate` runs every
check of a claim again on that condition's rows alone.  Used by the reproduction report's
claim sections (:mod:`.report`) and by the evidence prose's facts (:mod:`.prose`).
"""
from __future__ import annotations

from repatt_ros.tools.experiments.reproduction.checks import claim_verdict, evaluate, EveryTable, part_verdict
from repatt_ros.tools.experiments.stats.summary import axis_columns, group_rows, summarise


def conditions(rows) -> list[tuple[str, list]]:
    """[(condition label, rows)]: one per combination of the axes other than distribution/algorithm."""
    axes = [a for a in axis_columns(rows) if a not in ("algorithm", "distribution")]
    if not axes:
        return [("all", rows)]
    return [(", ".join(f"{a}={v}" for a, v in zip(axes, key)), members)
            for key, members in group_rows(rows, axes)]


def _baseline(conds) -> list:
    """Return the baseline condition's rows: ``...=default`` or ``...=fixed_rings``, else the first."""
    for label, members in conds:
        if label.split("=")[-1] in ("default", "fixed_rings"):
            return members
    return conds[0][1] if conds else []


def reevaluate(result: dict, rows) -> list[dict]:
    """Per condition of ``rows``: {condition, outcomes, verdict, censored, checks} of one claim.

    ``outcomes``: [(label, outcome)]; ``checks``: {label: Check} of the tested checks.

    A condition without Random Walk runs (left out where a choice acts on the signals only,
    which Random Walk never hears) borrows the baseline condition's: on common seeds they
    are the runs it would have had.  The verdict is over the checks the table has runs
    for (the others are not part of this experiment, not untested claims).
    """
    out = []
    conds = conditions(rows)
    base_rw = [r for r in _baseline(conds) if r.get("variant") == "random_walk"]
    for label, members in conds:
        if not any(r.get("variant") == "random_walk" for r in members):
            members = members + base_rw
        parts = []
        for name, checks in result["parts"]:
            again = [evaluate(c.spec, EveryTable(members)) for c in checks if c.spec.get("kind") != "within"]
            parts.append((name, again))
        outcomes = [(c.label, c.outcome) for _, checks in parts for c in checks if c.outcome != "untested"]
        if outcomes:         # the label over the checks this table has runs for
            verdicts = [part_verdict([c.outcome for c in checks if c.outcome != "untested"])
                        for _, checks in parts if any(c.outcome != "untested" for c in checks)]
            out.append({"condition": label, "outcomes": outcomes, "verdict": claim_verdict(verdicts),
                        "censored": summarise(members)["n_censored"],
                        "checks": {c.label: c for _, checks in parts for c in checks
                                   if c.outcome != "untested"}})
    return out
