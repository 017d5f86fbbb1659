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
faster          ``a`` faster than ``b``: Welch's t-test, two-sided p < 0.05; when not
                significant, TOST inside 1 +- ``equivalence`` (:data:`EQUIVALENCE`)
                gives ``no difference``
ratio_value     the paper's number within its band (``tolerance``, relative, on the
                quantity the paper quotes: ``band_on`` / ``show`` ``percent`` (100 (r -
                1)), ``reduction`` (100 (1 - r)) or ``ratio``; :func:`band_edges`):
                holds when TOST (two one-sided t-tests on log a / b, each at 0.025)
                puts the ratio inside the band, differs when a one-sided test puts it
                outside
ratio_bound     ratio a / b at most the paper's bound, with the same tolerance as the
                value of that number (the bound is the top of its band): holds when the
                one-sided test puts it below that edge, opposite when above
grows           ratio a / b in ``second`` above the one in ``first`` (ratio of ratios,
                delta method, z-test, two-sided p < 0.05; equivalence as ``faster``)
no_growth       that ratio of ratios at most 1 within ``tolerance`` (a bound on a growth)
within          band fraction within 1 m: ``a`` above ``b`` (Welch, bands experiments)
untested        no data can test it (``reason``)
=============== =================================================================

Censored runs (no T90 by the cap) are never dropped: where a side has one, ``faster`` is
decided by the log-rank test and the ratios are of restricted mean times up to the cap
(:mod:`repatt_ros.tools.experiments.stats.survival`; normal quantiles), else of mean T90 (delta
method on the log, Welch-Satterthwaite df).  Where a side is censored beyond
``censored_max`` (:data:`CENSORED_MAX`) of its runs, no decision is taken on restricted
means: the outcome is :data:`NOT_DECIDABLE`, printed with the censored shares, the
log-rank p and the ratio over the finished runs.

Outcomes of a check (:data:`OUTCOMES`): ``holds``, ``differs`` (another size: outside a
value's band), ``no difference`` (a claimed difference the data bound inside the
equivalence band), ``not shown`` (no test decided), :data:`NOT_DECIDABLE`, ``opposite``
(decided the other way: the other direction, a bound exceeded, a value on the other side
of 1), ``untested``.  Each :class:`Check` keeps the p of the test that decided it (for
``not shown``: the nearest) and its threshold ``alpha``, so that :func:`holm_outcomes` can
correct a family of them.  Labels of parts and claims: :func:`part_verdict`,
:func:`claim_verdict` (:data:`LABELS`).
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

NOT_DECIDABLE = "not decidable (censored)"
OUTCOMES = ("holds", "differs", "no difference", "not shown", NOT_DECIDABLE, "opposite", "untested")
#: outcomes that contradict the paper (any of them shows in a part's label)
CONTRA = ("differs", "opposite", "no difference")
LABELS = ("reproduced", "reproduced in part", "not shown", "contradicted in part", "contradicted",
          "untested")
ALPHA = 0.05            # two-sided tests
ALPHA_ONE = ALPHA / 2   # one-sided tests: the side of the two-sided 95 % CI
TOLERANCE = 0.10        # a value check's default band: the quoted number +- 10 % (relative)
EQUIVALENCE = 0.10      # a directional check's equivalence band: the ratio within 1 +- 10 %
CENSORED_MAX = 0.20     # above this share of censored runs on a side, no decision on restricted means
#: the kinds whose outcome depends on the band, and the spec key that holds it
BAND_KEY = {"ratio_value": "tolerance", "ratio_bound": "tolerance", "no_growth": "tolerance",
            "faster": "equivalence", "grows": "equivalence"}


