"""Power of the checks (repatt_ros/tools/experiments/stats/power.py) and the precision run's coverage."""
import math
from pathlib import Path

import pytest
from scipy import stats

from repatt_ros.tools.experiments.definitions import load_experiment
from repatt_ros.tools.experiments.reproduction.checks import Check
from repatt_ros.tools.experiments.stats.power import check_power, n_for, one_sided_power, se_at, tost_power

ROOT = Path(__file__).resolve().parents[2]


def test_one_sided_power_and_n_by_hand():
    # d = 0.1, se = 0.05: Phi(2 - 1.95996) = Phi(0.04004) = 0.5160
    assert one_sided_power(0.1, 0.05) == pytest.approx(stats.norm.cdf(2.0 - 1.959964), abs=1e-6)
    assert one_sided_power(0.1, 0.05) == pytest.approx(0.5160, abs=1e-4)
    assert se_at(0.05, 120) == pytest.approx(0.025)              # four times the runs: half the se
    # 80 %: d / se(n) = 1.95996 + 0.84162 = 2.80158 -> n = 30 (2.80158 * 0.05 / 0.1)^2 = 58.86 -> 59
    n = n_for(lambda n: one_sided_power(0.1, se_at(0.05, n)))
    assert n == math.ceil(30 * (2.801585 * 0.05 / 0.1) ** 2) == 59
    assert n_for(lambda n: one_sided_power(0.001, se_at(0.05, n))) is None      # beyond 500


def test_tost_power_by_hand():
    # true ratio 1 in [0.9, 1.1], se 0.03: Phi(log(1.1)/0.03 - z) + Phi(-log(0.9)/0.03 - z) - 1
    z = stats.norm.ppf(0.975)
    want = stats.norm.cdf(math.log(1.1) / 0.03 - z) + stats.norm.cdf(-math.log(0.9) / 0.03 - z) - 1
    assert tost_power(1.0, 0.9, 1.1, 0.03) == pytest.approx(want)
    assert tost_power(1.2, 0.9, 1.1, 0.03) == 0.0                # outside the band: never shown inside
    assert tost_power(1.0, 0.9, 1.1, 0.5) == 0.0                 # too imprecise: no power at all


def test_check_power_reads_the_paper_s_effect_for_a_value():
    spec = {"kind": "ratio_value", "paper": 1.18, "tolerance": 0.10}
    c = Check("x", "", "", "", "not shown", spec, (1.04, 0.99, 1.09), 1.18, se_log=0.025)
    p = check_power(c)
    assert p["effect_from"] == "paper" and p["effect"] == 1.18
    assert p["power_30"] == pytest.approx(tost_power(1.18, 1.062, 1.298, 0.025))
    assert p["n80"] == n_for(lambda n: tost_power(1.18, 1.062, 1.298, se_at(0.025, n)))
    grows = check_power(Check("g", "", "", "", "not shown", {"kind": "grows"}, (1.2, 0.99, 1.44), se_log=0.1))
    assert grows["effect_from"] == "observed" and grows["power_30"] is None
    assert grows["detectable_30"] == pytest.approx(math.exp(2.801585 * 0.1), rel=1e-5)


def test_the_precision_run_covers_every_check_not_shown():
    """Every not-shown check is planned at its observed effect: re-run at n, or said to be out of reach."""
    from repatt_ros.tools.experiments.reproduction.report import (evaluate_claims, HOLM_FAMILY, load_claims,
                                                                  load_tables)
    from repatt_ros.tools.experiments.reproduction.precision import attach_precision, MIN_N
    tables, _, extras = load_tables(ROOT / "reports")
    results = evaluate_claims(load_claims(), tables)
    assert extras["precision"] is not None, "run `repatt-experiments run precision` and commit it"
    attach_precision(results, extras["precision"][1], HOLM_FAMILY, tables)
    exp = load_experiment("precision")
    shown = [c for r in results for _, cs in r["parts"] for c in cs if c.outcome == "not shown"]
    assert shown
    for c in shown:
        assert c.plan is not None
        if c.plan["n"] is None:                    # out of reach: said so, never re-run with fewer
            assert c.precision is None and c.precision_why.startswith("out of reach"), c.label
            continue
        assert c.plan["n"] >= MIN_N
        assert c.plan["n"] <= exp.repetitions, f"{c.label}: n {c.plan['n']} > {exp.repetitions}"
        assert c.precision is not None, f"{c.label}: its cells are not in the precision run"
        assert c.precision.outcome_holm is not None        # Holm over the re-run checks
