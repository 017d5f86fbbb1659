"""The checks of a reproduction report: one tested statement each, and the labelling rules.

A check is a spec (a dict) evaluated against the committed tables (``{experiment name:
rows of its results.csv}``), so the same spec can be re-evaluated on another table (a
robustness or sensitivity experiment).  Rows are picked by *selectors*, ``{column: value
or [values]}`` on the standard columns every results.csv has (``variant``, ``comm``,
``queue``, ``distribution``, ``world_size``), never by level names, so a check finds its
runs in any experiment that ran them.  T90 values are seconds.

Kinds of spec (``kind``) and the test that decides each (:data:`ALPHA` two-sided,
:data:`ALPHA_ONE` one-sided, so that every outcome can be read off the printed 95 % CI):

=============== =================================================================
faster          ``a`` faster than ``b``: Welch's t-test, two-sided p < 0.05
ratio_value     ratio a / b equal to the paper's number within ``tolerance`` (relative,
                default :data:`TOLERANCE`): holds when TOST (two one-sided t-tests on
                log a / b, each at 0.025) puts the ratio inside the band, differs when
                a one-sided test puts it outside
ratio_bound     ratio a / b at most the paper's bound: holds when the one-sided test
                puts it below, opposite when the one-sided test puts it above
grows           ratio a / b in ``second`` above the one in ``first`` (ratio of ratios,
                delta method, z-test, two-sided p < 0.05)
within          band fraction within 1 m: ``a`` above ``b`` (Welch, bands experiments)
untested        no data can test it (``reason``)
=============== =================================================================

Censored runs (no T90 by the cap) are never dropped: where a side has one, ``faster`` is
decided by the log-rank test and the ratios are of restricted mean times up to the cap
(:mod:`repatt_ros.tools.experiments.stats.survival`; normal quantiles), else of mean T90 (delta
method on the log, Welch-Satterthwaite df).

Outcomes of a check (:data:`OUTCOMES`): ``holds``, ``differs`` (another size: outside a
value's band), ``not shown`` (no test decided), ``opposite`` (decided the other way: the
other direction, a bound exceeded, a value on the other side of 1), ``untested``.  Each
:class:`Check` keeps the p of the test that decided it (for ``not shown``: the nearest)
and its threshold ``alpha``, so that :func:`holm_outcomes` can correct a family of them.
Labels of parts and claims: :func:`part_verdict`, :func:`claim_verdict` (:data:`LABELS`).
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math

from scipy import stats as _st

from repatt_ros.tools.experiments.reports.bands import within_test
from repatt_ros.tools.experiments.stats import survival
from repatt_ros.tools.experiments.stats.multiple import holm
from repatt_ros.tools.experiments.stats.summary import (
    _log_mean_var, ratio_ci, ratio_of_ratios, reached_t90, same, summarise, welch_test)

OUTCOMES = ("holds", "differs", "not shown", "opposite", "untested")
#: outcomes that contradict the paper (any of them shows in a part's label)
CONTRA = ("differs", "opposite")
LABELS = ("reproduced", "reproduced in part", "not shown", "contradicted in part", "contradicted",
          "untested")
ALPHA = 0.05            # two-sided tests
ALPHA_ONE = ALPHA / 2   # one-sided tests: the side of the two-sided 95 % CI
TOLERANCE = 0.10        # a value check's default band: the paper's number +- 10 % (relative)


@dataclass
class Check:
    """One evaluated check: texts for the table, its outcome and its effect for the figure.

    ``effect``: (estimate, lo, hi) of a ratio (dimensionless) or None; ``paper_effect``:
    the paper's ratio where it quotes one; ``censored``: censored runs on (a, b); ``p``:
    the p of the test that decided the outcome (for ``not shown``: of the nearest one),
    ``alpha`` its threshold; ``p_holm`` (compared with :data:`ALPHA`) / ``outcome_holm``:
    after :func:`holm_outcomes`.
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
    alpha: float = ALPHA
    p_holm: float | None = None
    outcome_holm: str | None = None
    se_log: float | None = None     # standard error of log(effect), for the power of the check


