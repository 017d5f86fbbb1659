"""Reports mark censored cells, give a censoring-aware mean, and record the commit of the runs."""
import csv
import json
from pathlib import Path
import subprocess

import pytest

from repatt_ros.tools.experiments.definitions import load_experiment
from repatt_ros.tools.experiments.reports.bands import write_band_report
from repatt_ros.tools.experiments.reports.cells import write_report
from repatt_ros.tools.experiments.runner import (columns_for, FIXED_COLUMNS, git_state, PROVENANCE_COLUMNS,
                                                 ResultsTable, run_experiment)
from repatt_ros.tools.experiments.stats.summary import axis_columns

ROOT = Path(__file__).resolve().parents[2]
TINY = ROOT / "test" / "tools" / "data" / "tiny_experiment.yaml"


def rows_of(spec):
    """{(distribution, algorithm): [t90 or None (censored at 5000 s)]} -> results.csv rows (strings)."""
    return [{"experiment": "x", "cell": f"distribution={d}|algorithm={a}", "algorithm": a, "rep": str(i),
             "seed": str(i), "distribution": d, "variant": a, "comm": "ideal", "queue": "1",
             "world_size": "50.0", "robots": "36", "targets": "200", "t90": "" if t is None else repr(t),
             "censored": str(t is None), "delivered": "180", "total_targets": "200",
             "sim_time": "5000.0" if t is None else repr(t), "wall_time": "0.1", "config_hash": "h",
             "version": "0"} for (d, a), ts in spec.items() for i, t in enumerate(ts)]


def test_censored_cells_are_marked_with_a_restricted_mean(tmp_path):
    rows = rows_of({("uniform", "random_walk"): [100.0, 110.0, None],       # one censored at 5000 s
                    ("uniform", "rep_att"): [50.0, 60.0, 55.0]})
    paths = write_report("c", rows, tmp_path, definition={"reference": "random_walk", "time_cap": 5000})
    text = paths[0].read_text()
    # restricted means: RW (100 + 110 + 5000) / 3, Rep-Att 55; Rep-Att over RW
    rw_r = (100 + 110 + 5000) / 3
    assert f"{55.0 / 105.0:.3f} ± " in text                      # the survivors' ratio is still given ...
    assert f"(survivors; 0/3 censored, reference 1 censored; restricted {55.0 / rw_r:.3f})" in text
    assert "(survivors; 1/3 censored; restricted 1.000)" in text      # ... but never unmarked
    assert f"| {rw_r:.1f} |" in text and "1.000 *" in text
    # the test keeps the censored run: restricted means to the cap and the log-rank test
    assert f"| 3 | 2 | 0/1 | restricted mean | 55.0 | {rw_r:.1f} | log-rank |" in text
    with open(tmp_path / "cell_stats.csv", newline="") as f:
        stats = {r["algorithm"]: r for r in csv.DictReader(f)}
    assert float(stats["random_walk"]["rmean_t90"]) == pytest.approx(rw_r)
    assert float(stats["rep_att"]["norm_rmean"]) == pytest.approx(55.0 / rw_r)
    assert float(stats["random_walk"]["cap"]) == 5000.0


def test_uncensored_report_has_no_marks(tmp_path):
    rows = rows_of({("uniform", "random_walk"): [100.0, 110.0], ("uniform", "rep_att"): [50.0, 60.0]})
    text = write_report("u", rows, tmp_path, definition={"reference": "random_walk"})[0].read_text()
    assert "survivors;" not in text and " * |" not in text


def test_idealized_section_names_its_target_count(tmp_path):
    rows = rows_of({("uniform", "random_walk"): [100.0, 110.0], ("uniform", "rep_att"): [50.0, 60.0]})
    ideal = {("uniform", 50.0): {"t_min": 18.0, "printed": 17.0, "form": "per_trip", "n_targets": 180,
                                 "t_min_all": 20.0, "printed_all": 19.0, "n_all": 200}}
    text = write_report("i", rows, tmp_path, definition={"reference": "random_walk"},
                        idealized=ideal)[0].read_text()
    assert "N_T in eq 6 is the goal count, 180 targets: the 90 % of the 200" in text
    assert "T_min N_T = 200 (s)" in text and "| 20.0 | 0.190 | 19.0 |" in text       # 20 / 105


def test_band_figure_has_its_title_and_error_bars(tmp_path):
    cols = ["time_lt_0.5", "time_0.5_1", "time_1_2", "time_gt_2"]
    rows = [{"algorithm": lvl, **dict(zip(cols, map(str, f)))}
            for lvl, f in [("rep_att", (0.3, 0.3, 0.2, 0.2)), ("rep_att", (0.2, 0.3, 0.3, 0.2)),
                           ("random_walk", (0.1, 0.1, 0.3, 0.5)), ("random_walk", (0.05, 0.15, 0.3, 0.5))]]
    paths = write_band_report("e5", rows, tmp_path)
    svg = (tmp_path / "e5_bands.svg").read_text()
    assert "e5: fraction of time per distance band from the source (random_walk, rep_att; 2 runs each)" in svg
    assert "95 % CI" in svg and "&lt; 1 m (all)" in svg
    assert "95 % t-intervals" in paths[0].read_text()


