"""The reproduction report (reports/REPRODUCTION.md): current, its statistics and its verdict rules."""
import csv
import math
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from repatt_ros.tools.experiments import cli
from repatt_ros.tools.experiments.reproduction.checks import (
    Check, claim_verdict, evaluate, holm_outcomes, one_sided, part_verdict, value_outcome)
from repatt_ros.tools.experiments.reproduction.conditions import conditions
from repatt_ros.tools.experiments.reproduction.report import (load_claims, load_tables, README_BEGIN,
                                                              readme_block, README_END, write_reproduction)
from repatt_ros.tools.experiments.stats.summary import (
    bootstrap_ratio_of_ratios, ratio_ci, ratio_of_ratios, restricted_mean, welch_test)

ROOT = Path(__file__).resolve().parents[2]
COLUMNS = ["experiment", "cell", "algorithm", "rep", "seed", "distribution", "variant", "comm", "queue",
           "world_size", "robots", "targets", "t90", "censored", "delivered", "total_targets", "sim_time",
           "wall_time", "config_hash", "version"]


def rows_of(spec, comm="ideal", queue=1, world=50.0, extra=None):
    """{(distribution, variant): [t90 or None (censored at 5000 s)]} -> results.csv rows (strings)."""
    rows = []
    for (dist, variant), values in spec.items():
        for rep, t in enumerate(values):
            row = {"experiment": "x", "cell": f"distribution={dist}|algorithm={variant}",
                   "algorithm": variant,
                   "rep": str(rep), "seed": str(rep), "distribution": dist, "variant": variant, "comm": comm,
                   "queue": str(queue), "world_size": str(world), "robots": "36", "targets": "200",
                   "t90": "" if t is None else repr(float(t)), "censored": str(t is None),
                   "delivered": "180", "total_targets": "200", "sim_time": "5000.0" if t is None else repr(t),
                   "wall_time": "0.1", "config_hash": "h", "version": "0.1.0", **(extra or {})}
            rows.append(row)
    return rows


def write_table(folder: Path, rows):
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / "results.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


# --------------------------------------------------------------------------- the committed report
def test_committed_report_is_current(tmp_path):
    """Regenerated from the committed tables, the report and the README block equal the committed ones."""
    committed = ROOT / "reports" / "REPRODUCTION.md"
    assert committed.is_file(), "run `repatt-experiments reproduce` and commit reports/REPRODUCTION.md"
    out = tmp_path / "REPRODUCTION.md"
    _, results = write_reproduction(ROOT / "reports", out, figures=False)
    assert out.read_text() == committed.read_text(), \
        "reports/REPRODUCTION.md is stale: run `repatt-experiments reproduce`"
    readme = (ROOT / "README.md").read_text()
    block = readme.split(README_BEGIN, 1)[1].split(README_END, 1)[0]
    assert block.strip("\n") == "\n".join(readme_block(results)), \
        "README's reproduction block is stale: run `repatt-experiments reproduce`"
    assert [r["id"] for r in results] == [f"C{i}" for i in range(1, 9)]


# --------------------------------------------------------------------------- statistics
def test_welch_hand_computed_and_scipy():
    a, b = [1.0, 2.0, 4.0], [3.0, 5.0, 6.0, 9.0]
    w = welch_test(a, b)
    # va/na = (7/3)/3, vb/nb = 6.25/4: t = (7/3 - 5.75) / sqrt(7/9 + 1.5625)
    assert w["t"] == pytest.approx((7 / 3 - 5.75) / math.sqrt(7 / 9 + 1.5625))
    assert w["df"] == pytest.approx((7 / 9 + 1.5625) ** 2 / ((7 / 9) ** 2 / 2 + 1.5625 ** 2 / 3))
    assert w["t"] == pytest.approx(-2.2334123138816575)
    assert w["df"] == pytest.approx(4.906424158638268)
    ref = stats.ttest_ind(a, b, equal_var=False)
    assert w["p"] == pytest.approx(ref.pvalue)
    assert w["p_less"] == pytest.approx(ref.pvalue / 2)
    assert welch_test([1.0], b) is None


