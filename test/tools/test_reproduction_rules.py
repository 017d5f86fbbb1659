"""The reproduction report's rules of issue 32, each on hand-made rows, and their frozen history.

- bands on the quantity the paper quotes, with a check that flips with the band;
- one tolerance per number (a bound is the top of its value's band);
- a directional check's equivalence ("no difference (equivalent within ±10 %)");
- no decision on restricted means beyond 20 % censored on a side ("not decidable (censored)");
- "no growth" as a bound on a growth (C6's "but uniform");
- the precision plan at the observed effect (at least 30; out of reach said);
- the rules' hash and history: a change of the rules without a new entry fails.
"""
import copy
import math
from pathlib import Path

import pytest
from scipy import stats

from repatt_ros.tools.experiments.reproduction.checks import (
    band_edges, band_text, Check, claim_verdict, evaluate, holm_outcomes, NOT_DECIDABLE, part_verdict)
from repatt_ros.tools.experiments.reproduction.precision import MIN_N, plan
from repatt_ros.tools.experiments.reproduction.rules import (
    band_sensitivity, history_problems, load_doc, rules_hash)
from repatt_ros.tools.experiments.stats.power import n_for, one_sided_power, se_at, tost_power
from repatt_ros.tools.experiments.stats.summary import ratio_ci

ROOT = Path(__file__).resolve().parents[2]


def _rows(variant, times, cap=5000.0, dist="two_clusters", world=50.0):
    """results.csv rows (strings) of one cell: ``times`` in s, None for a run censored at ``cap``."""
    return [{"cell": f"distribution={dist}|algorithm={variant}", "algorithm": variant, "rep": str(k),
             "distribution": dist, "variant": variant, "comm": "ideal", "queue": "1",
             "world_size": str(world),
             "t90": "" if t is None else repr(float(t)), "censored": str(t is None),
             "sim_time": repr(cap if t is None else float(t))} for k, t in enumerate(times)]


def _around(mean, n=30, spread=0.01):
    """``n`` times around ``mean``, symmetric (+-spread relative, evenly spaced): an exact mean."""
    return [mean * (1.0 + spread * (2.0 * k / (n - 1) - 1.0)) for k in range(n)]


def _tables(a, b):
    return {"t": _rows("rep_att", a) + _rows("global_detector", b)}


def _spec(kind, **extra):
    return {"kind": kind, "table": "t", "where": {"distribution": "two_clusters", "world_size": 50},
            "a": {"variant": "rep_att"}, "b": {"variant": "global_detector"}, "label": "x", **extra}


# --------------------------------------------------------------------------- bands on the quoted quantity
def test_band_edges_are_on_the_quantity_the_paper_quotes():
    pct = {"paper": 1.1777, "show": "percent", "tolerance": 0.10}
    assert band_edges(pct) == pytest.approx((1 + 0.1777 * 0.9, 1 + 0.1777 * 1.1))      # 15.99 to 19.55 %
    assert band_text(pct) == "+15.99 to +19.55 % (±10 %)"
    less = {"paper": 1 - 0.1038, "show": "reduction", "tolerance": 0.10}
    assert band_edges(less) == pytest.approx((1 - 0.1038 * 1.1, 1 - 0.1038 * 0.9))     # 9.34 to 11.42 % less
    assert band_text(less) == "9.34 to 11.42 % less time (±10 %)"
    ratio = {"paper": 5.0, "show": "ratio", "tolerance": 0.10}
    assert band_edges(ratio) == pytest.approx((4.5, 5.5))
    # the quantity can be declared apart from how the check prints: the old band, on the ratio
    assert band_edges(dict(pct, band_on="ratio")) == pytest.approx((1.1777 * 0.9, 1.1777 * 1.1))


def test_a_check_flips_with_the_band():
    """Rep-Att 16 % over the Global Detector, CI about +15.5 to +16.5 %, against the paper's +17.77 %."""
    tables = _tables(_around(116.0), _around(100.0))
    spec = _spec("ratio_value", paper=1.1777, show="percent", tolerance=0.10)
    c = evaluate(spec, tables)
    assert c.effect[0] == pytest.approx(1.16)
    assert 1.15 < c.effect[1] < 1.1599 < 1.16 < c.effect[2] < 1.17      # straddles the band's lower edge
    assert c.outcome == "not shown" and c.band == "+15.99 to +19.55 % (±10 %)"
    outs = [evaluate(dict(spec, tolerance=b), tables).outcome for b in (0.05, 0.10, 0.15, 0.20)]
    assert outs == ["differs", "not shown", "holds", "holds"]
    # on the ratio (the old rule) the same data hold at +-10 %: the band was not the paper's quantity
    assert evaluate(dict(spec, band_on="ratio"), tables).outcome == "holds"
    # the band-sensitivity table says the same, and the claim's label moves with it
    result = {"id": "C3", "parts": [("p", [c])]}
    rows, labels = band_sensitivity([result], tables, [0.05, 0.10, 0.15, 0.20], ("C3",))
    assert [r[2] for r in rows] == [outs]
    assert labels["C3"] == ["contradicted", "not shown", "reproduced", "reproduced"]


