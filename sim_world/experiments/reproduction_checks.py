"""The checks of a reproduction report: one tested statement each, and the verdict rules.

A check is a spec (a dict) evaluated against the committed tables (``{experiment name:
rows of its results.csv}``), so the same spec can be re-evaluated on another table (a
robustness or sensitivity experiment).  Rows are picked by *selectors*, ``{column: value
or [values]}`` on the standard columns every results.csv has (``variant``, ``comm``,
``queue``, ``distribution``, ``world_size``), never by level names, so a check finds its
runs in any experiment that ran them.  T90 values are seconds.

Kinds of spec (``kind``):

=============== =================================================================
faster          mean T90 of ``a`` below ``b``: Welch's t-test (two-sided p < 0.05)
ratio_value     mean T90 ratio a / b against the paper's number (95 % CI, delta method)
ratio_bound     the percentage 100 (a / b - 1) at most the paper's bound
grows           ratio a / b in ``second`` above the one in ``first`` (ratio of ratios)
within          band fraction within 1 m: ``a`` above ``b`` (Welch, bands experiments)
untested        no data can test it (``reason``)
=============== =================================================================

Outcomes of a check (:data:`OUTCOMES`): ``holds``, ``differs`` (a number outside the
CI, the estimate on the paper's side of 1), ``not shown`` (not significant),
``opposite`` (significant the other way, or a number whose CI lies on the other side of 1
from the paper's, or a bound exceeded significantly), ``untested`` (no data).
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math

from sim_world.experiments.band_report import within_test
from sim_world.experiments.statistics import (
    ratio_ci, ratio_of_ratios, reached_t90, same, summarise, welch_test)

OUTCOMES = ("holds", "differs", "not shown", "opposite", "untested")
VERDICTS = ("reproduced", "partly", "not reproduced", "contradicted")
ALPHA = 0.05


@dataclass
class Check:
    """One evaluated check: texts for the table, its outcome and its effect for the figure.

    ``effect``: (estimate, lo, hi) of a ratio (dimensionless) or None; ``paper_effect``:
    the paper's ratio where it quotes one; ``censored``: censored runs on (a, b).
    """

    label: str
    paper: str
    project: str
    test: str
    outcome: str
    spec: dict = field(default_factory=dict, repr=False)
    effect: tuple | None = None
    paper_effect: float | None = None
    censored: tuple = (0, 0)
    p: float | None = None


def part_verdict(outcomes) -> str:
    """Verdict of a part from its checks' outcomes (``untested`` ones left out).

    reproduced: every check holds; contradicted: any check is opposite; partly: some
    hold; not reproduced: none holds (or differs / not shown); ``untested`` when no
    check could be tested.
    """
    tested = [o for o in outcomes if o != "untested"]
    if not tested:
        return "untested"
    if all(o == "holds" for o in tested):
        return "reproduced"
    if "opposite" in tested:
        return "contradicted"
    if "holds" in tested:
        return "partly"
    return "not reproduced"


def claim_verdict(part_verdicts) -> str:
    """Verdict of a claim from its parts' verdicts (``untested`` parts left out).

    All tested parts alike: their verdict; any part reproduced or partly: partly;
    otherwise (not reproduced and contradicted parts): contradicted.  A claim with no
    tested part is ``not reproduced``.
    """
    tested = [v for v in part_verdicts if v != "untested"]
    if not tested:
        return "not reproduced"
    if all(v == tested[0] for v in tested):
        return tested[0]
    if any(v in ("reproduced", "partly") for v in tested):
        return "partly"
    return "contradicted"


# --------------------------------------------------------------------------- selection
def select(rows, where=None, sel=None) -> list:
    """Rows whose columns match every ``{column: value or [values]}`` of ``where`` and ``sel``."""
    want = {**(where or {}), **(sel or {})}

    def ok(row):
        for col, value in want.items():
            values = value if isinstance(value, (list, tuple)) else [value]
            if not any(same(row.get(col), v) or str(row.get(col)) == str(v) for v in values):
                return False
        return True

    return [r for r in rows or [] if ok(r)]


def _side(tables, side: dict):
    """(rows, reached T90 in s) of one side ``{table, where, sel}``; rows None without the table."""
    rows = tables.get(side["table"])
    if rows is None:
        return None, []
    chosen = select(rows, side.get("where"), side.get("sel"))
    return chosen, reached_t90(chosen)


def md_table(header, body) -> list[str]:
    """Markdown table lines of a header and rows of cells."""
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    return lines + ["| " + " | ".join(str(c) for c in row) + " |" for row in body]


def fmt(value, digits=3) -> str:
    """``value`` with ``digits`` decimals, "n/a" for None or NaN."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    return f"{value:.{digits}f}"


def fmt_p(p) -> str:
    """Format a p-value to three significant digits ("< 1e-300" below that)."""
    if p is None or math.isnan(p):
        return "n/a"
    return "< 1e-300" if p < 1e-300 else f"{p:.3g}"


def _welch_text(w, censored) -> str:
    text = f"Welch t = {w['t']:.2f}, df = {w['df']:.1f}, p = {fmt_p(w['p'])}, n = {w['n_a']}/{w['n_b']}"
    if any(censored):
        text += f"; censored {censored[0]}/{censored[1]} (excluded)"
    return text


def _untested(spec, label, paper, why) -> Check:
    return Check(label, paper, why, "", "untested", spec)