@dataclass
class Check:
    """One evaluated check: texts for the table, its outcome and its effect for the figure.

    ``effect``: (estimate, lo, hi) of a ratio (dimensionless) or None; ``paper_effect``:
    the paper's ratio where it quotes one; ``censored``: censored runs on (a, b); ``p``:
    the p of the test that decided the outcome (for ``not shown``: of the nearest one),
    ``alpha`` its threshold; ``p_holm`` (compared with :data:`ALPHA`) / ``outcome_holm``:
    after :func:`holm_outcomes`; ``band``: the band the outcome was judged on, in the
    paper's terms ("" for none); ``p_difference``: a directional check's two-sided p of
    the difference (``p`` itself unless TOST decided "no difference").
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
    band: str = ""
    p_difference: float | None = None   # a directional check's two-sided p of the difference

    @property
    def shown(self) -> str:
        """Return the outcome as the tables print it ("no difference (equivalent within +-10 %)")."""
        return outcome_text(self.outcome, self.spec)


def outcome_text(outcome: str, spec: dict | None = None) -> str:
    """Return ``outcome`` with its band where the words need it (``no difference``)."""
    if outcome == "no difference":
        e = float((spec or {}).get("equivalence", EQUIVALENCE))
        return f"no difference (equivalent within ±{100 * e:g} %)"
    return outcome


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

    untested: no check tested; contradicted: every tested check differs, is opposite or
    shows no difference where one is claimed; contradicted in part: some do; reproduced:
    every check holds (none untested); reproduced in part: some hold (the others not
    shown, not decidable or untested); not shown: none decided.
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
    """Holm-correct the p of the decidable checks in ``checks``, one family; set ``p_holm``, ``outcome_holm``.

    A one-sided p (threshold :data:`ALPHA_ONE`) enters the family doubled, so that every
    adjusted p, ``p_holm``, compares with :data:`ALPHA`.  A decided outcome whose adjusted
    p is not below :data:`ALPHA` becomes ``not shown``.  Untested and not decidable checks
    (no p) stay out of the family.
    """
    checks = list(checks)
    scaled = [None if c.outcome in ("untested", NOT_DECIDABLE) or c.p is None
              else min(1.0, c.p * ALPHA / c.alpha) for c in checks]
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


def _sides(tables, part: dict):
    """Return (rows of a, rows of b) of ``part`` ({table, where, a, b}) in ``tables``, or why not."""
    rows = tables.get(part["table"])
    if rows is None:
        return f"not yet run ({part['table']})"
    where = part.get("where")
    return select(rows, where, part["a"]), select(rows, where, part["b"])


def _pair(tables, part: dict) -> "Pair | str":
    """Compare the two sides ``a``, ``b`` of ``part`` ({table, where, a, b}) in ``tables``.

    Returns a :class:`Pair`, or the reason it is untested: the table is not run, or a side
    has too few runs (:func:`compare_pair`).
    """
    sides = _sides(tables, part)
    if isinstance(sides, str):
        return sides
    pair = compare_pair(*sides)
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
    what the ratio is of; ``logs``: (log mean, var of that log) per side for a growth;
    ``censored``: censored runs per side; ``n``: runs per side.
    """

    ratio: dict
    faster: tuple
    basis: str
    logs: tuple
    censored: tuple
    n: tuple = (0, 0)


def compare_pair(rows_a, rows_b) -> Pair | None:
    """Compare two sides' rows; None when a side has fewer than 2 runs (or, uncensored, no variance).

    No censored run: Welch's t-test and the ratio of mean T90 (:func:`ratio_ci`).  Any
    censored run: the log-rank test and the ratio of restricted mean times up to the
    largest censoring time (the cap) of either side, every run counted.
    """
    cens = (summarise(rows_a)["n_censored"], summarise(rows_b)["n_censored"])
    n = (len(rows_a), len(rows_b))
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
                    "restricted mean time", logs, cens, n)
    a, b = reached_t90(rows_a), reached_t90(rows_b)
    w = welch_test(a, b)
    if w is None:
        return None
    return Pair(ratio_ci(a, b), (w["p"], w["p_less"], 1.0 - w["p_less"], _welch_text(w)),
                "mean T90", (_log_mean_var(a), _log_mean_var(b)), cens, n)


def one_sided(r: dict, bound: float) -> tuple[float, float]:
    """(p that the ratio is below ``bound``, p that it is above): t-tests on log r (df ``r['df']``)."""
    t = (math.log(r["ratio"]) - math.log(bound)) / r["se_log"]
    df = r.get("df", math.inf)
    dist = _st.norm if math.isinf(df) else _st.t(df)
    return float(dist.cdf(t)), float(dist.sf(t))


# --------------------------------------------------------------------------- bands
def band_edges(spec: dict, tol: float | None = None) -> tuple[float, float]:
    """(lower, upper) edge on the ratio a / b of the band around the paper's number.

    The band is ``tol`` (default the spec's ``tolerance``, else :data:`TOLERANCE`) relative
    to the quantity the paper quotes (``band_on``, default ``show``): ``percent`` 100 (r -
    1) (C3's 17.77 % more time: 15.99 to 19.55 %), ``reduction`` 100 (1 - r) (C5's 10.38 %
    less time: 9.34 to 11.42 %), ``ratio`` r itself (C4's about 5x: 4.5 to 5.5).
    """
    tol = float(spec.get("tolerance", TOLERANCE) if tol is None else tol)
    paper = float(spec["paper"])
    on = spec.get("band_on", spec.get("show", "ratio"))
    if on == "percent":
        q = paper - 1.0
        edges = (1.0 + q * (1.0 - tol), 1.0 + q * (1.0 + tol))
    elif on == "reduction":
        q = 1.0 - paper
        edges = (1.0 - q * (1.0 + tol), 1.0 - q * (1.0 - tol))
    else:
        edges = (paper * (1.0 - tol), paper * (1.0 + tol))
    return min(edges), max(edges)


