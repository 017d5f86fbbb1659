"""The experiment runner: seeds, resumption after a kill, partial rows, the Dask path."""
import csv
import os
from pathlib import Path
import signal
import socket
import subprocess
import sys

import pytest

from helpers import wait_until

from repatt_ros.core.params import ParamError
from repatt_ros.tools.experiments import cli as experiments_cli
from repatt_ros.tools.experiments.definitions import available, load_experiment, run_seed
from repatt_ros.tools.experiments.platforms import run_engine
from repatt_ros.tools.experiments.runner import (columns_for, DASK_CONNECT_TIMEOUT, KILL_AFTER_ROWS_ENV,
                                                 ResultsTable, run_experiment)

TINY = Path(__file__).parent / "data" / "tiny_experiment.yaml"


def read(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def key(row):
    return {k: v for k, v in row.items() if k not in ("wall_time", "real_time_factor")}


def test_definitions_of_the_paper_experiments_validate():
    names = available()
    for n in ("exp1_idealised", "exp2_noise_queue", "exp3_realistic_sound", "exp4_large_world"):
        assert n in names
    e1 = load_experiment("exp1_idealised")
    assert len(e1.cells()) == 30 and e1.repetitions == 30
    e2 = load_experiment("exp2_noise_queue")
    queues = sorted(e2.params(c).signal.queue for c in e2.cells())
    assert {1, 5, 10, 20, 40, 60, 80} <= set(queues)
    e4 = load_experiment("exp4_large_world")
    assert {e4.params(c).world.size for c in e4.cells()} == {100.0}


def test_bad_definition_is_refused(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(TINY.read_text().replace("signal.queue: 5", "signal.queue: 0"))
    with pytest.raises(ParamError, match="signal.queue: 0 is out of range"):
        load_experiment(str(bad))
    with pytest.raises(ParamError, match="unknown experiment"):
        load_experiment("exp_nope")


def test_seeds_are_a_function_of_base_cell_rep():
    assert run_seed(77, "a=b", 0) == run_seed(77, "a=b", 0)
    assert len({run_seed(77, "a=b", r) for r in range(50)}) == 50
    assert run_seed(77, "a=b", 0) != run_seed(78, "a=b", 0) != run_seed(77, "a=c", 0)


def test_run_resume_and_identical_rows(tmp_path):
    exp = load_experiment(str(TINY))
    s1 = run_experiment(exp, tmp_path / "a", workers=2, progress=False)
    assert s1["runs_done_now"] == 12 and s1["runs_skipped"] == 0
    rows = read(tmp_path / "a" / "results.csv")
    assert len(rows) == 12 and len({(r["cell"], r["rep"]) for r in rows}) == 12
    s2 = run_experiment(exp, tmp_path / "a", workers=2, progress=False)
    assert s2["runs_done_now"] == 0 and s2["runs_skipped"] == 12
    # a row recomputed alone equals the sweep's
    r = next(r for r in rows if r["algorithm"] == "rep_att" and r["q"] == "q5")
    cell = next(c for c in exp.cells() if c.key == r["cell"])
    again = run_engine(cell.overrides, int(r["seed"]))
    assert again["t90"] == r["t90"] and str(again["delivered"]) == r["delivered"]
    # the same definition elsewhere gives the same rows
    run_experiment(exp, tmp_path / "b", workers=1, progress=False)
    srt = lambda rs: sorted((key(x) for x in rs), key=lambda x: (x["cell"], x["rep"]))  # noqa: E731
    assert srt(read(tmp_path / "b" / "results.csv")) == srt(rows)


def test_partial_last_row_is_cut_and_redone(tmp_path):
    exp = load_experiment(str(TINY))
    run_experiment(exp, tmp_path, reps=1, workers=1, progress=False)
    path = tmp_path / "results.csv"
    text = path.read_text()
    path.write_text(text[:-25])                 # a writer killed in the middle of the last row
    table = ResultsTable(path, columns_for(exp))
    assert table.repaired and len(table.rows) == 3
    s = run_experiment(exp, tmp_path, reps=1, workers=1, progress=False)
    assert s["runs_done_now"] == 1
    rows = read(path)
    assert len(rows) == 4 and len({r["cell"] for r in rows}) == 4


def _marked(marker):
    """Pids of live processes whose environment holds ``REPATT_TEST_MARKER=marker``."""
    psutil = pytest.importorskip("psutil")
    found = []
    for p in psutil.process_iter():
        try:
            if p.status() != psutil.STATUS_ZOMBIE and p.environ().get("REPATT_TEST_MARKER") == marker:
                found.append(p.pid)
        except psutil.Error:
            pass
    return found


def test_killed_sweep_resumes_without_duplicates_or_losses(tmp_path):
    out = tmp_path / "killed"
    # the sweep kills itself (SIGKILL) after its 5th row is on disk: no race with its speed
    marker = f"killed-sweep-{os.getpid()}-{tmp_path.name}"
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[2]),
               **{KILL_AFTER_ROWS_ENV: "5", "REPATT_TEST_MARKER": marker})
    cmd = [sys.executable, "-m", "repatt_ros.tools.experiments.cli", "run", str(TINY), "--reps", "6",
           "--workers", "1", "--out", str(out), "--json"]
    # no pipes: the pool's worker could hold them open after its parent is gone
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    try:
        proc.wait(timeout=600)
        # only the sweep's own process was killed: its pool worker must follow it (PDEATHSIG)
        wait_until(lambda: not _marked(marker), 120.0, "the killed sweep's pool worker to exit")
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)      # the pool's worker, if it outlived its parent
        except ProcessLookupError:
            pass
    assert proc.returncode == -signal.SIGKILL
    results = out / "results.csv"
    before = read(results)
    assert len(before) == 5
    exp = load_experiment(str(TINY))
    s = run_experiment(exp, out, reps=6, workers=2, progress=False)
    rows = read(results)
    assert len(rows) == 24 and len({(r["cell"], r["rep"]) for r in rows}) == 24
    assert s["runs_done_now"] == 24 - len(before)


