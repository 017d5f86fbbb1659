"""Power at the paper's 30 repetitions and the precision run of the checks that are not shown.

For every check of C1-C6 whose headline outcome is ``not shown``, :func:`attach_precision`
sets ``check.power`` (:func:`repatt_ros.tools.experiments.stats.power.check_power`: the power at n = 30
to detect the paper's effect where it states one, else the smallest effect detectable
with 80 % power, and n80, the repetitions for 80 % power) and, where the precision table
(``reports/precision/results.csv``, definition ``config/experiments/precision.yaml``) has
the check's cells, ``check.precision``: the check evaluated on the first n80 repetitions
of those cells (all of them, at most :data:`power.MAX_N`, when n80 is beyond reach).
The claim's label with those outcomes in place of "not shown" is its label *at the
precision n*, a second column beside the headline (the paper's n).
"""
from __future__ import annotations

from repatt_ros.tools.experiments.reproduction.checks import (
    claim_verdict, evaluate, EveryTable, fmt, md_table, part_verdict)
from repatt_ros.tools.experiments.stats.power import check_power, MAX_N

PRECISION = "precision"


def _first(rows, n: int) -> list:
    return [r for r in rows if int(float(r.get("rep", 0))) < n]


def attach_precision(results, precision_rows, family) -> None:
    """Set ``power`` and ``precision`` on each not-shown check of ``family``; the labels at the precision n.

    ``precision_rows``: the precision table's rows, or None when it is not run.  Sets on
    each claim of ``family`` ``part_verdicts_precision`` and ``verdict_precision`` (None
    when no check of it was re-run).
    """
    for r in results:
        if r["id"] not in family:
            continue
        rerun = False
        for _, checks in r["parts"]:
            for c in checks:
                c.power, c.precision, c.precision_n = None, None, None
                if c.outcome != "not shown":
                    continue
                c.power = check_power(c)
                if precision_rows is None or c.power is None:
                    continue
                n = min(c.power["n80"] or MAX_N, MAX_N)
                again = evaluate(c.spec, EveryTable(_first(precision_rows, n)))
                if again.outcome != "untested":
                    c.precision, c.precision_n, rerun = again, n, True
        if rerun:
            labels = [part_verdict([c.precision.outcome if getattr(c, "precision", None) else c.outcome
                                    for c in checks]) for _, checks in r["parts"]]
            r["part_verdicts_precision"], r["verdict_precision"] = labels, claim_verdict(labels)
        else:
            r["part_verdicts_precision"], r["verdict_precision"] = None, None


def _power_cell(p) -> str:
    if p is None:
        return "n/a"
    if p["power_30"] is not None:
        return f"{100 * p['power_30']:.0f} % (to show the paper's {fmt(p['effect'], 4)} inside its band)"
    return f"smallest ratio detectable with 80 %: {fmt(p['detectable_30'])} (or 1 / that)"


def precision_section(results, precision_found: bool) -> list[str]:
    """Markdown section: each not-shown check's power at n = 30, n80 and its outcome in the precision run."""
    body = []
    for r in results:
        for _, checks in r["parts"]:
            for c in checks:
                p = getattr(c, "power", None)
                if c.outcome != "not shown" or p is None:
                    continue
                n80 = "over 500" if p["n80"] is None else str(p["n80"])
                basis = "the paper's" if p["effect_from"] == "paper" else "the observed"
                again = getattr(c, "precision", None)
                redo = (f"**{again.outcome}** at n = {c.precision_n}: {again.project}; {again.test}"
                        if again else ("not in the precision run" if precision_found else "not yet run"))
                body.append([r["id"], c.label, _power_cell(p),
                             f"{n80} ({basis} effect {fmt(p['effect'], 4)})", redo])
    lines = ["## Power and the precision run", "",
             "Every check of C1-C6 that is *not shown* at the paper's 30 repetitions: the power those "
             "30 had to detect the paper's effect where the paper states one (else the smallest "
             "effect a one-sided decision detects with 80 % power), the repetitions n80 that give "
             "80 % power (at the paper's effect, else at the effect observed here, in its direction; "
             "at most 500), and the outcome on the first n80 repetitions of the precision run "
             "(`reports/precision`, new seeds; `repatt_ros/tools/experiments/stats/power.py`). "
             "The paper's n stays the headline; the label at the precision n is the second column of "
             "the verdicts.", ""]
    if not body:
        return lines + ["No check is not shown.", ""]
    return lines + md_table(["claim", "check", "power at n = 30", "n80", "precision run"], body) + [""]