def _label(items, full: str, contra_full: set, contra_any: set, holding: set) -> str:
    """Label of ``items`` (outcomes or labels): contradicted (in part), reproduced (in part), ..."""
    tested = [x for x in items if x != "untested"]
    if not tested:
        return "untested"
    if any(x in contra_any for x in tested):
        return "contradicted" if all(x in contra_full for x in tested) else "contradicted in part"
    if all(x == full for x in items):
        return "reproduced"
    if any(x in holding for x in tested):
        return "reproduced in part"
    return "not shown"


def part_verdict(outcomes) -> str:
    """Label of a part from its checks' outcomes (one of :data:`LABELS`).

    untested: no check tested; contradicted: every tested check differs or is opposite;
    contradicted in part: some do; reproduced: every check holds (none untested);
    reproduced in part: some hold (the others not shown or untested); not shown: none
    decided.
    """
    return _label(list(outcomes), "holds", set(CONTRA), set(CONTRA), {"holds"})


def claim_verdict(part_verdicts) -> str:
    """Label of a claim from its parts' labels, by the rule of :func:`part_verdict`.

    Any contradicted part shows: contradicted when every tested part is (wholly)
    contradicted, else contradicted in part; reproduced when every part is; reproduced in part when
    some part is reproduced (in part); untested when no part was tested; else not shown.
    An untested part keeps a claim from "reproduced" (:func:`untested_parts` names it).
    """
    return _label(list(part_verdicts), "reproduced", {"contradicted"},
                  {"contradicted", "contradicted in part"}, {"reproduced", "reproduced in part"})


def untested_parts(parts, part_verdicts) -> list[str]:
    """Names of the parts labelled untested (shown beside a claim's label)."""
    return [name for (name, _), v in zip(parts, part_verdicts) if v == "untested"]


def holm_outcomes(checks) -> None:
    """Holm-correct the p of every tested check in ``checks`` as one family; set ``p_holm``, ``outcome_holm``.

    A one-sided p (threshold :data:`ALPHA_ONE`) enters the family doubled, so that every
    adjusted p, ``p_holm``, compares with :data:`ALPHA`.  A decided outcome whose adjusted
    p is not below :data:`ALPHA` becomes ``not shown``.
    """
    checks = list(checks)
    scaled = [None if c.outcome == "untested" or c.p is None else min(1.0, c.p * ALPHA / c.alpha)
              for c in checks]
    for c, q in zip(checks, holm(scaled)):
        if q is None:
            c.p_holm, c.outcome_holm = None, c.outcome
            continue
        c.p_holm = q
        c.outcome_holm = c.outcome if c.outcome == "not shown" or q < ALPHA else "not shown"


# --------------------------------------------------------------------------- selection
class EveryTable(dict):
    """A tables mapping that answers every name with the same rows (one condition's, one run's)."""

    def __init__(self, rows):
        super().__init__()
        self.rows = rows

    def get(self, key, default=None):
        return self.rows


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


def _pair(tables, part: dict) -> "Pair | str":
    """Compare the two sides ``a``, ``b`` of ``part`` ({table, where, a, b}) in ``tables``.

    Returns a :class:`Pair`, or the reason it is untested: the table is not run, or a side
    has too few runs (:func:`compare_pair`).
    """
    rows = tables.get(part["table"])
    if rows is None:
        return f"not yet run ({part['table']})"
    where = part.get("where")
    pair = compare_pair(select(rows, where, part["a"]), select(rows, where, part["b"]))
    return pair if pair is not None else "fewer than 2 runs reached 90 % (or no variance)"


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


def _welch_text(w) -> str:
    return f"Welch t = {w['t']:.2f}, df = {w['df']:.1f}, p = {fmt_p(w['p'])}, n = {w['n_a']}/{w['n_b']}"


def _untested(spec, label, paper, why) -> Check:
    return Check(label, paper, why, "", "untested", spec)


