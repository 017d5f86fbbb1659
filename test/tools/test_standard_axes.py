"""An axis over a standard column (robots, queue, ...) is an axis: one report cell per level.

The bug this pins (issue 29, item 1): a definition with ``robots: [6, 12]`` and
``queue: [1, 4]`` ran the right runs but its report pooled them into 2 cells, because
``robots`` and ``queue`` are standard table columns, not axis columns.  A report's cells
are now the definition's cells (read from each row's cell key), and rows of several
cells or resolved configurations in one report cell are refused in one line.
"""
import csv
import subprocess
import sys

import pytest

from repatt_ros.tools.experiments.definitions import load_experiment
from repatt_ros.tools.experiments.platforms import run_engine
from repatt_ros.tools.experiments.reports.cells import write_report
from repatt_ros.tools.experiments.reports.distributions import write_distribution_report
from repatt_ros.tools.experiments.runner import _row, columns_for, current_rows, ResultsTable
from repatt_ros.tools.experiments.stats.summary import axis_columns, cell_levels, PooledCellError

REPS = 2
BASE = ("base: {world.robots: 3, world.targets: 6, world.size: 10.0, "
        "world.distribution: two_clusters}\n")

#: axis YAML -> (the table column it varies, its levels as the column spells them)
AXES = {
    "robots: [2, 3]": ("robots", ["2", "3"]),
    "queue: [1, 4]": ("queue", ["1", "4"]),
    "targets: [4, 6]": ("targets", ["4", "6"]),
    "comm: [ideal, sound]": ("comm", ["ideal", "sound"]),
    "world_size: [10.0, 12.0]": ("world_size", ["10.0", "12.0"]),
    "world.size: [10.0, 12.0]": ("world_size", ["10.0", "12.0"]),
    "distribution: [one_cluster, uniform]": ("distribution", ["one_cluster", "uniform"]),
    "variant: [random_walk, rep_att]": ("variant", ["random_walk", "rep_att"]),
}


def definition(tmp_path, axes: str, extra: str = "") -> object:
    path = tmp_path / "sweep.yaml"
    path.write_text(f"name: sweep\nrepetitions: {REPS}\nbase_seed: 5\ntime_cap: 40\n{BASE}"
                    f"axes:\n{axes}{extra}")
    return load_experiment(str(path))


def run_rows(exp, out_dir) -> list[dict]:
    """Run every run of ``exp`` in this process, written and read back as the runner does."""
    table = ResultsTable(out_dir / "results.csv", columns_for(exp))
    for cell, rep, seed in exp.runs():
        table.append({**_row(exp, cell, rep, run_engine(cell.overrides, seed)),
                      "commit": "test", "tree_clean": "True"})
    with open(out_dir / "results.csv", newline="") as f:
        rows, stale = current_rows(exp, list(csv.DictReader(f)))
    assert stale == 0
    return rows


def cell_stats(out_dir) -> list[dict]:
    with open(out_dir / "cell_stats.csv", newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.parametrize("axis", list(AXES))
def test_an_axis_over_a_standard_column_gives_one_cell_per_level(tmp_path, axis):
    column, levels = AXES[axis]
    exp = definition(tmp_path, f"  {axis}\n")
    rows = run_rows(exp, tmp_path)
    assert sorted({r[column] for r in rows}) == levels      # the runs vary what they should
    write_report("sweep", rows, tmp_path, definition=exp)
    stats = cell_stats(tmp_path)
    assert len(stats) == 2 == len(exp.cells())
    assert [int(s["n"]) for s in stats] == [REPS, REPS]
    assert sorted(float(s[column]) if column == "world_size" else s[column] for s in stats) == \
        sorted(float(v) if column == "world_size" else v for v in levels)


def test_the_issues_sweep_robots_by_queue_gives_four_cells_of_n_reps(tmp_path):
    exp = definition(tmp_path, "  robots: [2, 3]\n  queue: [1, 4]\n")
    rows = run_rows(exp, tmp_path)
    assert len(rows) == 4 * REPS
    assert axis_columns(rows) == ["robots", "queue"]
    write_report("sweep", rows, tmp_path, definition=exp)
    stats = cell_stats(tmp_path)
    assert sorted((s["robots"], s["queue"], int(s["n"])) for s in stats) == [
        ("2", "1", REPS), ("2", "4", REPS), ("3", "1", REPS), ("3", "4", REPS)]
    report = (tmp_path / "REPORT.md").read_text()
    assert f"{4 * REPS} runs in 4 cells" in report


def test_cell_levels_read_the_definitions_key():
    assert cell_levels({"cell": "robots=6|queue=1"}) == {"robots": "6", "queue": "1"}
    assert cell_levels({"cell": "run.band_edges=[0.5, 1]"}) == {"run.band_edges": "[0.5, 1]"}
    assert cell_levels({"cell": ""}) == {}
    # rows made by hand without a cell key: every non-standard column is an axis
    assert axis_columns([{"algorithm": "a", "q": "q1", "robots": "6"}]) == ["algorithm", "q"]


def test_two_levels_that_resolve_to_one_column_value_are_refused_naming_them(tmp_path):
    exp = definition(tmp_path, "  variant:\n    plain: {controller.variant: rep_att}\n"
                               "    also_plain: {controller.variant: rep_att, signal.queue: 3}\n")
    rows = run_rows(exp, tmp_path)
    with pytest.raises(PooledCellError) as err:
        write_report("sweep", rows, tmp_path, definition=exp)
    text = str(err.value)
    assert "\n" not in text
    assert "variant=also_plain" in text and "variant=plain" in text and "refusing" in text


def test_rows_of_two_configurations_in_one_cell_are_refused_naming_the_column(tmp_path):
    exp = definition(tmp_path, "  algorithm: {rw: {controller.variant: random_walk}}\n")
    rows = run_rows(exp, tmp_path)
    other = [{**r, "config_hash": "0123456789ab", "robots": "5"} for r in rows]
    with pytest.raises(PooledCellError) as err:
        write_report("sweep", rows + other, tmp_path, definition=exp)
    text = str(err.value)
    assert "\n" not in text and "robots: 3, 5" in text and "0123456789ab" in text
    with pytest.raises(PooledCellError, match="algorithm=rw"):
        write_distribution_report("sweep", rows + other, tmp_path, definition=exp)


def test_report_cli_refuses_a_pooled_cell_in_one_line_exit_2(tmp_path):
    exp = definition(tmp_path, "  variant:\n    plain: {controller.variant: rep_att}\n"
                               "    also_plain: {controller.variant: rep_att, signal.queue: 3}\n")
    run_rows(exp, tmp_path)
    res = subprocess.run([sys.executable, "-m", "repatt_ros.tools.experiments.cli", "report",
                          str(tmp_path / "sweep.yaml"), "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "refusing to pool" in lines[0], res.stderr
    assert not (tmp_path / "REPORT.md").exists()