# --------------------------------------------------------------------------- evaluation
def evaluate(spec: dict, tables: dict) -> Check:
    """Evaluate one check ``spec`` against ``tables`` ({name: rows or None})."""
    kind = spec["kind"]
    label, paper = spec.get("label", ""), spec.get("paper_text", "")
    if kind == "untested":
        return _untested(spec, label, paper, spec.get("reason", "no data"))
    if kind == "within":
        return _within(spec, tables, label, paper)
    if kind == "grows":
        return _grows(spec, tables, label, paper)
    rows_a, a = _side(tables, {**spec, "sel": spec["a"]})
    rows_b, b = _side(tables, {**spec, "sel": spec["b"]})
    if rows_a is None or rows_b is None:
        return _untested(spec, label, paper, f"not yet run ({spec['table']})")
    if len(a) < 2 or len(b) < 2:
        return _untested(spec, label, paper, "fewer than 2 runs reached 90 %")
    censored = (summarise(rows_a)["n_censored"], summarise(rows_b)["n_censored"])
    w, r = welch_test(a, b), ratio_ci(a, b)
    if w is None:
        return _untested(spec, label, paper, "no variance")
    effect = (r["ratio"], r["lo"], r["hi"])
    test = _welch_text(w, censored)
    if kind == "faster":
        sig = w["p"] < ALPHA
        outcome = ("holds" if w["t"] < 0 else "opposite") if sig else "not shown"
        project = f"{fmt(r['ratio'])} ({fmt(r['lo'])} to {fmt(r['hi'])})"
        return Check(label, paper or "a < b, p < 0.05", project, test, outcome, spec, effect, None, censored,
                     w["p"])
    show = spec.get("show", "ratio")
    paper_ratio = float(spec["paper"])
    if kind == "ratio_value":
        inside = r["lo"] <= paper_ratio <= r["hi"]
        other_side = (r["hi"] < 1.0 <= paper_ratio) or (r["lo"] > 1.0 >= paper_ratio)
        outcome = "holds" if inside else ("opposite" if other_side else "differs")
    elif kind == "ratio_bound":
        if r["ratio"] <= paper_ratio:
            outcome = "holds"
        else:
            outcome = "opposite" if r["lo"] > paper_ratio else "not shown"
    else:
        raise ValueError(f"unknown check kind {kind!r}")
    return Check(label, paper, _show(r, show), test, outcome, spec, effect, paper_ratio, censored, w["p"])


def _show(r, show) -> str:
    """Format a ratio CI as the paper states its number: ratio, percentage more, or reduction."""
    if show == "percent":
        return f"{r['percent']:+.1f} % ({r['percent_lo']:+.1f} to {r['percent_hi']:+.1f})"
    if show == "reduction":
        return (f"{100 * (1 - r['ratio']):.1f} % ({100 * (1 - r['hi']):.1f} to "
                f"{100 * (1 - r['lo']):.1f})")
    return f"{fmt(r['ratio'], 2)}x ({fmt(r['lo'], 2)} to {fmt(r['hi'], 2)})"


def _grows(spec, tables, label, paper) -> Check:
    """Ratio a / b of ``second`` over that of ``first`` above 1 (delta method on logs)."""
    samples = []
    for which in ("first", "second"):
        part = spec[which]
        for s in ("a", "b"):
            rows, t = _side(tables, {**part, "sel": part[s]})
            if rows is None:
                return _untested(spec, label, paper, f"not yet run ({part['table']})")
            if len(t) < 2:
                return _untested(spec, label, paper, "fewer than 2 runs reached 90 %")
            samples.append(t)
    rr = ratio_of_ratios(*samples)
    sig = rr["p"] < ALPHA
    outcome = ("holds" if rr["ratio"] > 1 else "opposite") if sig else "not shown"
    project = (f"{fmt(rr['ratio'])} ({fmt(rr['lo'])} to {fmt(rr['hi'])}); "
               f"{fmt(rr['ratio_1'], 2)} -> {fmt(rr['ratio_2'], 2)}")
    test = f"delta method on log means, z = {rr['z']:.2f}, p = {fmt_p(rr['p'])}"
    return Check(label, paper or "ratio of ratios > 1", project, test, outcome, spec,
                 (rr["ratio"], rr["lo"], rr["hi"]), None)


def _within(spec, tables, label, paper) -> Check:
    """Fraction of time within 1 m: level ``a`` above ``b`` (Welch, two-sided p < 0.05)."""
    rows = tables.get(spec["table"])
    if rows is None:
        return _untested(spec, label, paper, f"not yet run ({spec['table']})")
    key = spec.get("level_key", "algorithm")
    if not select(rows, sel={key: spec["a"]}) or not select(rows, sel={key: spec["b"]}):
        return _untested(spec, label, paper, "no runs of both levels")
    r = within_test(rows, spec["a"], spec["b"], 1.0, key)
    sig = r["p_two_sided"] < ALPHA
    outcome = ("holds" if r["mean_a"] > r["mean_b"] else "opposite") if sig else "not shown"
    project = f"{r['mean_a']:.3f} vs {r['mean_b']:.3f} of the time"
    test = f"Welch t = {r['t']:.2f}, p = {fmt_p(r['p_two_sided'])}, n = {r['n_a']}/{r['n_b']}"
    return Check(label, paper or "a > b, p < 0.05", project, test, outcome, spec)
