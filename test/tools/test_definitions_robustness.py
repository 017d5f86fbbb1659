"""The definitions of issue 12: exp7_robustness, sens_choices (alias exp6_choices), ``exclude``."""
import pytest

from repatt_ros.core.params import ParamError
from repatt_ros.tools.experiments import cli
from repatt_ros.tools.experiments.definitions import ALIASES, available, load_experiment
from repatt_ros.tools.experiments.stats.multiple import holm

SIGNAL_ONLY = {"ambient_once", "sliding_filter", "adjacent_filter", "restart_on_turn",
               "combine_multiply", "noise_bound", "noise_free_q40", "noise_free_q1"}


def test_exp7_cells_are_the_claims_cells_under_every_setup():
    exp = load_experiment("exp7_robustness")
    cells = exp.cells()
    assert exp.repetitions == 30
    assert {c.levels["distribution"] for c in cells} == {"uniform", "half_cluster", "four_clusters"}
    setups = list(exp.axes["setup"])
    seeds = [f"layout_seed_{k}" for k in range(1, 6)]
    assert setups == ["fixed_rings", "redrawn"] + seeds + ["annulus_start"]
    assert len(cells) == 3 * 7 * 8
    by = {tuple(c.levels.values()): exp.params(c) for c in cells}
    p = by[("uniform", "rep_att", "fixed_rings")]
    assert (p.world.redraw_layout, p.world.layout_seed, p.world.start_mode) == (False, 1906070300, "rings")
    assert (p.signal.comm, p.controller.variant) == ("ideal", "rep_att")
    assert by[("uniform", "rep_att", "redrawn")].world.redraw_layout is True
    assert {by[("uniform", "rep_att", s)].world.layout_seed for s in seeds} == {1, 2, 3, 4, 5}
    a = by[("four_clusters", "rep_att_noisy_q40", "annulus_start")]
    w = a.world
    assert (w.start_mode, w.start_inner_radius, w.start_outer_radius) == ("annulus", 0.8, 4.0)
    assert (a.signal.comm, a.signal.queue) == ("noisy_sound", 40)
    noiseless = by[("half_cluster", "rep_att_noiseless", "fixed_rings")]
    assert (noiseless.signal.comm, noiseless.signal.queue) == ("sound", 1)
    # the set-ups share the robots' seeds
    key = {c.key: c for c in cells}
    fixed = key["distribution=uniform|algorithm=rep_att|setup=fixed_rings"]
    other = key["distribution=uniform|algorithm=rep_att|setup=layout_seed_3"]
    assert exp.seed(fixed, 4) == exp.seed(other, 4)
    walk = key["distribution=uniform|algorithm=random_walk|setup=fixed_rings"]
    assert exp.seed(fixed, 4) != exp.seed(walk, 4)