def test_ratio_ci_delta_method_hand_computed():
    r = ratio_ci([9.0, 10.0, 11.0], [4.0, 5.0, 6.0])
    # var(log mean) = s^2 / (n m^2): 1/300 and 1/75; df = (5/300)^2 / ((1/300)^2/2 + (4/300)^2/2) = 25/8.5
    se = math.sqrt(1 / 300 + 1 / 75)
    assert r["se_log"] == pytest.approx(se)
    assert r["df"] == pytest.approx(25 / 8.5)
    q = stats.t.ppf(0.975, 25 / 8.5)
    assert (r["ratio"], r["lo"], r["hi"]) == pytest.approx((2.0, 2 * math.exp(-q * se), 2 * math.exp(q * se)))
    assert r["percent"] == pytest.approx(100.0)
    assert r["lo"] * r["hi"] == pytest.approx(4.0)          # symmetric on the log scale


def test_ratio_of_ratios_hand_computed_and_bootstrap():
    a1, b1, a2, b2 = [9.0, 10.0, 11.0], [4.0, 5.0, 6.0], [19.0, 20.0, 21.0], [4.0, 5.0, 6.0]
    rr = ratio_of_ratios(a1, b1, a2, b2)
    se = math.sqrt(1 / 300 + 1 / 75 + 1 / 1200 + 1 / 75)
    assert rr["ratio"] == pytest.approx(2.0)                  # (20/5) / (10/5)
    assert rr["se_log"] == pytest.approx(se)
    assert rr["z"] == pytest.approx(math.log(2.0) / se)
    assert rr["p"] == pytest.approx(2 * stats.norm.sf(math.log(2.0) / se))
    # a crafted data set, 200 runs a sample: the bootstrap (fixed seed) agrees with the delta method
    rng = np.random.default_rng(7)
    samples = [rng.normal(m, 0.1 * m, 200) for m in (500.0, 250.0, 1500.0, 500.0)]
    delta, boot = ratio_of_ratios(*samples), bootstrap_ratio_of_ratios(*samples, n_boot=4000, seed=3)
    assert boot["ratio"] == pytest.approx(delta["ratio"])
    assert boot["lo"] == pytest.approx(delta["lo"], rel=0.01)
    assert boot["hi"] == pytest.approx(delta["hi"], rel=0.01)
    assert boot == bootstrap_ratio_of_ratios(*samples, n_boot=4000, seed=3)     # the seed fixes it
    assert delta["p_greater"] < 1e-6 and boot["p_greater"] == 0.0


def test_restricted_mean_counts_censored_runs_at_the_cap():
    rows = rows_of({("uniform", "rep_att"): [10.0, 20.0, None]})
    rm = restricted_mean(rows)
    assert rm["cap"] == 5000.0 and rm["n"] == 3
    assert rm["rmean"] == pytest.approx((10 + 20 + 5000) / 3)
    half = stats.t.ppf(0.975, 2) * np.std([10, 20, 5000], ddof=1) / math.sqrt(3)
    assert rm["rmean_ci"] == pytest.approx(half)
    assert restricted_mean(rows_of({("uniform", "rep_att"): [10.0, 20.0]}))["rmean"] == pytest.approx(15.0)


# --------------------------------------------------------------------------- checks and verdicts
def test_verdict_rules():
    assert part_verdict(["holds", "holds"]) == "reproduced"
    assert part_verdict(["holds", "holds", "untested"]) == "reproduced in part"   # untested: not all
    assert part_verdict(["holds", "opposite"]) == "contradicted in part"          # the contradiction shows
    assert part_verdict(["holds", "differs", "holds"]) == "contradicted in part"
    assert part_verdict(["holds", "not shown"]) == "reproduced in part"
    assert part_verdict(["differs", "opposite", "untested"]) == "contradicted"
    assert part_verdict(["differs", "not shown"]) == "contradicted in part"
    assert part_verdict(["not shown", "not shown"]) == "not shown"
    assert part_verdict(["untested"]) == "untested"
    assert claim_verdict(["reproduced", "reproduced"]) == "reproduced"
    assert claim_verdict(["reproduced", "contradicted"]) == "contradicted in part"
    assert claim_verdict(["contradicted in part", "contradicted in part"]) == "contradicted in part"
    assert claim_verdict(["contradicted", "contradicted", "untested"]) == "contradicted"
    assert claim_verdict(["reproduced", "untested"]) == "reproduced in part"      # C7: hardware untested
    assert claim_verdict(["reproduced", "reproduced in part"]) == "reproduced in part"
    assert claim_verdict(["not shown", "reproduced"]) == "reproduced in part"
    assert claim_verdict(["not shown", "untested"]) == "not shown"
    assert claim_verdict(["untested"]) == "untested"                              # C8: nothing tested