def band_text(spec: dict, tol: float | None = None, bound: bool = False) -> str:
    """Return the band of a value (or, ``bound``, the edge of a bound) in the paper's terms."""
    tol = float(spec.get("tolerance", TOLERANCE) if tol is None else tol)
    lo, hi = band_edges(spec, tol)
    on = spec.get("band_on", spec.get("show", "ratio"))
    pm = f"±{100 * tol:g} %"
    if bound:
        edge = {"percent": f"{100 * (hi - 1):+.2f} %", "reduction": f"{100 * (1 - hi):.2f} % less time"}
        return f"at most {edge.get(on, f'{hi:.4g}x')} (the bound {pm})"
    if on == "percent":
        return f"{100 * (lo - 1):+.2f} to {100 * (hi - 1):+.2f} % ({pm})"
    if on == "reduction":
        return f"{100 * (1 - hi):.2f} to {100 * (1 - lo):.2f} % less time ({pm})"
    return f"{lo:.4g} to {hi:.4g}x ({pm})"


def value_outcome_edges(r: dict, lo_edge: float, hi_edge: float, paper: float) -> tuple[str, float, str]:
    """(outcome, p, test text) of a value check against the band [lo_edge, hi_edge] on the ratio.

    holds: both one-sided tests (ratio above the lower edge, below the upper) at
    :data:`ALPHA_ONE` (the 95 % CI inside the band); differs: a one-sided test puts it
    below the lower or above the upper edge (the CI wholly outside), opposite when the CI
    is moreover on the other side of 1 from ``paper``; not shown otherwise (a wide CI never
    counts as agreement).
    """
    below_lo, above_lo = one_sided(r, lo_edge)
    below_hi, above_hi = one_sided(r, hi_edge)
    p_tost, p_out = max(above_lo, below_hi), min(below_lo, above_hi)
    band = f"[{lo_edge:.4g}, {hi_edge:.4g}]"
    if p_tost < ALPHA_ONE:
        return "holds", p_tost, f"TOST against {band}: p = {fmt_p(p_tost)}"
    if p_out < ALPHA_ONE:
        other = (r["hi"] < 1.0 <= paper) or (r["lo"] > 1.0 >= paper)
        return ("opposite" if other else "differs"), p_out, f"outside {band}: one-sided p = {fmt_p(p_out)}"
    return "not shown", min(p_tost, p_out), (f"TOST against {band}: p = {fmt_p(p_tost)}; "
                                             f"outside: one-sided p = {fmt_p(p_out)}")


def value_outcome(r: dict, paper: float, tol: float) -> tuple[str, float, str]:
    """(outcome, p, test text) of a value check with its band on the ratio: paper * (1 +- tol)."""
    return value_outcome_edges(r, paper * (1.0 - tol), paper * (1.0 + tol), paper)


def bound_outcome(r: dict, bound: float) -> tuple[str, float, str]:
    """(outcome, p, test text) of "the ratio is at most ``bound``": one-sided tests at :data:`ALPHA_ONE`."""
    below, above = one_sided(r, bound)
    if below < ALPHA_ONE:
        return "holds", below, f"one-sided p (below {bound:.4g}) = {fmt_p(below)}"
    if above < ALPHA_ONE:
        return "opposite", above, f"one-sided p (above {bound:.4g}) = {fmt_p(above)}"
    return "not shown", min(below, above), f"one-sided p (below {bound:.4g}) = {fmt_p(below)}"


def equivalence_outcome(r: dict, e: float) -> tuple[bool, float, str]:
    """(equivalent, TOST p, text): TOST of the ratio inside [1 - e, 1 + e] (each one-sided at ALPHA_ONE)."""
    _, above_lo = one_sided(r, 1.0 - e)
    below_hi, _ = one_sided(r, 1.0 + e)
    p = max(above_lo, below_hi)
    return p < ALPHA_ONE, p, f"TOST within ±{100 * e:g} % ([{1 - e:.3g}, {1 + e:.3g}]): p = {fmt_p(p)}"