# --------------------------------------------------------------------------- two samples
@dataclass
class Pair:
    """Two samples of a check, compared by mean T90 or, with a censored run, as survival data.

    ``ratio``: a / b with ``lo``, ``hi`` (95 % CI), ``se_log``, ``df``; ``faster``: (p
    two-sided, p that a is sooner, p that a is later, its text); ``basis``: the words for
    what the ratio is of; ``logs``: (log mean, var of that log) per side for a growth.
    """

    ratio: dict
    faster: tuple
    basis: str
    logs: tuple
    censored: tuple


def compare_pair(rows_a, rows_b) -> Pair | None:
    """Compare two sides' rows; None when a side has fewer than 2 runs (or, uncensored, no variance).

    No censored run: Welch's t-test and the ratio of mean T90 (:func:`ratio_ci`).  Any
    censored run: the log-rank test and the ratio of restricted mean times up to the
    largest censoring time (the cap) of either side, every run counted.
    """
    cens = (summarise(rows_a)["n_censored"], summarise(rows_b)["n_censored"])
    if any(cens):
        both = survival.compare_rows(rows_a, rows_b)
        if both is None or min(both["n"]) < 2 or cens[0] == len(rows_a) or cens[1] == len(rows_b):
            return None
        ma, mb, lr, cap = both["a"], both["b"], both["logrank"], both["cap"]
        if ma["var"] == 0.0 and mb["var"] == 0.0:
            return None
        text = (f"log-rank p = {fmt_p(lr['p'])}, n = {both['n'][0]}/{both['n'][1]}, censored "
                f"{cens[0]}/{cens[1]} (kept: restricted mean to the cap, {cap:g} s)")
        logs = tuple((math.log(m["rmst"]), m["var"] / m["rmst"] ** 2) for m in (ma, mb))
        return Pair(survival.rmst_ratio(ma, mb), (lr["p"], lr["p_sooner"], lr["p_later"], text),
                    "restricted mean time", logs, cens)
    a, b = reached_t90(rows_a), reached_t90(rows_b)
    w = welch_test(a, b)
    if w is None:
        return None
    return Pair(ratio_ci(a, b), (w["p"], w["p_less"], 1.0 - w["p_less"], _welch_text(w)),
                "mean T90", (_log_mean_var(a), _log_mean_var(b)), cens)


def one_sided(r: dict, bound: float) -> tuple[float, float]:
    """(p that the ratio is below ``bound``, p that it is above): t-tests on log r (df ``r['df']``)."""
    t = (math.log(r["ratio"]) - math.log(bound)) / r["se_log"]
    dist = _st.norm if math.isinf(r["df"]) else _st.t(r["df"])
    return float(dist.cdf(t)), float(dist.sf(t))


def value_outcome(r: dict, paper: float, tol: float) -> tuple[str, float, str]:
    """(outcome, p, test text) of a value check: TOST inside paper * (1 +- tol), else outside.

    holds: both one-sided tests (ratio above the lower edge, below the upper) at
    :data:`ALPHA_ONE` (the 95 % CI inside the band); differs: a one-sided test puts it
    below the lower or above the upper edge (the CI wholly outside), opposite when the CI
    is moreover on the other side of 1 from ``paper``; not shown otherwise (a wide CI never
    counts as agreement).
    """
    lo_edge, hi_edge = paper * (1.0 - tol), paper * (1.0 + tol)
    below_lo, above_lo = one_sided(r, lo_edge)
    below_hi, above_hi = one_sided(r, hi_edge)
    p_tost, p_out = max(above_lo, below_hi), min(below_lo, above_hi)
    band = f"[{lo_edge:.3g}, {hi_edge:.3g}]"
    if p_tost < ALPHA_ONE:
        return "holds", p_tost, f"TOST against {band}: p = {fmt_p(p_tost)}"
    if p_out < ALPHA_ONE:
        other = (r["hi"] < 1.0 <= paper) or (r["lo"] > 1.0 >= paper)
        return ("opposite" if other else "differs"), p_out, f"outside {band}: one-sided p = {fmt_p(p_out)}"
    return "not shown", min(p_tost, p_out), (f"TOST against {band}: p = {fmt_p(p_tost)}; "
                                             f"outside: one-sided p = {fmt_p(p_out)}")