def _tables(fast, slow, comm="ideal"):
    rows = rows_of({("uniform", "rep_att"): fast, ("uniform", "random_walk"): slow}, comm=comm)
    return {"t": rows}


def _spec(kind, **extra):
    return {"kind": kind, "table": "t", "where": {"distribution": "uniform", "world_size": 50},
            "a": {"variant": "rep_att"}, "b": {"variant": "random_walk"}, "label": "x", **extra}


def test_faster_check_outcomes():
    fast, slow = [100.0, 102.0, 98.0, 101.0], [200.0, 205.0, 195.0, 199.0]
    assert evaluate(_spec("faster"), _tables(fast, slow)).outcome == "holds"
    assert evaluate(_spec("faster"), _tables(slow, fast)).outcome == "opposite"
    assert evaluate(_spec("faster"), _tables(fast, [90.0, 110.0, 100.0, 104.0])).outcome == "not shown"
    assert evaluate(_spec("faster"), {}).outcome == "untested"          # the table is not there
    censored = evaluate(_spec("faster"), _tables(fast + [None], slow))
    assert censored.censored == (1, 0) and "censored 1/0" in censored.test
    assert censored.test.startswith("log-rank p = ")         # censored runs kept, as survival data


def test_censored_runs_are_kept_as_survival_data():
    """Dropping the censored (slowest) runs made a slow side look fast; the log-rank test keeps them."""
    quick = [100.0, 101.0, 99.0, 100.5, 100.2, 99.8]
    mixed = [90.0, 91.0, 89.0, None, None, None]             # half censored at the 5000-s cap
    check = evaluate(_spec("faster", censored_max=0.5), _tables(mixed, quick))
    assert check.outcome == "not shown"                      # Welch on the reached runs said "holds"
    assert "censored 3/0" in check.test
    # beyond 20 % censored (the rules' limit) no decision is taken on restricted means at all
    heavy = evaluate(_spec("faster"), _tables(mixed, quick))
    assert heavy.outcome == "not decidable (censored)" and "censored 3/6 (50 %) and 0/6 (0 %)" in heavy.test
    # the ratio is of restricted means to the cap: (90 + 91 + 89 + 3 * 5000) / 6 over 100.083
    assert check.effect[0] == pytest.approx(((90 + 91 + 89 + 15000) / 6) / np.mean(quick), rel=1e-9)
    reached = evaluate(_spec("faster"), _tables([90.0, 91.0, 89.0], quick))
    assert reached.outcome == "holds"                        # what dropping them would have said


def test_value_and_bound_check_outcomes():
    fast, slow = [100.0, 102.0, 98.0, 101.0], [200.0, 205.0, 195.0, 199.0]     # ratio 0.5016
    tables = _tables(fast, slow)
    assert evaluate(_spec("ratio_value", paper=0.5), tables).outcome == "holds"
    assert evaluate(_spec("ratio_value", paper=0.3), tables).outcome == "differs"
    assert evaluate(_spec("ratio_value", paper=2.0), tables).outcome == "opposite"
    assert evaluate(_spec("ratio_bound", paper=0.6), tables).outcome == "holds"
    assert evaluate(_spec("ratio_bound", paper=0.3), tables).outcome == "opposite"
    # the band: 0.5 +- 1 % is narrower than the CI (about 0.49 to 0.51): neither inside nor outside
    narrow = evaluate(_spec("ratio_value", paper=0.5, tolerance=0.01), tables)
    assert narrow.outcome == "not shown" and "TOST against [0.495, 0.505]" in narrow.test
    # a bound the estimate keeps but the CI crosses is not shown (it held on the estimate before);
    # with no tolerance: the rules give a bound its value's band, whose top 0.5025 * 1.1 the CI is below
    assert evaluate(_spec("ratio_bound", paper=0.5025, tolerance=0.0), tables).outcome == "not shown"
    assert evaluate(_spec("ratio_bound", paper=0.5025), tables).outcome == "holds"