def test_sens_choices_runs_every_choice_on_all_five_distributions():
    exp = load_experiment("sens_choices")
    cells = exp.cells()
    choices = list(exp.axes["choice"])
    for name in ("adjacent_filter", "restart_on_turn", "nest_radius_1m", "cluster_radius_5m",
                 "cluster_distance_12m", "avoid_exact_normal", "avoid_random_turn",
                 "pickup_margin_0_1m", "noise_bound", "noise_free_q40", "noise_free_q1"):
        assert name in choices
    got = {(c.levels["distribution"], c.levels["algorithm"], c.levels["choice"]) for c in cells}
    for choice in choices:
        dists = {d for d, a, ch in got if ch == choice and a == "rep_att"}
        expect = 4 if choice.startswith("cluster_") else 5
        assert len(dists) == expect, choice
        assert any(ch == choice and a == "random_walk" for _, a, ch in got) == (choice not in SIGNAL_ONLY)
    assert ("uniform", "rep_att", "cluster_radius_5m") not in got
    assert len(cells) == 5 * (2 * (len(choices) - len(SIGNAL_ONLY)) + len(SIGNAL_ONLY)) - 2 * 2
    by = {(d, a, ch): exp.params(c) for c in cells for d, a, ch in [tuple(c.levels.values())]}
    p = by[("one_cluster", "rep_att", "default")]
    s = p.signal
    assert (s.comm, s.queue, s.filter, s.noise_kind) == ("noisy_sound", 40, "block", "std")
    assert by[("one_cluster", "rep_att", "noise_free_q40")].signal.comm == "sound"
    assert by[("one_cluster", "rep_att", "noise_free_q40")].signal.queue == 40
    q1 = by[("one_cluster", "rep_att", "noise_free_q1")].signal
    assert (q1.comm, q1.queue) == ("sound", 1)
    assert by[("two_clusters", "rep_att", "adjacent_filter")].signal.filter == "adjacent"
    assert by[("two_clusters", "rep_att", "restart_on_turn")].signal.filter_restart == "search_and_turn"
    assert by[("two_clusters", "random_walk", "avoid_exact_normal")].controller.avoid_spread_deg == 0.0
    assert by[("two_clusters", "random_walk", "avoid_random_turn")].controller.avoid_turn == "random_turn"
    assert by[("two_clusters", "random_walk", "pickup_margin_0_1m")].controller.pickup_margin == 0.1
    assert by[("two_clusters", "rep_att", "noise_bound")].signal.noise_kind == "bound"
    # every choice runs on the default's seeds
    cell = {c.key: c for c in cells}
    assert exp.seed(cell["distribution=uniform|algorithm=rep_att|choice=default"], 2) == \
        exp.seed(cell["distribution=uniform|algorithm=rep_att|choice=noise_bound"], 2)


def test_exp6_choices_is_an_alias_of_sens_choices():
    assert ALIASES == {"exp6_choices": "sens_choices"}
    assert "exp6_choices" not in available() and "sens_choices" in available()
    old, new = load_experiment("exp6_choices"), load_experiment("sens_choices")
    assert old.name == "sens_choices" and [c.key for c in old.cells()] == [c.key for c in new.cells()]


def test_run_exp6_choices_writes_to_the_sens_choices_folder(monkeypatch, capsys):
    import repatt_ros.tools.experiments.runner as runner
    seen = {}

    def fake_run(exp, out, **kw):
        seen.update(name=exp.name, out=str(out))
        return {"runs_done_now": 0, "runs_skipped": 0, "results": str(out), "censored_now": 0,
                "wall_time": 0.0, "repaired_partial_row": False}

    monkeypatch.setattr(runner, "run_experiment", fake_run)
    assert cli.main(["run", "exp6_choices", "--json"]) == 0
    assert seen == {"name": "sens_choices", "out": "reports/sens_choices"}
    assert cli.main(["command", "exp6_choices", "--cell",
                     "distribution=uniform|algorithm=rep_att|choice=adjacent_filter", "--rep", "0"]) == 0
    assert "signal.filter=adjacent" in capsys.readouterr().out
    assert cli.main(["list"]) == 0
    assert "exp6_choices" in capsys.readouterr().out


def _definition(tmp_path, exclude):
    path = tmp_path / "tiny.yaml"
    path.write_text(
        "name: tiny\nrepetitions: 2\nbase_seed: 1\ntime_cap: 10\n"
        "axes:\n  distribution: [uniform, one_cluster]\n"
        "  algorithm: {random_walk: {controller.variant: random_walk},\n"
        "              rep_att: {controller.variant: rep_att}}\n"
        f"exclude: {exclude}\n")
    return path


def test_exclude_drops_the_matching_cells(tmp_path):
    exp = load_experiment(str(_definition(tmp_path, "[{algorithm: random_walk, distribution: [uniform]}]")))
    assert [c.key for c in exp.cells()] == [
        "distribution=uniform|algorithm=rep_att", "distribution=one_cluster|algorithm=random_walk",
        "distribution=one_cluster|algorithm=rep_att"]


