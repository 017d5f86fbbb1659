"""The precision run of the checks that are not shown at the paper's 30 repetitions, done one way.

For every check of C1-C6 whose headline outcome is ``not shown``, :func:`plan` gives the
repetitions that give 80 % power to *decide* it at the effect observed in the 30-run
tables (never at the paper's): the decision the observed effect points to (a difference
or, inside the equivalence band, no difference; a value inside or outside its band; a
bound kept or exceeded), its power at n = 30 and the n for 80 % (at least :data:`MIN_N`,
at most :data:`power.MAX_N`: beyond it the check is *out of reach*).  The power model is
:mod:`repatt_ros.tools.experiments.stats.power`'s (se of the log ratio scaled by
sqrt(30 / n), normal approximation).

:func:`attach_precision` evaluates each planned check on the first n repetitions of its
cells in the precision table (``reports/precision/results.csv``); a check whose n is out
of reach, or beyond the repetitions that table has, is said to be so and not re-run with
fewer.  The re-run checks are Holm-corrected as their own family
(:func:`reproduction_checks.holm_outcomes`), and the claim's label with their corrected
outcomes in place of "not shown" is its label *at the precision n*.  Every check of the
family with cells in the precision table is also evaluated on all its runs pooled (the
30-run table's and the precision table's): a secondary reading, printed as such.
"""
from __future__ import annotations

import math

from repatt_ros.tools.experiments.reproduction.checks import (
    band_edges, claim_verdict, EQUIVALENCE, evaluate, EveryTable, fmt, fmt_p, holm_outcomes, md_table,
    outcome_text, part_verdict, select, TOLERANCE)
from repatt_ros.tools.experiments.stats.power import (
    BASE_N, MAX_N, n_for, one_sided_power, POWER, se_at, tost_power)

PRECISION = "precision"
MIN_N = 30


def _first(rows, n: int) -> list:
    return [r for r in rows if int(float(r.get("rep", 0))) < n]


def _decision(check) -> tuple[str, object] | None:
    """Return (what the observed effect points to, its power as a function of the log's se), or None."""
    spec, est = check.spec, check.effect[0]
    kind = spec.get("kind")
    if kind in ("faster", "grows"):
        e = float(spec.get("equivalence", EQUIVALENCE))
        d = abs(math.log(est))
        if 1.0 - e < est < 1.0 + e:
            def both(se):
                return max(one_sided_power(d, se), tost_power(est, 1.0 - e, 1.0 + e, se))
            return f"a difference, or no difference within ±{100 * e:g} %", both
        return "a difference", lambda se: one_sided_power(d, se)
    if kind == "ratio_value":
        lo, hi = band_edges(spec)
        if lo < est < hi:
            return "inside the band", lambda se: tost_power(est, lo, hi, se)
        edge = lo if est <= lo else hi
        return "outside the band", lambda se: one_sided_power(math.log(est / edge), se)
    if kind in ("ratio_bound", "no_growth"):
        edge = band_edges(spec)[1] if kind == "ratio_bound" else 1.0 + float(spec.get("tolerance", TOLERANCE))
        side = "below" if est < edge else "above"
        return f"{side} the bound", lambda se: one_sided_power(math.log(est / edge), se)
    return None


def plan(check) -> dict | None:
    """Return the plan of one not-shown ratio check: decision, effect, power_30, n80, n (None: out of reach).

    ``n80``: the smallest n with 80 % power for the decision at the observed effect (None
    beyond :data:`MAX_N`); ``n``: max(:data:`MIN_N`, n80).
    """
    if check.se_log is None or not check.effect:
        return None
    found = _decision(check)
    if found is None:
        return None
    what, power = found
    n80 = n_for(lambda n: power(se_at(check.se_log, n)), POWER, MAX_N)
    return {"decision": what, "effect": check.effect[0], "power_30": power(check.se_log), "n80": n80,
            "n": None if n80 is None else max(MIN_N, n80)}


def _sides(spec) -> list[dict]:
    """Return the selections ({where, a or b}) of every sample a spec compares."""
    parts = [spec[k] for k in ("first", "second") if k in spec] or [spec]
    return [{"where": p.get("where"), "sel": p[s]} for p in parts for s in ("a", "b")]


def runs_in(spec, rows) -> int:
    """Return the fewest runs any sample of ``spec`` has among ``rows`` (0: not in them)."""
    if not rows:
        return 0
    return min(len(select(rows, s["where"], s["sel"])) for s in _sides(spec))


def _tables_of(spec) -> list[str]:
    return sorted({p["table"] for p in ([spec[k] for k in ("first", "second") if k in spec] or [spec])})