def test_a_wide_ci_is_never_agreement():
    """The old rule held a value whenever the paper's number was inside the CI: imprecise data won."""
    wide_a, wide_b = [50.0, 150.0, 100.0, 60.0, 140.0], [100.0, 100.5, 99.5, 100.0, 100.2]
    tables = _tables(wide_a, wide_b)
    check = evaluate(_spec("ratio_value", paper=1.0), tables)
    assert check.effect[1] < 1.0 < check.effect[2]         # the paper's number inside the CI
    assert check.outcome == "not shown"


def test_tost_and_one_sided_p_by_hand():
    """Log ratio 0, se 0.05, df 20: the t statistics against the band [0.9, 1.1] by hand."""
    r = {"ratio": 1.0, "lo": 0.9, "hi": 1.1, "se_log": 0.05, "df": 20.0}
    below, above = one_sided(r, 1.1)
    t = (0.0 - math.log(1.1)) / 0.05                        # -1.906
    assert below == pytest.approx(stats.t.cdf(t, 20)) and above == pytest.approx(stats.t.sf(t, 20))
    outcome, p, text = value_outcome(r, 1.0, 0.10)
    t_lo = (0.0 - math.log(0.9)) / 0.05                     # +2.107: above the lower edge
    assert p == pytest.approx(max(stats.t.sf(t_lo, 20), stats.t.cdf(t, 20)))   # 0.0356
    assert p == pytest.approx(0.0356, abs=5e-4)
    assert outcome == "not shown"                            # TOST needs p < 0.025 (the 95 % CI inside)
    outcome, p, _ = value_outcome(dict(r, se_log=0.03), 1.0, 0.10)
    assert outcome == "holds" and p < 0.025


def test_holm_turns_a_marginal_outcome_into_not_shown():
    checks = [Check("a", "", "", "", "holds", p=0.001), Check("b", "", "", "", "holds", p=0.02),
              Check("c", "", "", "", "holds", p=0.01, alpha=0.025), Check("d", "", "", "", "untested")]
    holm_outcomes(checks)
    # family of 3: 0.001 * 3; the one-sided 0.01 enters as 0.02 (rank 2 of 3, x2) -> 0.04; 0.02 * 1 -> 0.04
    assert [c.p_holm for c in checks[:3]] == pytest.approx([0.003, 0.04, 0.04])
    assert [c.outcome_holm for c in checks] == ["holds", "holds", "holds", "untested"]
    checks = [Check("a", "", "", "", "holds", p=0.03), Check("b", "", "", "", "opposite", p=0.04)]
    holm_outcomes(checks)
    assert [c.outcome_holm for c in checks] == ["not shown", "not shown"]   # 0.06, 0.06


def test_missing_tables_are_not_yet_run_and_robustness_is_used(tmp_path):
    fast, slow = [100.0, 102.0, 98.0, 101.0], [200.0, 205.0, 195.0, 199.0]
    write_table(tmp_path / "exp1_idealised",
                rows_of({(d, v): (fast if v == "rep_att" else slow) for d in ("uniform", "one_cluster")
                         for v in ("rep_att", "random_walk", "repeller")}))
    tables, sources, extras = load_tables(tmp_path)
    assert tables["exp2_noise_queue"] is None
    assert {s["name"]: s["note"] for s in sources}["exp7_robustness"] == "not yet run"
    layout = [dict(r, layout=lay) for lay in ("seed_a", "seed_b")
              for r in rows_of({("uniform", "rep_att"): fast if lay == "seed_a" else slow,
                                ("uniform", "random_walk"): slow})]
    write_table(tmp_path / "exp7_robustness", layout)
    out = tmp_path / "REPRODUCTION.md"
    write_reproduction(tmp_path, out, figures=False)
    text = out.read_text()
    assert "not yet run (exp2_noise_queue)" in text
    assert "| layout=seed_a |" in text and "| layout=seed_b |" in text
    assert "uniform: Rep-Att < Random Walk: no difference (equivalent within ±10 %)" in text   # seed_b: equal
    assert [c for c, _ in conditions(layout)] == ["layout=seed_a", "layout=seed_b"]


