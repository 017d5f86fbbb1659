"""Experiment statistics (T90 means, 95 % CI, normalisation, Welch) and the report writer."""
import csv
import io
import math
import re

import pytest

from repatt_ros.tools.experiments.reports.cells import write_report
from repatt_ros.tools.experiments.stats.summary import (
    cell_stats, compare, normalise, ordered_levels, reached_t90, welch)

COLUMNS = ["experiment", "cell", "distribution", "algorithm", "rep", "seed", "variant", "comm",
           "queue", "world_size", "robots", "targets", "t90", "censored", "delivered",
           "total_targets", "sim_time", "wall_time", "config_hash", "version"]
T975_2 = 4.302652729749464          # t.ppf(0.975, 2)
T975_1 = 12.706204736174694         # t.ppf(0.975, 1)


def as_csv_rows(rows, columns=COLUMNS):
    """Round-trip rows through csv so every value is a string, as results.csv gives them."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=columns)
    w.writeheader()
    w.writerows(rows)
    return list(csv.DictReader(io.StringIO(buf.getvalue())))


def make_rows(spec, world=50.0, comm="ideal", extra=None):
    """spec: {(distribution, algorithm): [t90 or None (censored), ...]} -> csv rows."""
    rows = []
    for (dist, alg), values in spec.items():
        for rep, t in enumerate(values):
            variant = alg if alg in ("random_walk", "repeller", "rep_att", "global_detector") else "rep_att"
            row = {"experiment": "synthetic", "cell": f"distribution={dist}|algorithm={alg}",
                   "distribution": dist, "algorithm": alg, "rep": rep, "seed": 1000 + rep,
                   "variant": variant, "comm": comm, "queue": 1, "world_size": world,
                   "robots": 36, "targets": 200, "t90": "" if t is None else repr(float(t)),
                   "censored": t is None, "delivered": 180 if t is not None else 150,
                   "total_targets": 200, "sim_time": 5000.0 if t is None else t,
                   "wall_time": 0.1, "config_hash": "abc", "version": "0.1.0"}
            row.update((extra or {}).get(alg, {}))
            rows.append(row)
    return as_csv_rows(rows, COLUMNS + [k for k in rows[0] if k not in COLUMNS])


def by(stats, **keys):
    (hit,) = [s for s in stats if all(s[k] == v for k, v in keys.items())]
    return hit


# --------------------------------------------------------------------------- statistics
def test_ci_hand_checked():
    rows = make_rows({("uniform", "rep_att"): [10, 12, 14]})
    (s,) = cell_stats(rows)
    assert (s["n"], s["n_reached"], s["n_censored"]) == (3, 3, 0)
    assert s["mean_t90"] == pytest.approx(12.0)
    assert s["std_t90"] == pytest.approx(2.0)
    assert s["ci_t90"] == pytest.approx(T975_2 * 2.0 / math.sqrt(3))
    assert s["ci_t90"] == pytest.approx(4.968275, abs=1e-6)


def test_censored_rows_excluded_from_means_but_counted():
    rows = make_rows({("uniform", "rep_att"): [10, None, 12, None, 14]})
    (s,) = cell_stats(rows)
    assert (s["n"], s["n_reached"], s["n_censored"]) == (5, 3, 2)
    assert s["mean_t90"] == pytest.approx(12.0)
    assert s["ci_t90"] == pytest.approx(T975_2 * 2.0 / math.sqrt(3))
    assert reached_t90(rows) == [10.0, 12.0, 14.0]


def test_one_reached_run_gives_a_mean_but_no_spread_and_none_gives_none():
    rows = make_rows({("uniform", "rep_att"): [10, None], ("uniform", "random_walk"): [None]})
    one, none = by(cell_stats(rows), algorithm="rep_att"), by(cell_stats(rows), algorithm="random_walk")
    assert one["mean_t90"] == 10.0 and one["std_t90"] is None and one["ci_t90"] is None
    assert none["mean_t90"] is None and none["n_censored"] == 1


def test_normalise_fixed_numbers():
    rows = make_rows({("uniform", "random_walk"): [18, 22], ("uniform", "rep_att"): [10, 12, 14],
                      ("one_cluster", "random_walk"): [40, 40, 40], ("one_cluster", "rep_att"): [10, 30],
                      ("four_clusters", "rep_att"): [5, 7]})
    stats = normalise(cell_stats(rows))
    rw = by(stats, distribution="uniform", algorithm="random_walk")
    ra = by(stats, distribution="uniform", algorithm="rep_att")
    assert rw["norm_mean"] == pytest.approx(1.0)
    assert rw["norm_ci"] == pytest.approx(T975_1 * math.sqrt(8) / math.sqrt(2) / 20.0)
    assert ra["norm_mean"] == pytest.approx(12.0 / 20.0)
    assert ra["norm_ci"] == pytest.approx(T975_2 * 2.0 / math.sqrt(3) / 20.0)
    oc = by(stats, distribution="one_cluster", algorithm="rep_att")   # its own reference (40 s)
    assert oc["norm_mean"] == pytest.approx(20.0 / 40.0)
    assert oc["norm_ci"] == pytest.approx(T975_1 * math.sqrt(200) / math.sqrt(2) / 40.0)
    orphan = by(stats, distribution="four_clusters")                  # no random walk there
    assert orphan["norm_mean"] is None and orphan["norm_ci"] is None


def test_order_of_levels_is_stable():
    assert ordered_levels(["zeta", "rep_att", "global_detector", "alpha", "random_walk",
                           "repeller"]) == ["random_walk", "repeller", "rep_att",
                                            "global_detector", "zeta", "alpha"]
    assert ordered_levels(["uniform", "one_cluster", "half_cluster"]) == \
        ["one_cluster", "uniform", "half_cluster"]
    stats = cell_stats(make_rows({("uniform", "rep_att"): [1, 2], ("one_cluster", "random_walk"): [1, 2],
                                  ("one_cluster", "rep_att"): [1, 2]}))
    assert [(s["distribution"], s["algorithm"]) for s in stats] == \
        [("one_cluster", "random_walk"), ("one_cluster", "rep_att"), ("uniform", "rep_att")]


def welch_by_hand(a, b):
    """Welch t and two-sided p from the formulas, with a hand-integrated t density."""
    na, nb = len(a), len(b)
    ma, mb = sum(a) / na, sum(b) / nb
    va = sum((x - ma) ** 2 for x in a) / (na - 1)
    vb = sum((x - mb) ** 2 for x in b) / (nb - 1)
    se2 = va / na + vb / nb
    t = (ma - mb) / math.sqrt(se2)
    df = se2 ** 2 / ((va / na) ** 2 / (na - 1) + (vb / nb) ** 2 / (nb - 1))
    c = math.gamma((df + 1) / 2) / (math.sqrt(df * math.pi) * math.gamma(df / 2))

    def pdf(x):
        return c * (1 + x * x / df) ** (-(df + 1) / 2)

    n, h = 4000, abs(t) / 4000                                    # Simpson on [0, |t|]
    area = pdf(0) + pdf(abs(t)) + sum((4 if i % 2 else 2) * pdf(i * h) for i in range(1, n))
    return t, 1.0 - 2.0 * area * h / 3.0


def test_welch_against_the_formula():
    a, b = [10, 12, 14], [15, 18, 21, 24]
    t_hand, p_hand = welch_by_hand(a, b)
    # mean 12 vs 19.5, variances 4 and 15: t = -7.5 / sqrt(4/3 + 15/4)
    assert t_hand == pytest.approx(-7.5 / math.sqrt(4 / 3 + 15 / 4))
    rows = make_rows({("uniform", "rep_att"): a + [None], ("uniform", "random_walk"): b})
    t, p = welch([r for r in rows if r["algorithm"] == "rep_att"],
                 [r for r in rows if r["algorithm"] == "random_walk"])
    assert t == pytest.approx(t_hand, rel=1e-12)
    assert p == pytest.approx(p_hand, rel=1e-6)
    assert 0.01 < p < 0.05


def test_welch_needs_two_reached_runs_a_side():
    rows = make_rows({("uniform", "rep_att"): [10, None], ("uniform", "random_walk"): [1, 2, 3]})
    assert welch([r for r in rows if r["algorithm"] == "rep_att"], rows) is None


def test_compare_per_distribution():
    rows = make_rows({("uniform", "rep_att"): [10, 12, 14], ("uniform", "random_walk"): [15, 18, 21, 24],
                      ("one_cluster", "rep_att"): [10, 20], ("one_cluster", "random_walk"): [11, 19]})
    out = compare(rows, "rep_att", "random_walk")
    assert [c["distribution"] for c in out] == ["one_cluster", "uniform"]
    oc, un = out
    assert (oc["mean_a"], oc["mean_b"], oc["significant"]) == (15.0, 15.0, False)
    assert oc["p"] == pytest.approx(1.0)
    assert (un["mean_a"], un["mean_b"], un["significant"]) == (12.0, 19.5, True)
    assert un["t"] == pytest.approx(welch_by_hand([10, 12, 14], [15, 18, 21, 24])[0])


# --------------------------------------------------------------------------- report
def named_files(text):
    """Every file name the markdown mentions: link targets and `backticked` names."""
    names = set(re.findall(r"\]\(([^)\s]+)\)", text))
    names |= set(re.findall(r"`([\w.\-]+\.(?:png|svg|csv|md))`", text))
    return names


def check_named_files_exist(report, out_dir):
    text = report.read_text()
    names = named_files(text)
    assert names, "the report names no files"
    for name in names:
        assert (out_dir / name).is_file(), name
    return text, names


def test_report_of_a_synthetic_experiment(tmp_path):
    spec = {}
    for dist, base in (("uniform", 100.0), ("two_clusters", 200.0)):
        spec[(dist, "custom_level")] = [base * 0.9, base * 0.95]                 # unknown name
        spec[(dist, "rep_att")] = [base * 0.5, base * 0.55, base * 0.6]
        spec[(dist, "random_walk")] = [base, base * 1.1, None]                     # one censored
        spec[(dist, "repeller")] = [base * 0.8, base * 0.85, base * 0.9]
        spec[(dist, "global_detector")] = [base * 0.3, base * 0.31]
    rows = make_rows(spec)
    meta = {"command": "repatt-experiments run synthetic", "seed": 1000, "wall time (s)": 1.5,
            "cores": 4, "date": "2024-01-01"}
    idealized = {("uniform", 50.0): 20.0, ("two_clusters", "50"): 30.0}
    paths = write_report("synthetic", rows, tmp_path, definition={"description": "A test."},
                         idealized=idealized, meta=meta)
    assert paths[0] == tmp_path / "REPORT.md"
    assert all(p.is_file() for p in paths)
    text, names = check_named_files_exist(paths[0], tmp_path)
    for heading in ("## T90 per cell", "## Normalised T90", "## Censored runs",
                    "## Idealized foraging", "## Welch t-tests", "## Figures"):
        assert heading in text
    assert {"synthetic_bars.png", "synthetic_bars.svg"} <= names
    assert "synthetic_queue.png" not in names and not (tmp_path / "synthetic_queue.png").exists()
    assert (tmp_path / "synthetic_bars.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    svg = (tmp_path / "synthetic_bars.svg").read_text()
    assert "<svg" in svg and "idealized" in svg and "custom_level" in svg
    for value in meta.values():
        assert str(value) in text.split("## T90 per cell")[0]
    assert "| rep_att | random_walk | two_clusters |" in text
    assert "| rep_att | repeller | uniform |" in text
    assert "1/3" in text                                       # censored counts
    # normalised by the random-walk mean of the same distribution: uniform 105 s
    assert f"{0.55 * 100 / 105:.3f} ±" in text
    assert f"{20.0 / 105:.3f}" in text                         # idealized, normalised
    # levels in the stable order, unknown ones last
    header = next(line for line in text.splitlines() if line.startswith("| distribution | random_walk"))
    assert header.split("|")[2:7] == [" random_walk ", " repeller ", " rep_att ",
                                      " global_detector ", " custom_level "]


def test_report_of_a_queue_experiment(tmp_path):
    spec = {("two_clusters", "random_walk"): [100, 110], ("two_clusters", "rep_att_noiseless"): [50, 55],
            ("two_clusters", "q1"): [90, 95], ("two_clusters", "q5"): [70, 75],
            ("two_clusters", "q40"): [60, 62]}
    extra = {"random_walk": {"comm": "sound"}, "rep_att_noiseless": {"comm": "sound"},
             "q1": {"comm": "noisy_sound"}, "q5": {"comm": "noisy_sound", "queue": 5},
             "q40": {"comm": "noisy_sound", "queue": 40}}
    rows = make_rows(spec, extra=extra)
    definition = {"reference": "random_walk", "compare": [["q40", "random_walk"]]}
    paths = write_report("noise", rows, tmp_path, definition=definition)
    text, names = check_named_files_exist(paths[0], tmp_path)
    assert {"noise_bars.png", "noise_bars.svg", "noise_queue.png", "noise_queue.svg"} <= names
    assert all(p.is_file() for p in paths)
    assert "| q40 | random_walk | two_clusters |" in text
    assert "rep_att | random_walk" not in text                 # no such levels here


def test_report_with_a_numeric_q_column(tmp_path):
    spec = {("uniform", "random_walk"): [100, 110], ("uniform", "rep_att"): [50, 60]}
    rows = make_rows(spec)
    noisy = []
    for q, t in ((1, 90), (10, 70), (40, 60)):
        for rep in range(2):
            noisy.append({**rows[-1], "algorithm": "rep_att_noisy", "comm": "noisy_sound",
                          "queue": str(q), "q": str(q), "t90": str(t + rep), "rep": str(rep)})
    rows = [{**r, "q": ""} for r in rows] + noisy
    paths = write_report("qcol", rows, tmp_path)
    _, names = check_named_files_exist(paths[0], tmp_path)
    assert {"qcol_queue.png", "qcol_queue.svg"} <= names