def attach_precision(results, precision_rows, family, tables=None) -> None:
    """Set ``plan``, ``precision``, ``precision_n``, ``precision_why`` and ``pooled`` on the family's checks.

    ``precision_rows``: the precision table's rows, or None when it is not run; ``tables``:
    the main tables, for the pooled reading (none without).  Sets on each claim of
    ``family`` ``part_verdicts_precision`` and ``verdict_precision`` (None when no check of
    it was re-run).
    """
    rerun = []
    for r in results:
        if r["id"] not in family:
            continue
        for _, checks in r["parts"]:
            for c in checks:
                c.plan, c.precision, c.precision_n, c.precision_why, c.pooled = None, None, None, None, None
                c.power = None
                have = runs_in(c.spec, precision_rows) if c.spec.get("kind") != "untested" else 0
                if have and tables is not None:
                    pooled = [row for t in _tables_of(c.spec) for row in (tables.get(t) or [])]
                    c.pooled = evaluate(c.spec, EveryTable(pooled + list(precision_rows)))
                    c.pooled_n = runs_in(c.spec, pooled + list(precision_rows))
                if c.outcome != "not shown":
                    continue
                c.plan = c.power = plan(c)
                if c.plan is None:
                    continue
                if c.plan["n"] is None:
                    c.precision_why = f"out of reach: over {MAX_N} repetitions a side; not re-run with fewer"
                elif precision_rows is None:
                    c.precision_why = "the precision run is not yet run"
                elif not have:
                    c.precision_why = "its cells are not in the precision run"
                elif have < c.plan["n"]:
                    c.precision_why = (f"the precision run has {have} repetitions, fewer than n = "
                                       f"{c.plan['n']}: not re-run with fewer")
                else:
                    again = evaluate(c.spec, EveryTable(_first(precision_rows, c.plan["n"])))
                    if again.outcome != "untested":
                        c.precision, c.precision_n = again, c.plan["n"]
                        rerun.append(c.precision)
    holm_outcomes(rerun)
    for r in results:
        if r["id"] not in family:
            continue
        redone = [c for _, checks in r["parts"] for c in checks if getattr(c, "precision", None)]
        if redone:
            labels = [part_verdict([c.precision.outcome_holm if getattr(c, "precision", None) else c.outcome
                                    for c in checks]) for _, checks in r["parts"]]
            r["part_verdicts_precision"], r["verdict_precision"] = labels, claim_verdict(labels)
        else:
            r["part_verdicts_precision"], r["verdict_precision"] = None, None


def precision_section(results, precision_found: bool) -> list[str]:
    """Markdown: each not-shown check's plan and precision outcome, then the pooled secondary reading."""
    body, pooled = [], []
    for r in results:
        for _, checks in r["parts"]:
            for c in checks:
                p = getattr(c, "plan", None)
                if c.outcome == "not shown" and p is not None:
                    again = getattr(c, "precision", None)
                    if again:
                        redo = (f"**{again.shown}** at n = {c.precision_n}: {again.project}; {again.test}; "
                                f"Holm p = {fmt_p(again.p_holm)}: "
                                f"**{outcome_text(again.outcome_holm, again.spec)}**")
                    else:
                        redo = c.precision_why or ("not in the precision run" if precision_found else
                                                   "not yet run")
                    n = "out of reach (over 500)" if p["n"] is None else str(p["n"])
                    body.append([r["id"], c.label, f"{fmt(p['effect'], 4)}: {p['decision']}",
                                 f"{100 * p['power_30']:.0f} %", n, redo])
                if getattr(c, "pooled", None) is not None:
                    pooled.append([r["id"], c.label, f"{c.shown} (n = {BASE_N})", c.pooled_n,
                                   f"{c.pooled.project}; {c.pooled.test}", c.pooled.shown])
    lines = ["## Power and the precision run", "",
             "Every check of C1-C6 that is *not shown* at the paper's 30 repetitions, planned one way: the "
             "decision the effect observed in the 30-run tables points to, the power those 30 had for it, "
             "and the repetitions n that give it 80 % power (at least 30; over 500 is out of reach; "
             "`repatt_ros/tools/experiments/stats/power.py`), then the outcome on the first n repetitions of "
             "the precision run (`reports/precision`, new seeds), Holm-corrected over the re-run checks. A "
             "check whose n the precision run does not reach is said to be so, not re-run with fewer. The "
             "paper's n stays the headline; the label at the precision n is a column of the verdicts.", ""]
    if not body:
        lines += ["No check is not shown.", ""]
    else:
        lines += md_table(["claim", "check", "observed effect: decision", "power at n = 30", "planned n",
                           "precision run (Holm over the re-run checks)"], body) + [""]
    if pooled:
        lines += ["*Secondary reading, not a verdict*: every check of C1-C6 with cells in the precision run, "
                  "on all its runs pooled (the 30-run table's and the precision run's; runs per sample: the "
                  "fewest of its samples).", ""]
        lines += md_table(["claim", "check", "headline", "runs pooled", "all runs pooled (95 % CI); test",
                           "outcome on all runs"], pooled) + [""]
    return lines