def test_a_bound_takes_the_tolerance_of_its_value():
    """At most +39.30 %, estimate +41 %: inside the value's band, so within the bound's tolerance too."""
    tables = _tables(_around(141.0), _around(100.0))
    value = evaluate(_spec("ratio_value", paper=1.393, show="percent", tolerance=0.10), tables)
    bound = evaluate(_spec("ratio_bound", paper=1.393, show="percent", tolerance=0.10), tables)
    assert value.outcome == "holds" and bound.outcome == "holds"
    assert bound.band == "at most +43.23 % (the bound ±10 %)" and "below 1.432" in bound.test
    # with no tolerance the bound alone would be exceeded while its value holds: two rules for one number
    strict = _spec("ratio_bound", paper=1.393, show="percent", tolerance=0.0)
    assert evaluate(strict, tables).outcome == "opposite"
    # beyond the band's top both say so
    far = _tables(_around(150.0), _around(100.0))
    assert evaluate(_spec("ratio_value", paper=1.393, show="percent"), far).outcome == "differs"
    assert evaluate(_spec("ratio_bound", paper=1.393, show="percent"), far).outcome == "opposite"


# --------------------------------------------------------------------------- equivalence
def test_a_directional_check_can_show_no_difference():
    """Equal cells: not significant, and TOST puts the ratio inside 1 +- 10 %: no difference."""
    tables = _tables(_around(101.0, spread=0.05), _around(100.0, spread=0.05))
    c = evaluate(_spec("faster"), tables)
    assert c.outcome == "no difference" and c.shown == "no difference (equivalent within ±10 %)"
    r = ratio_ci(_around(101.0, spread=0.05), _around(100.0, spread=0.05))
    t_lo = (math.log(r["ratio"]) - math.log(0.9)) / r["se_log"]
    t_hi = (math.log(r["ratio"]) - math.log(1.1)) / r["se_log"]
    p = max(stats.t.sf(t_lo, r["df"]), stats.t.cdf(t_hi, r["df"]))
    assert c.p == pytest.approx(p) and c.alpha == 0.025 and c.p_difference > 0.05
    assert "TOST within ±10 % ([0.9, 1.1])" in c.test
    # a narrower band than the CI: not shown; a real difference: holds, whatever the band
    assert evaluate(_spec("faster", equivalence=0.005), tables).outcome == "not shown"
    fast = _tables(_around(80.0), _around(100.0))
    assert evaluate(_spec("faster", equivalence=0.5), fast).outcome == "holds"
    # no difference contradicts a claimed difference
    assert part_verdict(["holds", "holds", "no difference"]) == "contradicted in part"
    assert claim_verdict(["reproduced", part_verdict(["no difference"])]) == "contradicted in part"
    # and it is decided by a one-sided test: it enters Holm doubled
    holm_outcomes([c])
    assert c.p_holm == pytest.approx(min(1.0, 2 * p))


def test_no_growth_is_a_bound_on_the_growth():
    """C6's "but uniform": the growth at most 1 within its band (1.1); a growth above 1.1 is opposite."""
    flat = {"t": _rows("random_walk", _around(100.0), world=50.0)
            + _rows("rep_att", _around(80.0), world=50.0)
            + _rows("random_walk", _around(200.0), world=100.0)
            + _rows("rep_att", _around(162.0), world=100.0)}

    def side(world):
        return {"table": "t", "where": {"distribution": "two_clusters", "world_size": world},
                "a": {"variant": "random_walk"}, "b": {"variant": "rep_att"}}
    spec = {"kind": "no_growth", "first": side(50), "second": side(100), "label": "g", "tolerance": 0.10}
    c = evaluate(spec, flat)
    assert c.effect[0] == pytest.approx((200 / 162) / (100 / 80))         # 0.988
    assert c.outcome == "holds" and c.band == "at most 1.1x (the bound ±10 %)"
    grown = copy.deepcopy(flat)
    grown["t"] = [dict(r, t90=repr(float(r["t90"]) * 0.8)) if r["variant"] == "rep_att" and r["world_size"] ==
                  "100.0" else r for r in grown["t"]]
    assert evaluate(spec, grown).outcome == "opposite"                    # 1.23: grows beyond the band


