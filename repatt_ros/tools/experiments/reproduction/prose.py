"""Evidence prose that cannot drift: each statement of fact tied to the computed results.

A claim's ``evidence`` in ``config/claims.yaml`` is fixed text; its ``facts`` list what
that text asserts, each as ``says`` (words of the evidence, which must appear in it) and a
condition on the evaluated claim that must be true.  :func:`problems` returns one line per
fact that the numbers contradict (or whose words are no longer in the text), so that the
report shows them and ``test_reproduction`` fails on them.

Conditions (keys of a fact besides ``says``):

=================================== ==========================================================
``check: L, outcome: O``            check labelled L has outcome O (or one of a list)
``check: L, estimate: S``           its point estimate is ``above 1``, ``below 1``,
                                    ``below paper`` or ``above paper`` (the paper's number)
``check: L, ci_contains: x``        its 95 % CI contains x
``check: L, ci: S``                 its whole 95 % CI is ``below paper``, ``above paper``,
                                    ``below 1`` or ``above 1``
``part: P, verdict: V``             part P is labelled V (or one of a list)
``part: P, none: O``                no check of part P has outcome O
``part: P, holds: n``               exactly n checks of part P hold
``part: P, largest_p_at: D``        the check of part P with the largest p is on distribution D
                                    (its label starts with D's name)
``claim: V``                        the claim is labelled V (or one of a list)
``compare: [a, b], distribution: d, ``a`` against ``b`` (names of
outcome: O``                        :data:`reproduction_claims.ALGORITHMS`) in exp 1's d,
                                    Welch / log-rank: outcome O of a "faster" check
``sensitivity_queues: [q, ...]``    the noisy Rep-Att queue sizes the sensitivity study ran
``filter_costs_more: true``         on every distribution of the study, the filter's delay
                                    (noise-free Q40 / noise-free Q1) is significant (p < 0.05)
                                    and larger than the noise's cost at Q = 40
``noise_costs_more: true``          on every distribution, the noise's cost at Q = 40 is
                                    larger than the filter's delay (what C5 said before)
``noise_not_shown: true``           on no distribution is the noise's cost at Q = 40
                                    significant (noisy Q40 against noise-free Q40, p >= 0.05)
``filters_same_at_q: Q``            the block, sliding and adjacent filters
                                    (:mod:`repatt_ros.core.gradient_filter`) give the same
                                    gradients at queue size Q (on a fixed noisy sequence)
``filters_differ_at_q: Q``          the opposite: some filter gives other gradients at Q
``under: R, check: L, outcome: O``  under every condition of the re-evaluated table of role R
                                    (``reproduction.REEVALUATED``) that has runs for check L,
                                    its outcome is O (or one of a list)
``under: R, check: L, at: C,``      under condition C alone, check L's outcome is O
``outcome: O``
``under: R, check: L, largest_at: C`` check L's estimate is largest under condition C
``under: R, check: L, below_default: [C, ...]`` its estimate is below the default's under each C
``under: R, same_as_default: [C, ...]`` each condition C's rows have the T90 of the default's,
                                    repetition by repetition (a control that cannot act)
``under: R, check: L, vs_default: [C, ...], significant: B`` the check's estimate under each C
                                    differs from the default's significantly (B true) or not
                                    (two-sided z-test of the log of their ratio, p < 0.05, the
                                    two taken as independent samples)
``under: R, none_all: O``           under no condition of R is every check of the claim that
                                    has runs there at outcome O
``sensitivity_worlds: [w, ...]``    the world sizes (m) the sensitivity study ran
=================================== ==========================================================
"""
from __future__ import annotations

import math

import numpy as np
from scipy import stats as _st

from repatt_ros.core.gradient_filter import filter_update, make_filter_state
from repatt_ros.core.options import FILTER_CODES
from repatt_ros.tools.experiments.reproduction import claims as rc
from repatt_ros.tools.experiments.reproduction.checks import ALPHA, evaluate
from repatt_ros.tools.experiments.reproduction.conditions import reevaluate
from repatt_ros.tools.experiments.reproduction.figures import filter_costs
from repatt_ros.tools.experiments.stats.summary import number


