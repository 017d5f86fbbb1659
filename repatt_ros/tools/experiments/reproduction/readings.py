"""A claim's declared readings as one table of alternatives, reading x check (issue 32 item 7).

Where the paper leaves a definition open (C3: which homing rule the Global Detector's
partial loads follow, and whether its robots claim targets), ``config/claims.yaml`` lists
the readings of the claim (``readings``: ``{condition of the re-evaluated table: what it
is}``, with the role of that table, ``readings_under``).  :func:`readings_lines` gives,
per reading, every check of the claim with its estimate, CI and outcome under the rules,
beside the headline (the main experiment) and all the default's runs pooled (a secondary
reading, :mod:`.precision`), so that no single reading is picked after the fact.
"""
from __future__ import annotations

from repatt_ros.tools.experiments.reproduction.checks import md_table, NOT_DECIDABLE
from repatt_ros.tools.experiments.reproduction.conditions import reevaluate


def _cell(c) -> str:
    if c is None:
        return "no runs"
    if c.outcome == NOT_DECIDABLE:
        return f"**{c.shown}**: {c.project}; {c.test}"
    return f"{c.project}: **{c.shown}**"


def readings_lines(result, extras) -> list[str]:
    """Return the table of ``result``'s declared readings (none without ``readings`` in its claim)."""
    readings = result.get("readings") or {}
    if not readings:
        return []
    checks = [c for _, cs in result["parts"] for c in cs]
    role = result.get("readings_under", "")
    found = (extras or {}).get(role)
    per = {r["condition"]: r["checks"] for r in reevaluate(result, found[1])} if found else {}
    body = [["headline (the main experiment)", "the default reading, 30 runs a cell",
             *[_cell(c) for c in checks]]]
    for cond, what in readings.items():
        got = per.get(cond, {})
        body.append([f"`{cond}` ({found[0] if found else 'not yet run'})", " ".join(str(what).split()),
                     *[_cell(got.get(c.label)) for c in checks]])
    if any(getattr(c, "pooled", None) is not None for c in checks):
        body.append(["all runs of the default pooled (secondary)",
                     "the main experiment and the precision run",
                     *[_cell(getattr(c, "pooled", None)) for c in checks]])
    head = ["reading", "what it is", *[c.label for c in checks]]
    return (["The readings of this claim (`readings` in `config/claims.yaml`), each check under each, by "
             "the same rules (a reading's runs are its condition's in the table named; censored beyond 20 % "
             "on a side: not decidable):", ""] + md_table(head, body) + [""])