# --------------------------------------------------------------------------- censoring
def test_a_heavily_censored_pair_is_not_decidable():
    """25 of 30 censored on one side: no decision on restricted means; shares, log-rank p, finished runs."""
    a = [100.0 + k for k in range(5)] + [None] * 25
    b = [300.0 + 10 * k for k in range(24)] + [None] * 6                   # 20 %: at the limit
    tables = _tables(a, b)
    for kind, extra in (("faster", {}), ("ratio_value", {"paper": 1.1777, "show": "percent"}),
                        ("ratio_bound", {"paper": 1.393, "show": "percent"})):
        c = evaluate(_spec(kind, **extra), tables)
        assert c.outcome == NOT_DECIDABLE, kind
        assert "censored 25/30 (83 %) and 6/30 (20 %)" in c.test and "log-rank p = " in c.test
        finished = ratio_ci([100.0 + k for k in range(5)], [300.0 + 10 * k for k in range(24)])
        assert c.project == (f"finished runs: {finished['ratio']:.3f} ({finished['lo']:.3f} to "
                             f"{finished['hi']:.3f})")
        assert c.p is None and c.censored == (25, 6)
    # 6 of 30 (20 %) on both sides is not beyond the limit: log-rank and restricted means decide
    ok = evaluate(_spec("faster"), _tables([100.0 + k for k in range(24)] + [None] * 6, b))
    assert ok.outcome == "holds" and ok.test.startswith("log-rank")
    # a looser limit decides the heavy pair again (on restricted means)
    assert evaluate(_spec("faster", censored_max=0.9), tables).outcome != NOT_DECIDABLE
    # not decidable is no decision: it counts as not shown and stays out of Holm's family
    assert part_verdict(["holds", NOT_DECIDABLE]) == "reproduced in part"
    c = evaluate(_spec("faster"), tables)
    holm_outcomes([c, Check("y", "", "", "", "holds", p=0.01)])
    assert c.p_holm is None and c.outcome_holm == NOT_DECIDABLE


def test_a_censored_growth_is_not_decidable():
    def side(world):
        return {"table": "t", "where": {"distribution": "two_clusters", "world_size": world},
                "a": {"variant": "random_walk"}, "b": {"variant": "rep_att"}}
    rows = (_rows("random_walk", _around(100.0), world=50.0) + _rows("rep_att", _around(80.0), world=50.0)
            + _rows("random_walk", [None] * 10 + _around(200.0, n=20), world=100.0)
            + _rows("rep_att", _around(160.0), world=100.0))
    c = evaluate({"kind": "grows", "first": side(50), "second": side(100), "label": "g"}, {"t": rows})
    assert c.outcome == NOT_DECIDABLE and "censored 10/30 (33 %)" in c.test


# --------------------------------------------------------------------------- precision plan
def test_the_precision_plan_is_at_the_observed_effect_and_at_least_30():
    spec = {"kind": "ratio_value", "paper": 1.18, "show": "percent", "tolerance": 0.10}
    value = Check("v", "", "", "", "not shown", spec, (1.04, 0.99, 1.09), 1.18, se_log=0.025)
    p = plan(value)
    lo = band_edges(value.spec)[0]                                      # 1.16: the observed 1.04 is below it
    assert p["decision"] == "outside the band" and p["effect"] == 1.04
    want = n_for(lambda n: one_sided_power(math.log(1.04 / lo), se_at(0.025, n)))
    assert p["n80"] == want and p["n"] == max(MIN_N, want)
    assert p["power_30"] == pytest.approx(one_sided_power(math.log(1.04 / lo), 0.025))
    assert p["n"] == MIN_N                                              # decided well before 30: still 30
    spec = {"kind": "ratio_bound", "paper": 1.393, "show": "percent", "tolerance": 0.10}
    near = Check("b", "", "", "", "not shown", spec, (1.4526, 1.38, 1.52), 1.393, se_log=0.025)
    far = plan(near)
    assert far["n80"] is None and far["n"] is None                      # out of reach: said, not re-run
    inside = Check("f", "", "", "", "not shown", {"kind": "faster", "equivalence": 0.10},
                   (1.024, 0.996, 1.054), se_log=0.0139)
    q = plan(inside)
    assert "no difference" in q["decision"]
    assert q["power_30"] == pytest.approx(max(one_sided_power(math.log(1.024), 0.0139),
                                              tost_power(1.024, 0.9, 1.1, 0.0139)))