def bound_outcome(r: dict, bound: float) -> tuple[str, float, str]:
    """(outcome, p, test text) of "the ratio is at most ``bound``": one-sided tests at :data:`ALPHA_ONE`."""
    below, above = one_sided(r, bound)
    if below < ALPHA_ONE:
        return "holds", below, f"one-sided p (below {bound:.4g}) = {fmt_p(below)}"
    if above < ALPHA_ONE:
        return "opposite", above, f"one-sided p (above {bound:.4g}) = {fmt_p(above)}"
    return "not shown", min(below, above), f"one-sided p (below {bound:.4g}) = {fmt_p(below)}"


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
    pair = _pair(tables, spec)
    if isinstance(pair, str):
        return _untested(spec, label, paper, pair)
    r = pair.ratio
    effect = (r["ratio"], r["lo"], r["hi"])
    if kind == "faster":
        p, p_sooner, p_later, test = pair.faster
        outcome = ("holds" if p_sooner < p_later else "opposite") if p < ALPHA else "not shown"
        project = f"{fmt(r['ratio'])} ({fmt(r['lo'])} to {fmt(r['hi'])})"
        return Check(label, paper or "a < b, p < 0.05", project, test, outcome, spec, effect, None,
                     pair.censored, p, ALPHA, se_log=r["se_log"])
    show = spec.get("show", "ratio")
    paper_ratio = float(spec["paper"])
    if kind == "ratio_value":
        outcome, p, test = value_outcome(r, paper_ratio, float(spec.get("tolerance", TOLERANCE)))
    elif kind == "ratio_bound":
        outcome, p, test = bound_outcome(r, paper_ratio)
    else:
        raise ValueError(f"unknown check kind {kind!r}")
    if pair.basis != "mean T90":
        test += f"; {pair.faster[3]}"
    return Check(label, paper, _show(r, show), test, outcome, spec, effect, paper_ratio, pair.censored,
                 p, ALPHA_ONE, se_log=r["se_log"])


def _show(r, show) -> str:
    """Format a ratio CI as the paper states its number: ratio, percentage more, or reduction."""
    if show == "percent":
        return f"{r['percent']:+.1f} % ({r['percent_lo']:+.1f} to {r['percent_hi']:+.1f})"
    if show == "reduction":
        return (f"{100 * (1 - r['ratio']):.1f} % ({100 * (1 - r['hi']):.1f} to "
                f"{100 * (1 - r['lo']):.1f})")
    return f"{fmt(r['ratio'], 2)}x ({fmt(r['lo'], 2)} to {fmt(r['hi'], 2)})"


def _grows(spec, tables, label, paper) -> Check:
    """Ratio a / b of ``second`` over that of ``first`` above 1 (delta method on logs, z-test)."""
    logs, cens = [], [0, 0]
    for which in ("first", "second"):
        pair = _pair(tables, spec[which])
        if isinstance(pair, str):
            return _untested(spec, label, paper, pair)
        logs += list(pair.logs)
        cens = [cens[0] + pair.censored[0], cens[1] + pair.censored[1]]
    rr = ratio_of_ratios(*logs, from_logs=True)
    sig = rr["p"] < ALPHA
    outcome = ("holds" if rr["ratio"] > 1 else "opposite") if sig else "not shown"
    project = (f"{fmt(rr['ratio'])} ({fmt(rr['lo'])} to {fmt(rr['hi'])}); "
               f"{fmt(rr['ratio_1'], 2)} -> {fmt(rr['ratio_2'], 2)}")
    test = f"delta method on log means, z = {rr['z']:.2f}, p = {fmt_p(rr['p'])}"
    if any(cens):
        test += f"; censored {cens[0]}/{cens[1]} (kept: restricted means to the cap)"
    return Check(label, paper or "ratio of ratios > 1", project, test, outcome, spec,
                 (rr["ratio"], rr["lo"], rr["hi"]), None, tuple(cens), rr["p"], ALPHA, se_log=rr["se_log"])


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
    return Check(label, paper or "a > b, p < 0.05", project, test, outcome, spec, None, None, (0, 0),
                 r["p_two_sided"], ALPHA)