def _one_of(value, wanted) -> bool:
    return value in (wanted if isinstance(wanted, (list, tuple)) else [wanted])


def _check(result, label):
    for _, checks in result["parts"]:
        for c in checks:
            if c.label == label:
                return c
    return None


def _estimate(c, side) -> bool:
    if c.effect is None:
        return False
    est = c.effect[0]
    ref = c.paper_effect if side.endswith("paper") else 1.0
    if ref is None:
        return False
    return est > ref if side.startswith("above") else est < ref


def _fact_check(fact, result) -> str | None:
    c = _check(result, fact["check"])
    if c is None:
        return f"no check labelled {fact['check']!r}"
    if "outcome" in fact and not _one_of(c.outcome, fact["outcome"]):
        return f"{c.label}: outcome {c.outcome}, not {fact['outcome']}"
    if "estimate" in fact and not _estimate(c, fact["estimate"]):
        return f"{c.label}: estimate {c.effect and round(c.effect[0], 4)} is not {fact['estimate']}"
    if "ci" in fact:
        side = fact["ci"]
        ref = c.paper_effect if side.endswith("paper") else 1.0
        ok = c.effect is not None and ref is not None and (
            c.effect[2] < ref if side.startswith("below") else c.effect[1] > ref)
        if not ok:
            ci = c.effect and (round(c.effect[1], 4), round(c.effect[2], 4))
            return f"{c.label}: 95 % CI {ci} is not wholly {side}"
    if "ci_contains" in fact:
        x = float(fact["ci_contains"])
        if c.effect is None or not c.effect[1] <= x <= c.effect[2]:
            ci = c.effect and (round(c.effect[1], 4), round(c.effect[2], 4))
            return f"{c.label}: 95 % CI {ci} misses {x:g}"
    return None


def _fact_part(fact, result) -> str | None:
    for (name, checks), verdict in zip(result["parts"], result["part_verdicts"]):
        if name != fact["part"]:
            continue
        if "verdict" in fact and not _one_of(verdict, fact["verdict"]):
            return f"part {name!r} is {verdict}, not {fact['verdict']}"
        if "none" in fact and any(c.outcome == fact["none"] for c in checks):
            return f"part {name!r} has a check that is {fact['none']}"
        if "largest_p_at" in fact:
            ps = [(c.p_difference if c.p_difference is not None else c.p, c) for c in checks]
            top = max((x for x in ps if x[0] is not None), key=lambda x: x[0], default=(None, None))[1]
            want = rc.DIST_NAMES.get(fact["largest_p_at"], fact["largest_p_at"])
            if top is None or not top.label.startswith(f"{want}:"):
                return f"part {name!r}: the largest p is {top and top.label!r}'s, not {want}'s"
        held = sum(c.outcome == "holds" for c in checks)
        if "holds" in fact and held != int(fact["holds"]):
            return f"part {name!r}: {held} checks hold, not {fact['holds']}"
        return None
    return f"no part named {fact['part']!r}"


def _fact_compare(fact, tables) -> str | None:
    a, b = fact["compare"]
    spec = rc.faster(rc.EXP1, fact["distribution"], a, b)
    c = evaluate(spec, tables)
    if not _one_of(c.outcome, fact["outcome"]):
        return f"{c.label} ({fact['distribution']}): {c.outcome} ({c.test}), not {fact['outcome']}"
    return None


def _sensitivity_queues(extras) -> list | None:
    found = (extras or {}).get("sensitivity")
    if not found:
        return None
    qs = {number(r.get("queue")) for r in found[1]
          if r.get("variant") == "rep_att" and r.get("comm") == "noisy_sound"}
    return sorted(qs)