# --------------------------------------------------------------------------- frozen rules and their history
def test_the_rules_are_frozen_and_their_history_told():
    doc = load_doc()
    assert history_problems(doc) == [], "add a history entry for the changed rules (config/claims.yaml)"
    assert doc["history"][-1]["hash"] == rules_hash(doc["rules"])
    assert [e["set"] for e in doc["history"]] == list(range(1, len(doc["history"]) + 1))
    assert [e["commit"] for e in doc["history"][:2]] == ["3ada079", "00e4f09"]
    for entry in doc["history"][:-1]:
        assert set(entry["labels"]) == set(doc["claims"])


def test_a_rule_change_without_a_history_entry_fails():
    doc = load_doc()
    changed = copy.deepcopy(doc)
    changed["rules"]["bands"]["C3"]["two_clusters"]["band"] = 0.20
    found = history_problems(changed)
    assert len(found) == 1 and "the rules changed without a history entry" in found[0]
    changed["rules"]["text"] += " "                                     # the words are part of the rules
    assert rules_hash(changed["rules"]) != rules_hash(doc["rules"])
    told = copy.deepcopy(changed)
    told["rules"]["set"] = len(doc["history"]) + 1
    told["history"].append({"set": told["rules"]["set"], "commit": "next", "written": "w", "changed": "c",
                            "why": "y", "hash": rules_hash(told["rules"])})
    assert history_problems(told) == ["history entry 3 (set 3): no labels"]
    told["history"][-2]["labels"] = {"C1": "x"}
    assert history_problems(told) == []
    # the code's defaults are the rules' numbers
    wrong = copy.deepcopy(doc)
    wrong["rules"]["equivalence"] = 0.05
    wrong["history"][-1]["hash"] = rules_hash(wrong["rules"])
    assert history_problems(wrong) == ["rules.equivalence is 0.05, the code's default 0.1"]


def test_each_declared_band_is_on_the_quantity_its_check_judges():
    from repatt_ros.tools.experiments.reproduction.report import claim_specs
    from repatt_ros.tools.experiments.reproduction.rules import quantity_problems
    doc = load_doc()

    def specs_of(rules):
        return lambda cid: [s for _, ss in claim_specs(cid, doc["claims"][cid], rules) for s in ss]
    assert quantity_problems(doc["rules"], doc["claims"], specs_of(doc["rules"])) == []
    wrong = copy.deepcopy(doc["rules"])
    wrong["bands"]["C3"]["two_clusters"]["quantity"] = "ratio"      # the old reading: +-10 % of 1.1777
    found = quantity_problems(wrong, doc["claims"], specs_of(wrong))
    assert found == ["rules.bands.C3.two_clusters: no check judges 17.77 on the ratio"]


def test_the_declared_deviations_are_the_params_choices(tmp_path):
    """The head's deviations: each a [choice] of config/params.yaml with the default the runs took."""
    from repatt_ros.tools.experiments.reproduction.header import choices, deviation_problems
    declared = load_doc()["deviations"]
    assert deviation_problems(declared) == []
    assert {"controller.homing_rule", "signal.filter", "world.target_claims"} <= {d["key"] for d in declared}
    params = ROOT / "config" / "params.yaml"
    edited = tmp_path / "params.yaml"
    edited.write_text(params.read_text().replace("filter: block ", "filter: sliding "))
    assert ("signal.filter", "sliding") in [(k, v) for k, v, _ in choices(edited)]
    assert deviation_problems(declared, edited) == ["signal.filter: default block here, sliding in "
                                                    "config/params.yaml"]


def test_c3_readings_are_one_declared_table():
    """Every reading of C3 declared in config/claims.yaml is a row, both layouts beside each other."""
    text = (ROOT / "reports" / "REPRODUCTION.md").read_text()
    c3 = text.split("## C3:")[1].split("## C4:")[0]
    head = ("| reading | what it is | two clusters: Rep-Att over Global Detector | four clusters: "
            "Rep-Att over Global Detector |")
    assert head in c3
    rows = [line for line in c3.split(head)[1].split("\n\n")[0].splitlines() if line.startswith("| ")]
    declared = load_doc()["claims"]["C3"]["readings"]
    assert [r.split(" | ")[0] for r in rows] == (["| headline (the main experiment)"]
                                                 + [f"| `{c}` (sens_gd)" for c in declared]
                                                 + ["| all runs of the default pooled (secondary)"])
    assert "`choice=homing_empty_view` (sens_gd)" in c3 and "not decidable (censored)" in c3