@pytest.mark.parametrize("exclude, message", [
    ("[{colour: red}]", "unknown axis 'colour'"),
    ("[{algorithm: [repeller]}]", "unknown levels of 'algorithm': repeller"),
    ("{algorithm: rep_att}", "must be a list"),
    ("[{distribution: [uniform, one_cluster]}]", "leaves no cell"),
])
def test_bad_exclude_is_refused(tmp_path, exclude, message):
    with pytest.raises(ParamError, match=message):
        load_experiment(str(_definition(tmp_path, exclude)))


def test_holm_by_hand():
    # sorted 0.005, 0.01, 0.03, 0.04 (m = 4): 4 x 0.005 = 0.02, 3 x 0.01 = 0.03,
    # 2 x 0.03 = 0.06, 1 x 0.04 = 0.04 -> max(0.06, 0.04) = 0.06 (step-down monotone)
    assert holm([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert holm([0.2, None, 0.01, float("nan")]) == [pytest.approx(0.2), None, pytest.approx(0.02), None]
    assert holm([0.6, 0.9]) == [1.0, 1.0]
    assert holm([]) == []


def _row(algorithm, choice, t90, rep, distribution="uniform"):
    return {"experiment": "x", "cell": f"algorithm={algorithm}|choice={choice}", "algorithm": algorithm,
            "choice": choice, "rep": str(rep), "seed": str(rep), "distribution": distribution,
            "variant": algorithm, "comm": "ideal", "queue": "1", "world_size": "50.0", "robots": "36",
            "targets": "200", "t90": str(t90), "censored": "False", "delivered": "180",
            "total_targets": "200", "sim_time": "100", "wall_time": "0.1", "config_hash": "h", "version": "0"}


def test_choice_table_corrects_for_multiple_comparisons_with_holm(tmp_path):
    """Holm: ``marginal`` is significant alone, not among six tests; ``slower`` is.

    ``marginal`` shifts T90 by 3.2 s against a spread of 3.03 s (10 runs a side): Welch
    t = 3.2 / (3.03 sqrt(2 / 10)) = 2.36, p = 0.03 < 0.05, but six T90 tests make its Holm
    p at least 4 x 0.03 = 0.12; ``slower`` (p ~ 1e-20) stays significant.  ``signal_only``
    has no Random Walk runs (excluded): no row for them.
    """
    from repatt_ros.tools.experiments.reports.cells import write_report
    rows = []
    for rep in range(10):
        for alg in ("random_walk", "rep_att"):
            rows += [_row(alg, "default", 300 + rep, rep), _row(alg, "slower", 600 + rep, rep),
                     _row(alg, "marginal", 303.2 + rep, rep), _row(alg, "same", 300 + (rep * 7) % 10, rep)]
        rows.append(_row("rep_att", "signal_only", 300 + rep, rep))
    text = write_report("x", rows, tmp_path, definition={"reference": "random_walk"})[0].read_text()
    section = text.split("## Effect of each choice")[1]
    assert "Holm p (T90)" in section and "after Holm" in section
    table = [line.split(" | ") for line in section.splitlines() if line.startswith("| marginal")]
    assert len(table) == 2 and all(r[-2] == "yes" and r[-1].rstrip(" |") == "no" for r in table)
    assert all(0.12 <= float(r[7]) <= 0.2 for r in table)           # Holm p of the T90 test
    slower = [line for line in section.splitlines() if line.startswith("| slower")]
    assert all(line.rstrip(" |").endswith("yes | yes") for line in slower)
    assert [line for line in section.splitlines() if line.startswith("| signal_only")] == [
        line for line in section.splitlines() if line.startswith("| signal_only | uniform | rep_att")]
    assert "- `slower`: uniform/random_walk, uniform/rep_att" in section.split("after Holm's correction")[1]