# --------------------------------------------------------------------------- censoring
def _share(k: int, n: int) -> str:
    return f"{k}/{n} ({100.0 * k / n:.0f} %)" if n else "0/0"


def _censored_over(spec, sides) -> bool:
    limit = float(spec.get("censored_max", CENSORED_MAX))
    return any(summarise(rows)["n_censored"] > limit * len(rows) for pair in sides for rows in pair if rows)


def _finished_text(rows_a, rows_b) -> str:
    """Return the ratio of mean T90 over the runs that finished (reached 90 %), or why there is none."""
    r = ratio_ci(reached_t90(rows_a), reached_t90(rows_b))
    if r is None:
        return "n/a (fewer than 2 finished runs on a side)"
    return f"{fmt(r['ratio'])} ({fmt(r['lo'])} to {fmt(r['hi'])})"


def _undecidable(spec, label, paper, sides) -> Check:
    """Return the check "not decidable (censored)" of ``sides`` ([(rows a, rows b)]: a pair, a growth's two).

    Printed: the censored shares of every side, the log-rank p and the ratio over the
    finished runs of each pair, and the restricted-mean ratio (not used to decide).
    """
    limit = float(spec.get("censored_max", CENSORED_MAX))
    project, tests, cens, effect = [], [], [0, 0], None
    for rows_a, rows_b in sides:
        ca, cb = summarise(rows_a)["n_censored"], summarise(rows_b)["n_censored"]
        cens = [cens[0] + ca, cens[1] + cb]
        project.append(f"finished runs: {_finished_text(rows_a, rows_b)}")
        both = survival.compare_rows(rows_a, rows_b) if rows_a and rows_b else None
        lr = both and both["logrank"]
        text = f"censored {_share(ca, len(rows_a))} and {_share(cb, len(rows_b))}"
        text += f"; log-rank p = {fmt_p(lr['p']) if lr else 'n/a'}"
        if both and min(both["a"]["rmst"], both["b"]["rmst"]) > 0:
            rm = survival.rmst_ratio(both["a"], both["b"])
            text += f"; restricted means {fmt(rm['ratio'])} ({fmt(rm['lo'])} to {fmt(rm['hi'])}), not used"
            if len(sides) == 1:
                effect = (rm["ratio"], rm["lo"], rm["hi"])
        tests.append(text)
    test = "; ".join(tests) + f" (over {100 * limit:g} % censored: no decision)"
    return Check(label, paper, "; ".join(project), test, NOT_DECIDABLE, spec, effect,
                 float(spec["paper"]) if "paper" in spec else None, tuple(cens), None, ALPHA)


# --------------------------------------------------------------------------- evaluation
def evaluate(spec: dict, tables: dict) -> Check:
    """Evaluate one check ``spec`` against ``tables`` ({name: rows or None})."""
    kind = spec["kind"]
    label, paper = spec.get("label", ""), spec.get("paper_text", "")
    if kind == "untested":
        return _untested(spec, label, paper, spec.get("reason", "no data"))
    if kind == "within":
        return _within(spec, tables, label, paper)
    if kind in ("grows", "no_growth"):
        return _grows(spec, tables, label, paper)
    sides = _sides(tables, spec)
    if isinstance(sides, str):
        return _untested(spec, label, paper, sides)
    if min(len(sides[0]), len(sides[1])) < 2:
        return _untested(spec, label, paper, "fewer than 2 runs on a side")
    if _censored_over(spec, [sides]):
        return _undecidable(spec, label, paper, [sides])
    pair = compare_pair(*sides)
    if pair is None:
        return _untested(spec, label, paper, "fewer than 2 runs reached 90 % (or no variance)")
    r = pair.ratio
    effect = (r["ratio"], r["lo"], r["hi"])
    if kind == "faster":
        p, p_sooner, p_later, test = pair.faster
        project = f"{fmt(r['ratio'])} ({fmt(r['lo'])} to {fmt(r['hi'])})"
        e = float(spec.get("equivalence", EQUIVALENCE))
        p_diff = p
        if p < ALPHA:
            outcome, alpha = ("holds" if p_sooner < p_later else "opposite"), ALPHA
        else:
            same_, p_eq, eq_text = equivalence_outcome(r, e)
            test += f"; {eq_text}"
            outcome, alpha = ("no difference", ALPHA_ONE) if same_ else ("not shown", ALPHA)
            p = p_eq if same_ else p
        return Check(label, paper or "a < b, p < 0.05", project, test, outcome, spec, effect, None,
                     pair.censored, p, alpha, se_log=r["se_log"],
                     band="" if p_diff < ALPHA else f"equivalence: ratio 1 ±{100 * e:g} %",
                     p_difference=p_diff)
    show = spec.get("show", "ratio")
    paper_ratio = float(spec["paper"])
    lo_edge, hi_edge = band_edges(spec)
    if kind == "ratio_value":
        outcome, p, test = value_outcome_edges(r, lo_edge, hi_edge, paper_ratio)
        band = band_text(spec)
    elif kind == "ratio_bound":
        outcome, p, test = bound_outcome(r, hi_edge)
        band = band_text(spec, bound=True)
    else:
        raise ValueError(f"unknown check kind {kind!r}")
    if pair.basis != "mean T90":
        test += f"; {pair.faster[3]}"
    return Check(label, paper, _show(r, show), test, outcome, spec, effect, paper_ratio, pair.censored,
                 p, ALPHA_ONE, se_log=r["se_log"], band=band)