def _costs(extras):
    costs = filter_costs(extras)
    if not costs:
        return None, "the sensitivity study has no filter cells"
    for d, c in costs.items():
        if c["filter"] is None or c["noise"] is None:
            return None, f"{d}: a filter cell has too few runs"
    return costs, None


def _filter_costs_more(extras, noise_more: bool = False) -> str | None:
    costs, why = _costs(extras)
    if why:
        return why
    for d, c in costs.items():
        f, n = c["filter"], c["noise"]
        filter_more = f.faster[0] < ALPHA and f.ratio["ratio"] > 1.0 and f.ratio["ratio"] > n.ratio["ratio"]
        if filter_more == noise_more:
            return (f"{d}: the filter's delay {f.ratio['ratio']:.3f} (p = {f.faster[0]:.3g}) against the "
                    f"noise's {n.ratio['ratio']:.3f} (p = {n.faster[0]:.3g})")
    return None


def _noise_not_shown(extras) -> str | None:
    costs, why = _costs(extras)
    if why:
        return why
    for d, c in costs.items():
        if c["noise"].faster[0] < ALPHA:
            n = c["noise"]
            return f"{d}: the noise's cost at Q = 40 is {n.ratio['ratio']:.3f}, p = {n.faster[0]:.3g}"
    return None


def _filters_same(q: int) -> str | None:
    readings = np.random.default_rng(0).normal(50.0, 3.0, 12 * q + 8)
    out = {}
    for name, code in FILTER_CODES.items():
        f = make_filter_state(1, q)
        out[name] = np.array([filter_update(f, 0, 0, x, code) for x in readings])
    ref = out["block"]
    differ = [name for name, g in out.items() if not np.allclose(g, ref, rtol=0, atol=1e-12)]
    return f"at Q = {q} the {', '.join(differ)} filter differs from block" if differ else None


def _conditions(fact, result, extras):
    """{condition: Check of fact's check} under each condition of role ``fact['under']`` that has its runs."""
    found = (extras or {}).get(fact["under"])
    if not found:
        return None
    return {r["condition"]: r["checks"][fact["check"]] for r in reevaluate(result, found[1])
            if fact["check"] in r["checks"]}


def _same_as_default(fact, extras) -> str | None:
    found = (extras or {}).get(fact["under"])
    if not found:
        return f"no table for {fact['under']!r}"
    rows = found[1]

    def times(choice):
        return {(r["distribution"], r["algorithm"], r["rep"]): r["t90"] for r in rows
                if r.get("choice") == choice}
    base = times("default")
    for choice in fact["same_as_default"]:
        mine = times(choice)
        if not mine or any(base.get(k) != v for k, v in mine.items()):
            return f"{choice}: its runs are not the default's"
    return None


def _vs_default(fact, per) -> str | None:
    ref = next((c for lab, c in per.items() if lab.endswith("=default")), None)
    if ref is None or ref.se_log is None:
        return f"{fact['check']}: no default to compare with"
    want = bool(fact.get("significant", False))
    for lab in fact["vs_default"]:
        c = per.get(lab)
        if c is None or c.se_log is None:
            return f"{fact['check']}: no estimate under {lab}"
        z = (math.log(c.effect[0]) - math.log(ref.effect[0])) / math.hypot(c.se_log, ref.se_log)
        p = float(2.0 * _st.norm.sf(abs(z)))
        if (p < ALPHA) != want:
            return f"{fact['check']} under {lab} against the default: p = {p:.3g}"
    return None


def _none_all(fact, result, extras) -> str | None:
    found = (extras or {}).get(fact["under"])
    if not found:
        return f"no table for {fact['under']!r}"
    for r in reevaluate(result, found[1]):
        if r["outcomes"] and all(_one_of(o, fact["none_all"]) for _, o in r["outcomes"]):
            return f"under {r['condition']} every check is {fact['none_all']}"
    return None


