"""The paper's claims speak of the paper's five distributions, not of the layout registry (issue 29 item 5).

With a sixth layout registered (and rows of it in a table), ``repatt-experiments
reproduce``'s claim specs, their outcomes and the per-claim tables of the committed
tables are what they are without it (before, a sixth layout gave ``KeyError: 'ring'``).
"""
from pathlib import Path

import numpy as np
import pytest

from repatt_ros.tools.experiments.reproduction import claims as rc
from repatt_ros.tools.experiments.reproduction.figures import censored_cells, extra_sections
from repatt_ros.tools.experiments.reproduction.report import evaluate_claims, load_claims, load_tables
from repatt_ros.tools.experiments.stats.summary import cell_stats
from sim_world.layouts import Layout, PAPER_DISTRIBUTIONS, register_layout, unregister_layout

ROOT = Path(__file__).resolve().parents[2]


def _ring(rng, n, world, options):
    a = 2.0 * np.pi * rng.random(n)
    return 10.0 * np.column_stack([np.cos(a), np.sin(a)])


def _everything(tables, extras):
    """Return the claims' checks (their specs, outcomes, verdicts) and extra tables, as comparable text."""
    results = evaluate_claims(load_claims(), tables)
    checks = [(r["id"], r["verdict"], r["verdict_holm"],
               [(name, [(repr(c), repr(c.spec)) for c in cs]) for name, cs in r["parts"]]) for r in results]
    return checks, extra_sections(results, tables, extras)


@pytest.fixture(scope="module")
def committed():
    return load_tables(ROOT / "reports")


def test_a_sixth_layout_changes_no_claim(committed):
    tables, _, extras = committed
    before = _everything(tables, extras)
    register_layout("sixth_ring", Layout(_ring, "targets on a ring"))
    try:
        assert _everything(tables, extras) == before
        # a table with rows of the sixth layout: the claims still read the paper's five
        exp1 = tables[rc.EXP1]
        ring_rows = [dict(r, distribution="sixth_ring") for r in exp1 if r["distribution"] == "one_cluster"]
        assert ring_rows
        with_ring = dict(tables, **{rc.EXP1: exp1 + ring_rows})
        assert _everything(with_ring, extras) == before
        groups = [c["distribution"] for c in cell_stats(with_ring[rc.EXP1], group_by=("distribution",))]
        assert groups == list(PAPER_DISTRIBUTIONS) + ["sixth_ring"]
        rows = [dict(r, censored="True", choice="x") for r in ring_rows[:1]]
        rows += [dict(r, censored="True", choice="y") for r in exp1 if r["distribution"] == "uniform"][:1]
        assert [d for d, _, _ in censored_cells(rows)] == ["uniform", "sixth_ring"]
    finally:
        unregister_layout("sixth_ring")