def test_dask_path_gives_the_same_rows(tmp_path):
    distributed = pytest.importorskip("distributed")
    exp = load_experiment(str(TINY))
    run_experiment(exp, tmp_path / "local", reps=1, workers=1, progress=False)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        s = run_experiment(exp, tmp_path / "dask", reps=1, client=client, progress=False)
    assert s["runs_done_now"] == 4
    srt = lambda rs: sorted((key(x) for x in rs), key=lambda x: x["cell"])  # noqa: E731
    assert srt(read(tmp_path / "dask" / "results.csv")) == srt(read(tmp_path / "local" / "results.csv"))


def free_port() -> int:
    """Return a loopback TCP port where nothing listens (bound once, closed)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def client_timeouts(monkeypatch):
    """Record the ``timeout`` of every ``distributed.Client(...)`` of the test (the real one is made)."""
    distributed = pytest.importorskip("distributed")
    real, seen = distributed.Client, []

    def spy(*args, **kwargs):
        seen.append(kwargs.get("timeout"))
        return real(*args, **kwargs)
    monkeypatch.setattr(distributed, "Client", spy)
    return seen


def test_an_unreachable_dask_scheduler_is_one_line_after_a_short_timeout(tmp_path, capsys, client_timeouts):
    address = f"tcp://127.0.0.1:{free_port()}"
    rc = experiments_cli.main(["run", str(TINY), "--reps", "1", "--out", str(tmp_path / "out"),
                               "--dask", address, "--dask-timeout", "0.5"])
    err = capsys.readouterr().err
    assert rc == 2 and client_timeouts == [0.5]
    assert err == (f"repatt-experiments: error: no Dask scheduler answered at {address} within 0.5 s; "
                   "is it running? (--dask-timeout S waits longer)\n")
    assert not (tmp_path / "out" / "run_meta.json").exists()     # no session of a run that never ran


def test_the_default_dask_timeout_is_short(tmp_path, capsys, monkeypatch):
    distributed = pytest.importorskip("distributed")
    seen = []

    def refused(address, timeout=None, **kwargs):     # as distributed's Client does, without the wait
        seen.append(timeout)
        raise OSError(f"Timed out trying to connect to {address} after {timeout} s")
    monkeypatch.setattr(distributed, "Client", refused)
    address = f"tcp://127.0.0.1:{free_port()}"
    rc = experiments_cli.main(["run", str(TINY), "--reps", "1", "--out", str(tmp_path / "out"),
                               "--dask", address])
    assert rc == 2 and seen == [DASK_CONNECT_TIMEOUT] and DASK_CONNECT_TIMEOUT == 5.0   # not 30 s
    assert f"at {address} within 5 s;" in capsys.readouterr().err
    run = experiments_cli.build_parser()._subparsers._group_actions[0].choices["run"]
    assert "(default 5)" in " ".join(run.format_help().split())                      # the help says so


def test_common_seeds_make_inert_choices_identical(tmp_path):
    text = TINY.read_text().replace("compare:", "common_seeds_over: [q]\ncompare:")
    path = tmp_path / "crn.yaml"
    path.write_text(text)
    exp = load_experiment(str(path))
    cells = {c.key: c for c in exp.cells()}
    a = cells["algorithm=random_walk|q=q1"]
    b = cells["algorithm=random_walk|q=q5"]
    assert exp.seed(a, 2) == exp.seed(b, 2) != exp.seed(cells["algorithm=rep_att|q=q1"], 2)
    run_experiment(exp, tmp_path / "out", reps=2, workers=1, progress=False)
    rows = read(tmp_path / "out" / "results.csv")
    rw = {(r["q"], r["rep"]): (r["t90"], r["delivered"]) for r in rows if r["algorithm"] == "random_walk"}
    assert rw[("q1", "0")] == rw[("q5", "0")] and rw[("q1", "1")] == rw[("q5", "1")]


def test_changed_definition_redoes_stale_rows_and_reports_ignore_them(tmp_path):
    from repatt_ros.tools.experiments.runner import current_rows
    exp = load_experiment(str(TINY))
    run_experiment(exp, tmp_path, reps=1, workers=1, progress=False)
    changed = tmp_path / "changed.yaml"
    changed.write_text(TINY.read_text().replace("time_cap: 200", "time_cap: 150"))
    exp2 = load_experiment(str(changed))
    s = run_experiment(exp2, tmp_path, reps=1, workers=1, progress=False)
    assert s["runs_done_now"] == 4                # a new config hash: every run again
    rows, stale = current_rows(exp2, read(tmp_path / "results.csv"))
    assert len(rows) == 4 and stale == 4


def test_session_records_the_commit_its_rows_ran_at_and_the_command(tmp_path, monkeypatch):
    import json
    from repatt_ros.tools.experiments import runner
    states = iter([{"commit": "a" * 40, "tree_clean": "True"}]
                  + [{"commit": "b" * 40, "tree_clean": "False"}] * 9)
    monkeypatch.setattr(runner, "git_state", lambda root=None: next(states))   # HEAD moves during the sweep
    exp = load_experiment(TINY)
    run_experiment(exp, tmp_path, reps=1, workers=1, progress=False, command="repatt-experiments run tiny")
    assert {r["commit"] for r in read(tmp_path / "results.csv")} == {"a" * 40}
    session = json.loads((tmp_path / "run_meta.json").read_text())["sessions"][-1]
    assert (session["commit"], session["tree_clean"]) == ("a" * 40, "True")
    assert session["command"] == "repatt-experiments run tiny"


def _small_exp5(tmp_path):
    """Experiment 5 (one robot, a static source, metric bands, no targets) with one 60 s run per cell."""
    import yaml
    d = yaml.safe_load((Path(experiments_cli.__file__).resolve().parents[3] / "config" / "experiments"
                        / "exp5_source_localisation.yaml").read_text())
    d.update(name="small_exp5", repetitions=1, time_cap=60)
    path = tmp_path / "small_exp5.yaml"
    path.write_text(yaml.safe_dump(d))
    return path


def test_a_band_experiment_s_sweep_speaks_of_bands_not_censoring(tmp_path, capsys):
    # issue 33: experiment 5 has no targets, so every run is "censored"; its sweep's bar and
    # summary line said so ("2 censored") instead of what it measures, the time per band
    code = experiments_cli.main(["run", str(_small_exp5(tmp_path)), "--out", str(tmp_path / "out"),
                                 "--workers", "1"])
    cap = capsys.readouterr()
    assert code == 0, cap.err
    line = cap.out.strip().splitlines()[-1]
    assert line.startswith("small_exp5: 2 runs done now, 0 already in ")
    assert "mean time per distance band < 0.5 m " in line and "> 2 m " in line and "censored" not in line
    bar = cap.err.replace("\r", "\n")
    assert "2/2" in bar and "mean time per distance band < 0.5 m 0." in bar and "censored" not in bar
    s = run_experiment(load_experiment(str(_small_exp5(tmp_path))), tmp_path / "out", progress=False)
    assert s["runs_done_now"] == 0 and s["band_fractions_now"] is None


def test_a_band_experiment_s_summary_holds_the_mean_band_fractions(tmp_path):
    s = run_experiment(load_experiment(str(_small_exp5(tmp_path))), tmp_path / "out", workers=1,
                       progress=False)
    rows = read(tmp_path / "out" / "results.csv")
    bands = ["time_lt_0.5", "time_0.5_1", "time_1_2", "time_gt_2"]
    assert list(s["band_fractions_now"]) == bands
    for c in bands:
        assert s["band_fractions_now"][c] == pytest.approx(sum(float(r[c]) for r in rows) / len(rows))
    assert s["outcome"].startswith("mean time per distance band < 0.5 m ")