def _fact_under(fact, result, extras) -> str | None:
    if "same_as_default" in fact:
        return _same_as_default(fact, extras)
    if "none_all" in fact:
        return _none_all(fact, result, extras)
    if _check(result, fact["check"]) is None:
        return f"no check labelled {fact['check']!r}"
    per = _conditions(fact, result, extras)
    if not per:
        return f"no condition of {fact['under']!r} tests {fact['check']!r}"
    if "at" in fact:
        c = per.get(fact["at"])
        if c is None or not _one_of(c.outcome, fact["outcome"]):
            got = c.outcome if c else "no runs"
            return f"{fact['check']} under {fact['at']}: {got}, not {fact['outcome']}"
        return None
    if "outcome" in fact:
        bad = {lab: c.outcome for lab, c in per.items() if not _one_of(c.outcome, fact["outcome"])}
        return f"{fact['check']}: {bad}" if bad else None
    if "largest_at" in fact:
        top = max(per, key=lambda lab: per[lab].effect[0])
        return None if top == fact["largest_at"] else f"{fact['check']}: largest under {top}"
    if "vs_default" in fact:
        return _vs_default(fact, per)
    if "below_default" in fact:
        ref = next((c for lab, c in per.items() if lab.endswith("=default")), None)
        bad = [lab for lab in fact["below_default"] if lab not in per or ref is None
               or per[lab].effect[0] >= ref.effect[0]]
        return f"{fact['check']}: not below the default under {bad}" if bad else None
    raise ValueError(f"a fact 'under' with no condition: {fact}")


def fact_problem(fact: dict, result: dict, tables: dict, extras: dict) -> str | None:
    """Return why ``fact`` is false for the evaluated claim ``result`` (None when it holds)."""
    if "under" in fact:
        return _fact_under(fact, result, extras)
    if "check" in fact:
        return _fact_check(fact, result)
    if "part" in fact:
        return _fact_part(fact, result)
    if "claim" in fact:
        return None if _one_of(result["verdict"], fact["claim"]) else \
            f"the claim is {result['verdict']}, not {fact['claim']}"
    if "compare" in fact:
        return _fact_compare(fact, tables)
    if "sensitivity_queues" in fact:
        qs = _sensitivity_queues(extras)
        want = sorted(float(q) for q in fact["sensitivity_queues"])
        return None if qs == want else f"the sensitivity study runs noisy Rep-Att at Q = {qs}, not {want}"
    if "sensitivity_worlds" in fact:
        found = (extras or {}).get("sensitivity")
        worlds = sorted({number(r.get("world_size")) for r in found[1]}) if found else None
        want = sorted(float(w) for w in fact["sensitivity_worlds"])
        return None if worlds == want else f"the sensitivity study ran worlds of {worlds} m, not {want}"
    if "filter_costs_more" in fact:
        return _filter_costs_more(extras)
    if "noise_costs_more" in fact:
        return _filter_costs_more(extras, noise_more=True)
    if "noise_not_shown" in fact:
        return _noise_not_shown(extras)
    if "filters_same_at_q" in fact:
        return _filters_same(int(fact["filters_same_at_q"]))
    if "filters_differ_at_q" in fact:
        q = int(fact["filters_differ_at_q"])
        return None if _filters_same(q) else f"at Q = {q} the block, sliding and adjacent filters agree"
    raise ValueError(f"a fact with no condition: {fact}")


def problems(result: dict, tables: dict, extras: dict) -> list[str]:
    """One line per fact of ``result['facts']`` that is false or whose words left the evidence."""
    text = " ".join(str(result.get("evidence", "")).split())
    out = []
    for fact in result.get("facts") or []:
        says = " ".join(str(fact.get("says", "")).split())
        if not says or says not in text:
            out.append(f"{result['id']}: the fact {says!r} is not in the evidence")
            continue
        why = fact_problem(fact, result, tables, extras)
        if why:
            out.append(f"{result['id']}: \"{says}\": {why}")
    return out