def _git(repo, *args):
    subprocess.run(["git", "-C", str(repo), "-c", "user.name=t", "-c", "user.email=t@t", *args],
                   check=True, capture_output=True)


def test_git_state_of_a_clean_a_dirty_and_no_repository(tmp_path):
    assert git_state(tmp_path) == {"commit": "unknown", "tree_clean": "unknown"}
    _git(tmp_path, "init", "-q")
    (tmp_path / "code.py").write_text("x = 1\n")
    _git(tmp_path, "add", "code.py")
    _git(tmp_path, "commit", "-q", "-m", "one")
    head = subprocess.run(["git", "-C", str(tmp_path), "rev-parse", "HEAD"], capture_output=True,
                          text=True, check=True).stdout.strip()
    assert git_state(tmp_path) == {"commit": head, "tree_clean": "True"}
    (tmp_path / "reports" / "exp").mkdir(parents=True)
    (tmp_path / "reports" / "exp" / "results.csv").write_text("a\n")     # outputs do not count
    assert git_state(tmp_path)["tree_clean"] == "True"
    (tmp_path / "code.py").write_text("x = 2\n")
    assert git_state(tmp_path) == {"commit": head, "tree_clean": "False"}


def test_an_older_table_without_provenance_loads_and_is_upgraded(tmp_path):
    exp = load_experiment(str(TINY))
    columns = columns_for(exp)
    old = [c for c in columns if c not in PROVENANCE_COLUMNS]
    path = tmp_path / "results.csv"
    row = dict.fromkeys(old, "0")
    row.update(cell="algorithm=random_walk|q=q1", t90="", sim_time="1.0")
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=old)
        w.writeheader()
        w.writerow(row)
    with pytest.raises(ValueError):
        ResultsTable(path, columns)                       # not optional: refused, as before
    table = ResultsTable(path, columns, optional=PROVENANCE_COLUMNS)
    assert len(table.rows) == 1 and table.rows[0]["commit"] == "" and table.rows[0]["cell"] == row["cell"]
    with open(path, newline="") as f:
        assert next(csv.reader(f)) == columns             # rewritten with the new columns
    assert PROVENANCE_COLUMNS == ["commit", "tree_clean"]
    assert set(PROVENANCE_COLUMNS).isdisjoint(FIXED_COLUMNS)


def test_runs_record_the_commit_and_reports_ignore_it_as_an_axis(tmp_path):
    exp = load_experiment(str(TINY))
    run_experiment(exp, tmp_path, reps=1, workers=1, progress=False)
    with open(tmp_path / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    state = git_state()
    assert len(rows) == 4 and {(r["commit"], r["tree_clean"]) for r in rows} == {tuple(state.values())}
    session = json.loads((tmp_path / "run_meta.json").read_text())["sessions"][-1]
    assert (session["commit"], session["tree_clean"]) == (state["commit"], state["tree_clean"])
    assert axis_columns(rows) == ["algorithm", "q"]


def test_a_censored_group_gets_kaplan_meier_curves_and_an_uncensored_report_none(tmp_path):
    from repatt_ros.tools.experiments.reports.survival_figure import censored_groups, survival_figure
    rows = rows_of({("uniform", "random_walk"): [100.0, 200.0, None, None],  # two censored at 5000 s
                    ("uniform", "rep_att"): [50.0, 60.0, 70.0, 80.0],
                    ("two_clusters", "random_walk"): [100.0, 110.0],
                    ("two_clusters", "rep_att"): [50.0, 60.0]})
    assert censored_groups(rows, ("distribution",)) == [("uniform",)]        # only the group with one
    fig = survival_figure(rows, "algorithm", ["random_walk", "rep_att"], ("distribution",), "t")
    (ax,) = [a for a in fig.axes if a.get_visible()]
    curves = {line.get_label().split(" ")[0]: line for line in ax.get_lines()
              if not line.get_label().startswith("_")}
    rw, ra = curves["random_walk"], curves["rep_att"]
    assert rw.get_label() == "random_walk (2/4 cens.)" and ra.get_label() == "rep_att (0/4 cens.)"
    # Kaplan-Meier by hand: RW 1 -> 3/4 at 100 s -> 1/2 at 200 s, then flat (two censored at the cap)
    assert list(rw.get_ydata()) == [1.0, 0.75, 0.5, 0.5] and list(rw.get_xdata())[:3] == [0.0, 100.0, 200.0]
    assert list(ra.get_ydata()) == [1.0, 0.75, 0.5, 0.25, 0.0]
    assert [line.get_xdata()[0] for line in ax.get_lines() if line.get_label().startswith("_")] == [5000.0]
    text = write_report("k", rows, tmp_path, definition={"reference": "random_walk"})[0].read_text()
    assert "![Kaplan-Meier curves of T90" in text and (tmp_path / "k_survival.png").is_file()
    assert (tmp_path / "k_survival.svg").is_file()
    clean = rows_of({("uniform", "random_walk"): [100.0, 110.0], ("uniform", "rep_att"): [50.0, 60.0]})
    assert survival_figure(clean, "algorithm", ["random_walk", "rep_att"], ("distribution",), "t") is None
    text = write_report("n", clean, tmp_path / "n", definition={"reference": "random_walk"})[0].read_text()
    assert "Kaplan-Meier curves" not in text and not (tmp_path / "n" / "n_survival.png").exists()
