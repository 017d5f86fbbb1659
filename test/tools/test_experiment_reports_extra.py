"""Reports of the choice sensitivity study and of the source-localisation experiment."""
import numpy as np
import pytest

from repatt_ros.tools.experiments.reports.bands import band_stats, within_test, write_band_report
from repatt_ros.tools.experiments.reports.cells import write_report


def _row(algorithm, choice, t90, rep):
    return {"experiment": "x", "cell": f"algorithm={algorithm}|choice={choice}", "algorithm": algorithm,
            "choice": choice, "rep": str(rep), "seed": str(rep), "distribution": "uniform",
            "variant": algorithm, "comm": "ideal", "queue": "1", "world_size": "50.0", "robots": "36",
            "targets": "200", "t90": "" if t90 is None else str(t90), "censored": str(t90 is None),
            "delivered": "180", "total_targets": "200", "sim_time": "100", "wall_time": "0.1",
            "config_hash": "h", "version": "0"}


def test_choice_section_flags_a_real_change_and_a_censoring_change(tmp_path):
    rows = []
    for rep in range(10):
        for alg in ("random_walk", "rep_att"):
            rows.append(_row(alg, "default", 300 + rep, rep))
            rows.append(_row(alg, "slower", 600 + rep, rep))           # T90 doubles
            rows.append(_row(alg, "same", 300 + (rep * 7) % 10, rep))  # same distribution of T90
            rows.append(_row(alg, "stalls", None if rep < 8 else 300, rep))  # mostly censored
    paths = write_report("x", rows, tmp_path, definition={"reference": "random_walk"})
    text = paths[0].read_text()
    assert "## Effect of each choice" in text
    section = text.split("## Effect of each choice")[1]
    assert "- `slower`: uniform/random_walk, uniform/rep_att" in section
    assert "- `stalls`:" in section
    assert "No significant change: `same`." in section


def _band_rows(level, fractions):
    cols = ["time_lt_0.5", "time_0.5_1", "time_1_2", "time_gt_2"]
    return [{"algorithm": level, **{c: str(v) for c, v in zip(cols, f)}} for f in fractions]


def test_band_statistics_and_within_one_metre_test(tmp_path):
    rng = np.random.default_rng(0)
    near = [(0.3 + 0.05 * z, 0.3, 0.2, 0.2 - 0.05 * z) for z in rng.standard_normal(30)]
    far = [(0.1 + 0.02 * z, 0.15, 0.3, 0.45 - 0.02 * z) for z in rng.standard_normal(30)]
    rows = _band_rows("rep_att", near) + _band_rows("random_walk", far)
    st = band_stats(rows)
    assert list(st) == ["random_walk", "rep_att"]
    m, half, n = st["rep_att"]["time_0.5_1"]
    assert m == pytest.approx(0.3) and half == pytest.approx(0.0) and n == 30
    res = within_test(rows, "rep_att", "random_walk", 1.0)
    assert res["mean_a"] == pytest.approx(0.6, abs=0.03) and res["mean_b"] == pytest.approx(0.25, abs=0.02)
    assert res["p_greater"] < 1e-6 and res["t"] > 0
    paths = write_band_report("e5", rows, tmp_path, definition={"compare": [["rep_att", "random_walk"]]})
    text = paths[0].read_text()
    assert "< 0.5 m" in text and "> 2 m" in text and "A more within 1 m" in text
    for p in paths[1:]:
        assert p.exists() and p.name in text


def test_a_ros_band_report_says_where_its_rows_ran_not_fast_engine(tmp_path):
    # issue 33: reports/exp5_ros (ROS rows beside the engine's) called itself the "fast-engine
    # version": the definition's description named a platform; the report now says where its
    # rows ran, from their platform column, and the description names none
    from repatt_ros.tools.experiments.definitions import load_experiment
    from repatt_ros.tools.experiments.reports.bands import write_platform_band_report
    exp = load_experiment("exp5_source_localisation")
    assert "engine" not in exp.description and "ROS" not in exp.description
    rng = np.random.default_rng(1)
    fractions = [(0.1, 0.2, 0.3 + 0.01 * z, 0.4 - 0.01 * z) for z in rng.standard_normal(6)]
    rows = [{**r, "platform": p} for p in ("ros", "engine")
            for r in _band_rows("rep_att", fractions[:3]) + _band_rows("random_walk", fractions[3:])]
    ros = write_platform_band_report(exp.name, [r for r in rows if r["platform"] == "ros"], tmp_path / "ros",
                                     definition={"description": exp.description})[0].read_text()
    both = write_platform_band_report(exp.name, rows, tmp_path / "both",
                                      definition={"description": exp.description})[0].read_text()
    assert "fast-engine" not in ros and "fast engine" not in ros
    assert "Runs on the ROS 2 + pybullet stack (platform ros)." in ros
    assert ("Runs on the ROS 2 + pybullet stack (platform ros) and on the fast engine (platform engine)."
            in both)
