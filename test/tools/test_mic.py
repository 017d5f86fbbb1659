"""Microphone readings: analysis numbers and repatt-mic analyse (mic_driver_node: test/ros).

Test signals are generated here and written as WAV files.  Sample rate 16 kHz and
the default period 1/40 s give 400 samples per period and FFT bins every 40 Hz, so
tones at multiples of 40 Hz sit on bins and their band RMS is exactly A / sqrt(2)
(up to int16 quantisation, < 1e-4 relative here).
"""
import csv
import io
import json
import math

import numpy as np
import pytest

from helpers import BANDS, N, nyquist_square, RATE, S2, tone, TWO_TONE_EXPECTED, two_tone_signal  # noqa: F401
from repatt_ros.core import mic_analysis as ma
from repatt_ros.core.params import load_params
from repatt_ros.tools import mic_cli


# --- analysis ---------------------------------------------------------------------------

def test_default_period_is_the_controllers_control_period():
    assert ma.default_period() == pytest.approx(1.0 / load_params().get("robot.control_rate"))
    assert ma.default_period() == pytest.approx(0.025)


def test_square_steps_give_exact_rms_gain_and_db(tmp_path):
    amps = [0.125, 0.25, 0.5]    # 4096, 8192, 16384 in int16: exact
    path = tmp_path / "steps.wav"
    ma.write_wav(path, np.concatenate([nyquist_square(a, 4 * N) for a in amps]), RATE)
    cfg, samples, readings = ma.analyse_file(path, gain=2.0)
    assert samples.shape == (12 * N, 1) and cfg.sample_rate == RATE and cfg.period == 0.025
    assert len(readings) == 12
    for r in readings:
        a = amps[r.index // 4]
        assert r.rms == pytest.approx(a, abs=1e-12)
        assert r.intensity == pytest.approx(2.0 * a, abs=1e-12)
        assert r.intensity_db == pytest.approx(20 * math.log10(a), abs=1e-9)   # -18.06, -12.04, -6.02
        assert (r.t_start, r.t_end) == pytest.approx((r.index * 0.025, (r.index + 1) * 0.025))
        assert not r.clipped and not r.silent


def test_white_noise_readings_are_proportional_to_the_amplitude_steps(tmp_path, rng):
    """Gaussian noise of std a: per-period RMS a within 15 %, 10-period means within 5 %.

    The RMS of 400 samples has a relative spread 1 / sqrt(2 * 400) = 3.5 %, so 15 % is over
    4 sigma; the means' ratios follow the amplitude ratios within 5 %.
    """
    amps = np.array([0.02, 0.05, 0.1, 0.2])
    noise = rng.standard_normal(40 * N)
    signal = noise * np.repeat(amps, 10 * N)
    assert np.abs(signal).max() < 0.999                      # no clipping in this draw
    path = tmp_path / "noise.wav"
    ma.write_wav(path, signal, RATE)
    _, _, readings = ma.analyse_file(path, gain=10.0)
    got = np.array([r.intensity for r in readings]).reshape(4, 10)
    expected = 10.0 * amps[:, None]
    assert np.all(np.abs(got / expected - 1) < 0.15)
    means = got.mean(axis=1)
    assert means == pytest.approx(10.0 * amps, rel=0.05)
    assert means / means[0] == pytest.approx(amps / amps[0], rel=0.05)   # 1, 2.5, 5, 10
    assert not any(r.clipped or r.silent for r in readings)


def test_two_tones_separate_into_their_bands(two_tone_wav):
    cfg, _, readings = ma.analyse_file(two_tone_wav, bands=ma.parse_bands(BANDS))
    assert [b.name for b in cfg.bands] == ["repulsion", "attraction"]
    assert len(readings) == 30
    for r in readings:
        rms, rep, att = TWO_TONE_EXPECTED[r.index // 10]
        assert r.rms == pytest.approx(rms, rel=1e-4)
        assert r.bands[0] == pytest.approx(rep, rel=1e-3, abs=1e-4)   # 0.2121 or ~0
        assert r.bands[1] == pytest.approx(att, rel=1e-3, abs=1e-4)   # 0.0707 or ~0


def test_band_rms_is_parseval_consistent(rng):
    for n in (400, 401):
        x = rng.standard_normal(n)
        everything = ma.Band("all", RATE / 4, RATE / 2)          # 0 .. Nyquist
        assert ma.band_rms(x, RATE, [everything])[0] == pytest.approx(math.sqrt(np.mean(x ** 2)),
                                                                      rel=1e-12)
    # a tone between two bins (1020 Hz = 25.5 cycles per period) leaks, but < 3 % of its RMS
    cfg = ma.MicConfig(RATE, 0.025, bands=(ma.Band("r", 1000, 400),))
    r = ma.analyse_period(tone(1020, 1.0, N), cfg)
    assert r.rms == pytest.approx(1 / S2, rel=1e-9) and 0.97 < r.bands[0] / r.rms < 1.0


def test_stereo_mix_down_clipping_and_silence(tmp_path):
    sq = nyquist_square(0.5, N)
    quiet = np.zeros(N)
    clipped_left = quiet.copy()
    clipped_left[:10] = 1.0                                  # 10 of 400 frames at full scale
    left = np.concatenate([sq, sq, clipped_left])
    right = np.concatenate([sq, -sq, quiet])
    path = tmp_path / "stereo.wav"
    ma.write_wav(path, np.stack([left, right], axis=1), RATE)
    _, samples, (same, opposite, clip) = ma.analyse_file(path)
    assert samples.shape == (3 * N, 2)
    assert same.rms == pytest.approx(0.5, abs=1e-12) and not same.silent
    assert opposite.rms == 0.0 and opposite.silent and opposite.intensity_db == ma.DB_FLOOR
    assert clip.clip_fraction == pytest.approx(10 / N) and clip.clipped
    # mono of the clipped period: 10 samples of 32767/32768 / 2, the rest 0
    assert clip.rms == pytest.approx(math.sqrt(10 / N) * 0.5 * 32767 / 32768, rel=1e-9)
    assert not same.clipped and not opposite.clipped


def test_sample_formats_read_in_full_scale_units(tmp_path):
    from scipy.io import wavfile
    x = nyquist_square(0.25, 2 * N)
    for dtype in ("int16", "int32", "float32"):
        ma.write_wav(tmp_path / f"{dtype}.wav", x, RATE, dtype=dtype)
        samples, rate = ma.read_wav(tmp_path / f"{dtype}.wav")
        assert rate == RATE and samples.shape == (2 * N, 1)
        assert np.allclose(samples[:, 0], x, atol=1e-9)
    wavfile.write(tmp_path / "u8.wav", RATE, (128 + np.rint(64 * x / 0.25)).astype(np.uint8))
    assert ma.analyse_file(tmp_path / "u8.wav")[2][0].rms == pytest.approx(0.5)  # 64 / 128


def test_periods_of_a_non_integer_length_and_streaming_equal_the_whole(rng):
    """44.1 kHz: 1102.5 samples per period, so periods of 1103 and 1102 samples alternate."""
    cfg = ma.MicConfig(44100, 0.025, gain=3.0, bands=ma.parse_bands(BANDS))
    assert [cfg.bound(k) for k in range(5)] == [0, 1103, 2205, 3308, 4410]
    assert cfg.count_periods(44100) == 40 and cfg.count_periods(44100 + 1102) == 40
    x = rng.standard_normal((44100 + 700, 2)) * 0.1
    whole = list(ma.iter_readings(x, cfg))
    assert len(whole) == 40 and whole[-1].t_end == pytest.approx(1.0)
    stream, pos, analyser = [], 0, ma.MicAnalyser(cfg)
    while pos < x.shape[0]:
        step = int(rng.integers(1, 3000))
        stream += analyser.feed(x[pos:pos + step])
        pos += step
    assert stream == whole


def test_bad_wav_and_band_input_is_one_line(tmp_path):
    (tmp_path / "text.wav").write_text("not audio at all\n")
    (tmp_path / "empty.wav").write_bytes(b"")
    for path, words in [(tmp_path / "missing.wav", "no such file"),
                        (tmp_path / "text.wav", "not a readable WAV file"),
                        (tmp_path / "empty.wav", "not a readable WAV file")]:
        with pytest.raises(ma.WavError, match=words) as info:
            ma.read_wav(path)
        assert "\n" not in str(info.value) and str(path) in str(info.value)
    for spec, words in [("1000:400", "expected 2 bands"), ("1000:x,3000:400", "CENTRE:WIDTH"),
                        ("1000:0,3000:400", "width must be > 0"),
                        ("100:400,3000:400", "below 0 Hz"), ("1000:400,1300:400", "overlap")]:
        with pytest.raises(ma.BandError, match=words):
            ma.parse_bands(spec)


# --- repatt-mic analyse -------------------------------------------------------------------

def run_cli(argv, capsys):
    try:
        rc = mic_cli.main(argv)
    except SystemExit as exc:    # argparse errors
        rc = exc.code
    out, err = capsys.readouterr()
    return rc, out, err


def test_cli_csv_prints_the_per_period_numbers(two_tone_wav, capsys):
    rc, out, err = run_cli(["analyse", str(two_tone_wav), "--bands", BANDS, "--gain", "2",
                            "--csv"], capsys)
    assert rc == 0 and err == ""
    rows = list(csv.DictReader(io.StringIO(out)))
    assert list(rows[0]) == ["index", "t_start", "t_end", "rms", "intensity", "intensity_db",
                             "repulsion", "attraction", "clip_fraction", "clipped", "silent"]
    assert len(rows) == 30
    for row in rows:
        k = int(row["index"])
        rms, rep, att = TWO_TONE_EXPECTED[k // 10]
        assert float(row["t_end"]) == pytest.approx((k + 1) * 0.025)
        assert float(row["intensity"]) == pytest.approx(2 * rms, rel=1e-4)
        assert float(row["intensity_db"]) == pytest.approx(20 * math.log10(rms), abs=1e-3)
        assert float(row["repulsion"]) == pytest.approx(2 * rep, rel=1e-3, abs=2e-4)
        assert float(row["attraction"]) == pytest.approx(2 * att, rel=1e-3, abs=2e-4)
        assert (row["clipped"], row["silent"]) == ("0", "0")


def test_cli_json_and_period(two_tone_wav, capsys):
    rc, out, _ = run_cli(["analyse", str(two_tone_wav), "--period", "0.05", "--json"], capsys)
    data = json.loads(out)
    assert rc == 0 and data["sample_rate"] == RATE and data["period"] == 0.05
    assert data["channels"] == 1 and data["bands"] == {}
    assert data["summary"]["periods"] == 15 == len(data["readings"])
    assert [r["t_end"] for r in data["readings"][:3]] == pytest.approx([0.05, 0.10, 0.15])
    assert data["readings"][7]["rms"] == pytest.approx(0.3 / S2, rel=1e-4)   # 1000 Hz alone


def test_cli_warns_on_clipping(tmp_path, capsys):
    ma.write_wav(tmp_path / "loud.wav", nyquist_square(1.0, 4 * N), RATE)
    rc, out, err = run_cli(["analyse", str(tmp_path / "loud.wav")], capsys)
    assert rc == 0 and len(out.splitlines()) == 5
    assert err == f"repatt-mic analyse: warning: {tmp_path / 'loud.wav'}: 4 of 4 periods clipped, 0 silent\n"


@pytest.mark.parametrize("args, words", [
    (["{missing}"], "no such file"),
    (["{text}"], "not a readable WAV file"),
    (["{wav}", "--bands", "1000"], "expected 2 bands"),
    (["{wav}", "--bands", "1000:abc,3000:400"], "CENTRE:WIDTH"),
    (["{wav}", "--bands", "1000:400,7900:400"], "above the Nyquist frequency 8000 Hz"),
    (["{wav}", "--bands", "1010:10,3000:400"], "holds no FFT bin"),
    (["{wav}", "--period", "-1"], "must be > 0"),
])
def test_cli_bad_input_is_one_line_and_exit_2(tmp_path, capsys, two_tone_wav, args, words):
    (tmp_path / "text.wav").write_text("hello\n")
    paths = {"missing": tmp_path / "missing.wav", "text": tmp_path / "text.wav", "wav": two_tone_wav}
    rc, out, err = run_cli(["analyse"] + [a.format(**paths) for a in args], capsys)
    assert rc == 2 and out == ""
    assert err.startswith("repatt-mic analyse: error: ") and err.count("\n") == 1 and words in err