def test_sensitivity_table_borrows_random_walk_and_separates_the_filter(tmp_path):
    fast, slow, mid = [100.0, 102.0, 98.0, 101.0], [200.0, 205.0, 195.0, 199.0], [150.0, 152.0, 148.0, 151.0]
    rows = [dict(r, choice="default") for r in
            rows_of({("uniform", "random_walk"): slow}, comm="noisy_sound", queue=40)
            + rows_of({("uniform", "rep_att"): fast}, comm="noisy_sound", queue=40)]
    rows += [dict(r, choice="sliding_filter")                 # no Random Walk: it hears nothing
             for r in rows_of({("uniform", "rep_att"): [300.0, 305.0, 295.0, 299.0]}, comm="noisy_sound",
                              queue=40)]
    rows += [dict(r, choice="noise_free_q40")
             for r in rows_of({("uniform", "rep_att"): mid}, comm="sound", queue=40)]
    rows += [dict(r, choice="noise_free_q1") for r in rows_of({("uniform", "rep_att"): slow}, comm="sound")]
    write_table(tmp_path / "sens_choices", rows)
    out = tmp_path / "REPRODUCTION.md"
    write_reproduction(tmp_path, out, figures=False)
    c5 = out.read_text().split("## C5")[1].split("## C6")[0]
    assert "| choice=default | 2 | contradicted in part |" in c5   # faster holds; its 10.38 % differs (50 %)
    assert "| choice=sliding_filter | 2 | contradicted |" in c5  # 300 s against the default's 200 s
    c6 = out.read_text().split("## C6")[1].split("## C7")[0]
    assert "The filter apart from the noise (`sens_choices`" in c6
    assert "| uniform | 0.752 (" in c6                  # noise-free Q40 / noise-free Q1 = 150.25 / 199.75


def test_cli_reproduce_writes_report_and_readme(tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text(f"intro\n\n{README_BEGIN}\nSTALE BLOCK\n{README_END}\n\nrest\n")
    write_table(tmp_path / "reports" / "exp1_idealised",
                rows_of({("uniform", v): [100.0, 102.0, 98.0] for v in ("rep_att", "random_walk")}))
    assert cli.main(["reproduce", "--reports", str(tmp_path / "reports"), "--readme", str(readme)]) == 0
    assert (tmp_path / "reports" / "REPRODUCTION.md").is_file()
    text = readme.read_text()
    assert text.startswith("intro\n") and text.endswith("\n\nrest\n") and "STALE BLOCK" not in text
    assert "- **C1** (exp 1)" in text


def test_cli_reproduce_says_what_it_is_doing_on_stderr_unless_quiet(tmp_path, capsys):
    write_table(tmp_path / "reports" / "exp1_idealised",
                rows_of({("uniform", v): [100.0, 102.0, 98.0] for v in ("rep_att", "random_walk")}))
    out = tmp_path / "out" / "REPRODUCTION.md"
    args = ["reproduce", "--reports", str(tmp_path / "reports"), "--out", str(out), "--readme", ""]
    assert cli.main(args) == 0
    cap = capsys.readouterr()
    steps = [line.strip() for line in cap.err.splitlines() if line.startswith("  ")]
    claims = list(load_claims())
    assert steps == [
        "loading the statistics and the plots (scipy, matplotlib)",
        f"reading the tables under {tmp_path / 'reports'}/",
        f"evaluating the claims ({', '.join(claims)})",
        "checking the evidence (the facts of config/claims.yaml) against the numbers",
        f"drawing the figures into {out.parent / 'reproduction'}/",
        *[f"re-evaluating {c} under the robustness and sensitivity conditions ({k}/{len(claims)})"
          for k, c in enumerate(claims, 1)],
        f"writing {out}"]
    written = cap.out.splitlines()                       # stdout: only the files written
    assert written[0] == str(out) and all(Path(p).is_file() for p in written)

    assert cli.main(args + ["--quiet"]) == 0
    cap = capsys.readouterr()
    assert cap.out.splitlines() == written
    assert all(line.startswith("repatt-experiments reproduce: evidence contradicted: ")
               for line in cap.err.splitlines())         # the findings stay, the progress goes
