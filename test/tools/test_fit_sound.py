"""repatt-fit-sound: eq 4 fitted to synthetic logs (CSV and MCAP), noise ratio, YAML, errors."""
import csv
import json
from pathlib import Path
import subprocess
import sys

import numpy as np
import pytest

from repatt_ros.core.params import load_params
from repatt_ros.core.signals import noisy_amplitude, sound_amplitude
from repatt_ros.tools.sound_fit import cli
from repatt_ros.tools.sound_fit import fit as sf
ROOT = Path(__file__).resolve().parents[2]
# the paper's model (config/params.yaml) and a different one
PAPER = {"a0": 140.5193, "alpha": 0.1193, "ae": 48.1824, "noise": 0.06}
OTHER = {"a0": 90.0, "alpha": 0.25, "ae": 20.0, "noise": 0.1}
#: |noise_ratio - sigma| / sigma allowed: the estimate's spread between seeds is about
#: 0.5 % of sigma for 5 runs (0.8 % for 2), its bias about -0.2 % (simulated, 200 seeds)
NOISE_TOL = 0.02


def _run(argv, capsys):
    rc = cli.main([str(a) for a in argv])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def _check_recovered(out, truth, n_se=3.0):
    for key, se_key in (("a0", "a0_se"), ("alpha", "alpha_se"), ("ae", "ae_se")):
        err = abs(out[key] - truth[key])
        assert err <= n_se * out[se_key], (key, out[key], truth[key], out[se_key])
    # the errors are small, so the check above has teeth: under 1 % of each value
    assert out["a0_se"] < 0.01 * truth["a0"]
    assert out["alpha_se"] < 0.01 * truth["alpha"]
    assert out["ae_se"] < 0.01 * truth["ae"]
    assert abs(out["noise_ratio"] - truth["noise"]) <= NOISE_TOL * truth["noise"]


def test_synthesize_is_the_paper_experiment():
    log = sf.synthesize(**PAPER, runs=5, seed=1)
    assert log.n_runs == 5 and log.n_points == 5 * 6001       # 150 s at 40 Hz, both ends
    one = log.run == 0
    assert np.allclose(np.diff(log.time[one]), 0.025)
    assert log.distance[one][0] == 15.0 and log.distance[one][-1] == 0.0
    assert np.allclose(np.diff(log.distance[one]), -0.1 * 0.025)
    # no noise: exactly eq 4 of signals.py
    clean = sf.synthesize(**{**PAPER, "noise": 0.0}, runs=1, seed=1)
    for i in (0, 1234, 6000):
        d = clean.distance[i]
        assert clean.intensity[i] == sound_amplitude(d, 140.5193, 0.1193, 48.1824)
    assert clean.intensity[-1] == pytest.approx(140.5193 + 48.1824)
    # with noise: eq 5 with the generator's standard normal draws
    z = np.random.default_rng(1).standard_normal(6001)
    pure = sound_amplitude(log.distance[7], 140.5193, 0.1193, 48.1824)
    assert log.intensity[7] == pytest.approx(noisy_amplitude(pure, z[7], 0.06), rel=1e-12)


def test_noise_ratio_of_a_clean_log_is_near_zero_and_scales_with_sigma():
    clean = sf.synthesize(**{**PAPER, "noise": 0.0}, runs=1, seed=0)
    res = sf.noise_ratio(clean)
    assert len(res.segments) == 15                         # 0-1 m ... 14-15 m; 15.0 alone is skipped
    assert all(s.n == 400 for s in res.segments)
    assert res.ratio < 5e-4                                # a line per metre takes out the curve
    noisy = sf.synthesize(**{**PAPER, "noise": 0.2}, runs=2, seed=0)
    assert sf.noise_ratio(noisy).ratio == pytest.approx(0.2, rel=0.03)


