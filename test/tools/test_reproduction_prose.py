"""Evidence prose tied to the numbers: the committed text has no contradicted fact, the old text has six.

The old sentences (config/claims.yaml at 04fb3f7, quoted in the report issue) are given
here with the facts they assert; each must be found contradicted by the committed tables.
"""
from pathlib import Path

import pytest

from repatt_ros.tools.experiments.reproduction.prose import fact_problem, problems
from repatt_ros.tools.experiments.reproduction.report import evaluate_claims, load_claims, load_tables

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def evaluated():
    tables, _, extras = load_tables(ROOT / "reports")
    results = {r["id"]: r for r in evaluate_claims(load_claims(), tables)}
    return results, tables, extras


def test_the_committed_evidence_has_facts_and_none_is_contradicted(evaluated):
    results, tables, extras = evaluated
    for cid in ("C1", "C3", "C4", "C5", "C6", "C7", "C8"):
        assert results[cid].get("facts"), f"{cid} has no facts to check its evidence by"
    found = [line for r in results.values() for line in problems(r, tables, extras)]
    assert found == []


#: (claim, old sentence, the fact it asserts): each was in the evidence at 04fb3f7
OLD = [
    ("C1", "the two results differ in degree, not in kind",
     {"check": "uniform: Rep-Att < Repeller", "estimate": "below 1"}),
    ("C3", "the claim's point, that Rep-Att nearly matches a robot that sees every target, holds more "
     "strongly than the paper's numbers say", {"claim": ["reproduced", "reproduced in part"]}),
    ("C4", "the block filter against a sliding or adjacent one, are [choice]s varied by the sensitivity "
     "study",
     {"sensitivity_queues": [1, 40]}),
    ("C4", "How bad Q = 1 is depends on ... the block filter against a sliding or adjacent one",
     {"filters_differ_at_q": 1}),
    ("C5", "there the cost of the noise on the gradients is not paid back", {"noise_costs_more": True}),
    ("C6", "The first half holds.", {"part": "advantage grows with the world", "verdict": "reproduced"}),
]


@pytest.mark.parametrize("cid, says, fact", OLD, ids=[f"{c}:{s[:30]}" for c, s, _ in OLD])
def test_each_old_sentence_is_found_contradicted(evaluated, cid, says, fact):
    results, tables, extras = evaluated
    assert fact_problem(fact, results[cid], tables, extras), f"{cid}: {says!r} should be contradicted"
    old = dict(results[cid], evidence=says, facts=[dict(fact, says=says)])
    assert len(problems(old, tables, extras)) == 1


def test_a_fact_whose_words_left_the_text_is_a_problem(evaluated):
    results, tables, extras = evaluated
    edited = dict(results["C7"], evidence="Rewritten without the sentence.")
    found = problems(edited, tables, extras)
    assert len(found) == len(results["C7"]["facts"]) and all("not in the evidence" in f for f in found)


def test_the_filters_differ_above_q1():
    from repatt_ros.tools.experiments.reproduction.prose import _filters_same
    assert _filters_same(1) is None
    assert "sliding" in _filters_same(4) and "adjacent" in _filters_same(4)


def test_facts_under_a_sensitivity_table_can_fail(evaluated):
    """The Q = 1 study's facts, each turned false, are caught (sens_q1, C4's depth check)."""
    results, tables, extras = evaluated
    c4, label = results["C4"], "two clusters: noisy Q1 / Random Walk"
    under = {"under": "sensitivity at Q = 1", "check": label}
    assert fact_problem(dict(under, largest_at="choice=combine_multiply"), c4, tables, extras) is None
    assert "largest under choice=combine_multiply" in fact_problem(
        dict(under, largest_at="choice=instant_turns"), c4, tables, extras)
    assert fact_problem(dict(under, outcome="holds"), c4, tables, extras)      # it differs everywhere
    assert fact_problem(dict(under, below_default=["choice=combine_multiply"]), c4, tables, extras)
    same = {"under": "sensitivity at Q = 1"}
    assert fact_problem(dict(same, same_as_default=["sliding_filter"]), c4, tables, extras) is None
    assert "combine_multiply" in fact_problem(dict(same, same_as_default=["combine_multiply"]), c4, tables,
                                              extras)