def _show(r, show) -> str:
    """Format a ratio CI as the paper states its number: ratio, percentage more, or reduction."""
    if show == "percent":
        return f"{r['percent']:+.1f} % ({r['percent_lo']:+.1f} to {r['percent_hi']:+.1f})"
    if show == "reduction":
        return (f"{100 * (1 - r['ratio']):.1f} % ({100 * (1 - r['hi']):.1f} to "
                f"{100 * (1 - r['lo']):.1f})")
    return f"{fmt(r['ratio'], 2)}x ({fmt(r['lo'], 2)} to {fmt(r['hi'], 2)})"


def _grows(spec, tables, label, paper) -> Check:
    """Ratio a / b of ``second`` over that of ``first``: above 1 (grows), or at most 1 (no_growth)."""
    sides = []
    for which in ("first", "second"):
        s = _sides(tables, spec[which])
        if isinstance(s, str):
            return _untested(spec, label, paper, s)
        if min(len(s[0]), len(s[1])) < 2:
            return _untested(spec, label, paper, "fewer than 2 runs on a side")
        sides.append(s)
    if _censored_over(spec, sides):
        return _undecidable(spec, label, paper, sides)
    logs, cens = [], [0, 0]
    for s in sides:
        pair = compare_pair(*s)
        if pair is None:
            return _untested(spec, label, paper, "fewer than 2 runs reached 90 % (or no variance)")
        logs += list(pair.logs)
        cens = [cens[0] + pair.censored[0], cens[1] + pair.censored[1]]
    rr = dict(ratio_of_ratios(*logs, from_logs=True), df=math.inf)
    project = (f"{fmt(rr['ratio'])} ({fmt(rr['lo'])} to {fmt(rr['hi'])}); "
               f"{fmt(rr['ratio_1'], 2)} -> {fmt(rr['ratio_2'], 2)}")
    effect = (rr["ratio"], rr["lo"], rr["hi"])
    if spec["kind"] == "no_growth":
        bound_spec = {"paper": 1.0, "show": "ratio", **{k: v for k, v in spec.items() if k == "tolerance"}}
        outcome, p, test = bound_outcome(rr, band_edges(bound_spec)[1])
        test = f"delta method on log means, z = {rr['z']:.2f}; {test}"
        alpha, band = ALPHA_ONE, band_text(bound_spec, bound=True)
    else:
        test = f"delta method on log means, z = {rr['z']:.2f}, p = {fmt_p(rr['p'])}"
        e = float(spec.get("equivalence", EQUIVALENCE))
        band, p, alpha = f"equivalence: ratio 1 ±{100 * e:g} %", rr["p"], ALPHA
        if rr["p"] < ALPHA:
            outcome, band = ("holds" if rr["ratio"] > 1 else "opposite"), ""
        else:
            same_, p_eq, eq_text = equivalence_outcome(rr, e)
            test += f"; {eq_text}"
            outcome = "no difference" if same_ else "not shown"
            if same_:
                p, alpha = p_eq, ALPHA_ONE
    if any(cens):
        test += f"; censored {cens[0]}/{cens[1]} (kept: restricted means to the cap)"
    return Check(label, paper or "ratio of ratios > 1", project, test, outcome, spec, effect,
                 1.0 if spec["kind"] == "no_growth" else None, tuple(cens), p, alpha,
                 se_log=rr["se_log"], band=band, p_difference=rr["p"])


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