@pytest.mark.parametrize("truth, seed", [(PAPER, 7), (OTHER, 11)])
def test_cli_recovers_synthesized_parameters(truth, seed, tmp_path, capsys):
    data = tmp_path / "log.csv"
    args = ["--synthesize", data, "--runs", 5, "--seed", seed]
    if truth is not PAPER:          # the paper's values are the defaults
        args += ["--a0", truth["a0"], "--alpha", truth["alpha"], "--ae", truth["ae"],
                 "--noise", truth["noise"]]
    rc, out, err = _run(args, capsys)
    assert rc == 0 and err == "" and "30005 samples" in out
    with open(data) as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["run", "time", "distance", "intensity"] and len(rows) == 30006

    png, yml = tmp_path / "fit.png", tmp_path / "sound.yaml"
    rc, out, err = _run([data, "--json", "--plot", png, "--out", yml], capsys)
    assert rc == 0 and err == ""
    res = json.loads(out)
    assert {"a0", "alpha", "ae", "a0_se", "alpha_se", "ae_se", "noise_ratio", "n_points",
            "n_runs", "segments"} <= set(res)
    assert res["n_points"] == 30005 and res["n_runs"] == 5 and res["segments"] == 75
    assert res["written"] == [str(yml), str(png)]                # what it wrote, named
    _check_recovered(res, truth)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20000

    # the YAML is a partial params file: the values arrive, the rest keeps its defaults
    text = yml.read_text()
    assert text.startswith("# ") and "command: repatt-fit-sound" in text and str(data) in text
    assert "date: " in text and "standard errors (robust): a0 " in text
    params = load_params(yml)
    assert params.get("signal.a0") == res["a0"]
    assert params.get("signal.alpha") == res["alpha"]
    assert params.get("signal.ambient") == res["ae"]
    assert params.get("signal.noise_std") == res["noise_ratio"]
    assert params.get("signal.c_max") == load_params().get("signal.c_max")
    from sim_world.cli import build_parser, params_from_args   # what repatt-sim --config does
    core = params_from_args(build_parser().parse_args(["--config", str(yml), "--comm",
                                                       "noisy_sound"])).core()
    assert (core.a0, core.alpha, core.ambient, core.noise_std, core.noisy) == (
        res["a0"], res["alpha"], res["ae"], res["noise_ratio"], True)


def test_text_summary_and_error_modes(tmp_path, capsys):
    data = tmp_path / "log.csv"
    sf.write_csv(sf.synthesize(**PAPER, runs=2, seed=3), data)
    rc, out, _ = _run([data], capsys)
    assert rc == 0 and out.startswith("A0    = 1") and "alpha = 0.11" in out and "noise ratio" in out
    assert "wrote" not in out
    yml = tmp_path / "sound.yaml"
    rc, out, _ = _run([data, "--out", yml], capsys)
    assert rc == 0 and out.endswith(f"\nwrote {yml} (the fitted model, a partial params file)\n")
    rc, out, _ = _run([data, "--json", "--errors", "ols"], capsys)
    ols = json.loads(out)
    robust = sf.summary(sf.fit(sf.load_csv(data)), sf.noise_ratio(sf.load_csv(data)))
    assert ols["errors"] == "ols" and ols["a0"] == robust["a0"]        # same fit, other errors
    assert ols["a0_se"] != robust["a0_se"] and ols["a0_se"] / robust["a0_se"] == pytest.approx(1, abs=0.3)


def test_run_column_equals_one_file_per_run(tmp_path):
    log = sf.synthesize(**OTHER, runs=3, seed=5)
    whole = tmp_path / "all.csv"
    sf.write_csv(log, whole)
    parts = []
    for r in range(3):
        m = log.run == r
        part = sf.SoundLog(np.zeros(m.sum(), dtype=np.int64), log.time[m], log.distance[m],
                           log.intensity[m], ["1"])
        # rows in reverse time order and without a run column: sorted by time on loading
        p = tmp_path / f"run{r}.csv"
        with open(p, "w") as f:
            f.write("time,distance,intensity,extra\n")
            for t, d, a in zip(part.time[::-1], part.distance[::-1], part.intensity[::-1]):
                f.write(f"{float(t)!r},{float(d)!r},{float(a)!r},x\n")
        parts.append(sf.load_csv(p))
    a, b = sf.load_csv(whole), sf.combine(parts)
    assert b.n_runs == 3 and b.run_names[0].endswith("run0.csv:1")
    fa, fb = sf.fit(a), sf.fit(b)
    assert (fa.a0, fa.alpha, fa.ae) == pytest.approx((fb.a0, fb.alpha, fb.ae), rel=1e-12)
    assert sf.noise_ratio(a).ratio == pytest.approx(sf.noise_ratio(b).ratio, rel=1e-12)


GOOD_HEADER = "run,time,distance,intensity\n"


def _rows(n, start=5.0):
    return "".join(f"1,{0.025 * k},{start - 0.0025 * k},{100 + k % 3}\n" for k in range(n))


@pytest.mark.parametrize("name, text, message", [
    ("empty", "", "empty file"),
    ("blank", "\n\n", "empty file"),
    ("header_only", GOOD_HEADER, "no data rows"),
    ("too_few", GOOD_HEADER + _rows(3), "too few points (3; at least 4"),
    ("no_segment", GOOD_HEADER + _rows(6), "too few points for the noise"),
    ("nan", GOOD_HEADER + _rows(20) + "1,9.0,1.0,nan\n", "line 22: intensity is nan"),
    ("inf", GOOD_HEADER + "1,0.0,inf,3.0\n" + _rows(20), "line 2: distance is inf"),
    ("text", GOOD_HEADER + _rows(20) + "1,9.0,abc,3.0\n", "distance 'abc' is not a number"),
    ("short_row", GOOD_HEADER + _rows(20) + "1,9.0\n", "line 22: 2 fields, the header has 4"),
    ("missing", "run,time,intensity\n1,0,3\n", "missing column(s) distance"),
    ("misnamed", "run,t,d,i\n1,0,3,4\n", "missing column(s) time, distance, intensity"),
    ("order", GOOD_HEADER + _rows(20) + "1,0.6,4.99,100\n",
     "run 1: distance increases from 4.9525 m to 4.99 m at time 0.6 s"),
    ("flat", GOOD_HEADER + "".join(f"1,{k},2.0,{100 + k % 2}\n" for k in range(30)),
     "too few distinct distances"),
])
def test_bad_input_is_one_line_exit_2(name, text, message, tmp_path, capsys):
    path = tmp_path / f"{name}.csv"
    path.write_text(text)
    rc, out, err = _run([path, "--out", tmp_path / "x.yaml"], capsys)
    assert rc == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("repatt-fit-sound: error: ")
    assert message in err, err
    assert not (tmp_path / "x.yaml").exists()


def test_order_is_non_increasing_distance_in_time_with_tolerance(tmp_path, capsys):
    # each run must approach; a new run may start far again (the 5-run logs above do)
    log = sf.synthesize(**PAPER, runs=1, seed=2, start_distance=3.0)
    log.distance = log.distance + np.where(np.arange(log.n_points) % 2 == 1, 0.004, 0.0)  # jitter
    jitter = tmp_path / "jitter.csv"
    sf.write_csv(log, jitter)
    rc, _, err = _run([jitter], capsys)
    assert rc == 2 and "distance increases from 3 m to 3.0015 m at time 0.025 s" in err
    rc, out, _ = _run([jitter, "--order-tolerance", 0.002, "--json"], capsys)
    assert rc == 0 and json.loads(out)["n_points"] == 1201
    assert _run([jitter, "--order-tolerance", -1], capsys)[0] == 2
    # rows out of time order are put in time order first, not refused
    rows = jitter.read_text().splitlines()
    shuffled = tmp_path / "shuffled.csv"
    shuffled.write_text("\n".join([rows[0]] + rows[:0:-1]) + "\n")
    rc, out2, _ = _run([shuffled, "--order-tolerance", 0.002, "--json"], capsys)
    assert rc == 0 and json.loads(out2) == json.loads(out)


def test_other_usage_errors(tmp_path, capsys):
    rc, _, err = _run([], capsys)
    assert rc == 2 and "no input files" in err
    rc, _, err = _run([tmp_path / "missing.csv"], capsys)
    assert rc == 2 and "cannot read" in err and err.count("\n") == 1
    rc, _, err = _run(["--synthesize", tmp_path / "s.csv", "--runs", 0], capsys)
    assert rc == 2 and "at least 1 run" in err
    rc, _, err = _run(["--synthesize", tmp_path / "s.csv", tmp_path / "in.csv"], capsys)
    assert rc == 2 and "no input files with it" in err
    with pytest.raises(SystemExit) as exc:
        cli.main(["--errors", "bayes"])
    assert exc.value.code == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_console_script_prints_no_traceback(tmp_path):
    path = tmp_path / "nan.csv"
    path.write_text(GOOD_HEADER + "1,0.0,nan,3.0\n")
    proc = subprocess.run([sys.executable, "-m", "repatt_ros.tools.sound_fit.cli", str(path)],
                          capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr == f"repatt-fit-sound: error: {path} line 2: distance is nan " \
                          "(values must be finite numbers)\n"
