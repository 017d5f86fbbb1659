"""Microphone readings: analysis numbers, repatt-mic analyse, and mic_driver_node by real pub/sub.

Test signals are generated here and written as WAV files.  Sample rate 16 kHz and
the default period 1/40 s give 400 samples per period and FFT bins every 40 Hz, so
tones at multiples of 40 Hz sit on bins and their band RMS is exactly A / sqrt(2)
(up to int16 quantisation, < 1e-4 relative here).
"""
import csv
import io
import json
import math
import os
import subprocess
import sys
import threading
import time
import types

import numpy as np
import pytest

from repatt_ros import mic_analysis as ma
from repatt_ros import mic_cli
from repatt_ros.params import load_params
from conftest import wait_until  # noqa: E402

RATE = 16000
N = 400                       # samples per 1/40 s period at 16 kHz
BANDS = "1000:400,3000:400"   # repulsion 800..1200 Hz, attraction 2800..3200 Hz
S2 = math.sqrt(2.0)


def tone(freq, amp, n, rate=RATE):
    return amp * np.sin(2 * np.pi * freq * np.arange(n) / rate)


def nyquist_square(amp, n):
    """+amp, -amp, ...: RMS exactly amp (and exact in int16 for amp = 2**-k)."""
    return amp * np.where(np.arange(n) % 2 == 0, 1.0, -1.0)


def two_tone_signal():
    """30 periods: both tones, then 1000 Hz alone, then 3000 Hz alone (10 periods each)."""
    n = 10 * N
    a = tone(1000, 0.3, n) + tone(3000, 0.1, n)
    return np.concatenate([a, tone(1000, 0.3, n), tone(3000, 0.1, n)])


#: hand-computed (rms, repulsion, attraction) of the three parts of two_tone_signal, gain 1
TWO_TONE_EXPECTED = [(math.sqrt(0.3 ** 2 / 2 + 0.1 ** 2 / 2), 0.3 / S2, 0.1 / S2),
                     (0.3 / S2, 0.3 / S2, 0.0),
                     (0.1 / S2, 0.0, 0.1 / S2)]


@pytest.fixture
def two_tone_wav(tmp_path):
    path = tmp_path / "two_tones.wav"
    ma.write_wav(path, two_tone_signal(), RATE)
    return path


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
    """Gaussian noise of std a: per-period RMS a within 15 % (the RMS of 400 samples has a
    relative spread 1 / sqrt(2 * 400) = 3.5 %, so 15 % is over 4 sigma); 10-period means
    within 5 %, and their ratios follow the amplitude ratios within 5 %."""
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


# --- mic_driver_node by real publish / subscribe -----------------------------------------

try:   # the analysis and CLI tests above run without ROS
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from std_msgs.msg import Float32

    from repatt_ros import mic_driver_node as mdn
except ImportError:
    rclpy = None

TOPICS = ("mic/intensity_db", "mic/repulsion", "mic/attraction", "mic/intensity")




class Harness:
    """The node under test plus a peer node that records every topic with receipt times.

    With ``wait_for_subscribers: 1`` the node replays once mic/intensity is matched; the
    peer subscribes to that topic last, after the others have matched, so none is missed.
    """

    def __init__(self, overrides):
        self.node = mdn.MicDriverNode(parameter_overrides=[
            Parameter(k, value=v) for k, v in {"wait_for_subscribers": 1, **overrides}.items()])
        self.peer = rclpy.create_node("mic_peer")
        self.got = {t: [] for t in TOPICS}
        self.times = []
        self.ex = SingleThreadedExecutor()
        self.ex.add_node(self.node)
        self.ex.add_node(self.peer)
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()
        pubs = {"mic/intensity_db": self.node.db_pub, "mic/repulsion": self.node.rep_pub,
                "mic/attraction": self.node.att_pub}
        for topic in TOPICS:
            self.peer.create_subscription(Float32, topic, self._recorder(topic), 1000)
            if topic in pubs:
                self.wait(lambda p=pubs[topic]: p.get_subscription_count() > 0, 10.0)

    def _recorder(self, topic):
        def record(msg):
            self.got[topic].append(msg.data)
            if topic == "mic/intensity":
                self.times.append(time.monotonic())
        return record

    def wait(self, cond, timeout=5.0):
        return wait_until(cond, timeout)

    def _spin(self):
        # spin_once until told to stop: Executor.shutdown() from another thread while spin()
        # runs races with it (a guard condition destroyed under the waiting thread)
        while not self.stop.is_set():
            self.ex.spin_once(timeout_sec=0.05)

    def close(self):
        self.stop.set()
        self.thread.join(10.0)
        self.ex.shutdown()
        self.node.destroy_node()
        self.peer.destroy_node()


def f32(values):
    return [float(np.float32(v)) for v in values]


def test_node_replays_a_file_in_real_time_with_the_expected_readings(ros, two_tone_wav):
    h = Harness({"source": "file", "file": str(two_tone_wav), "rate": 1.0, "gain": 2.0})
    try:
        h.wait(lambda: h.node.done.done() and all(len(v) == 30 for v in h.got.values()), 10.0)
        expected = list(ma.iter_readings(ma.read_wav(two_tone_wav)[0],
                                         ma.MicConfig(RATE, 0.025, 2.0, ma.parse_bands(BANDS))))
        assert h.got["mic/intensity"] == f32(r.intensity for r in expected)
        assert h.got["mic/intensity_db"] == f32(r.intensity_db for r in expected)
        assert h.got["mic/repulsion"] == f32(r.bands[0] for r in expected)
        assert h.got["mic/attraction"] == f32(r.bands[1] for r in expected)
        for k, (rms, rep, att) in enumerate(TWO_TONE_EXPECTED):   # and the hand values
            part = slice(10 * k, 10 * k + 10)
            assert h.got["mic/intensity"][part] == pytest.approx([2 * rms] * 10, rel=1e-4)
            assert h.got["mic/repulsion"][part] == pytest.approx([2 * rep] * 10, rel=1e-3, abs=2e-4)
            assert h.got["mic/attraction"][part] == pytest.approx([2 * att] * 10, rel=1e-3, abs=2e-4)
        span = h.times[-1] - h.times[0]          # 29 periods of 25 ms = 0.725 s in real time
        assert 0.6 < span < 2.0
        assert h.node.published == 30 and h.node.done.result() == 30
    finally:
        h.close()


def test_node_as_fast_as_possible_loops_counts_clipping_and_silence(ros, tmp_path):
    """No bands: only mic/intensity(_db).  4 periods at 0.5, 2 clipped, 2 silent, looped."""
    x = np.concatenate([nyquist_square(0.5, 4 * N), nyquist_square(1.0, 2 * N), np.zeros(2 * N)])
    ma.write_wav(tmp_path / "mixed.wav", x, RATE)
    h = Harness({"source": "file", "file": str(tmp_path / "mixed.wav"), "rate": 0.0, "loop": True,
                 "repulsion_hz": 0.0, "attraction_hz": 0.0})
    try:
        h.wait(lambda: len(h.got["mic/intensity"]) >= 24, 10.0)
        full = math.sqrt(((32767 / 32768) ** 2 + 1.0) / 2)    # +1 -> 32767, -1 -> -32768
        one_pass = [0.5] * 4 + [full] * 2 + [0.0] * 2
        assert h.got["mic/intensity"][:24] == f32(one_pass * 3)
        assert h.got["mic/intensity_db"][:3] == f32([20 * math.log10(0.5)] * 3)
        assert h.got["mic/intensity_db"][6] == ma.DB_FLOOR
        assert h.got["mic/repulsion"] == [] and h.got["mic/attraction"] == []
        assert h.node.loops >= 2 and not h.node.done.done()
        n = h.node.published   # executor thread may be mid-period: counts consistent to +-1 pass
        assert abs(h.node.clipped_periods - 2 * n / 8) <= 2 and abs(h.node.silent_periods - 2 * n / 8) <= 2
    finally:
        h.close()


def test_node_refuses_bad_parameters_naming_them(ros, two_tone_wav, tmp_path):
    h = Harness({"source": "file", "file": str(two_tone_wav), "rate": 0.0, "loop": True})
    try:
        for name, value, reason in [
                ("gain", -1.0, "gain: -1.0 is out of range"),
                ("gain", "loud", "gain: 'loud' is not a number"),
                ("repulsion_width_hz", 0.0, "repulsion_hz, repulsion_width_hz: band repulsion"),
                ("attraction_hz", 7900.0, "above the Nyquist frequency 8000 Hz"),
                ("attraction_hz", 0.0, "set both bands or neither"),
                ("source", "device", "source: fixed at start-up"),
                ("rate", -2.0, "rate: fixed at start-up")]:
            res = h.node.set_parameters([Parameter(name, value=value)])[0]
            assert not res.successful and reason in res.reason, (name, res.reason)
        res = h.node.set_parameters([Parameter("gain", value=3)])[0]   # an int is fine
        assert res.successful and h.node.analyser.cfg.gain == 3.0
        n = h.node.published
        h.wait(lambda: h.node.published > n + 2)
        r = h.node.last
        assert r.intensity == pytest.approx(3 * TWO_TONE_EXPECTED[r.index // 10][0], rel=1e-4)
    finally:
        h.close()
    (tmp_path / "text.wav").write_text("hello\n")
    for overrides, message in [
            ({"source": "file", "file": str(tmp_path / "no.wav")},
             f"file: {tmp_path / 'no.wav'}: no such file"),
            ({"source": "file", "file": str(tmp_path / "text.wav")},
             f"file: {tmp_path / 'text.wav'}: not a readable WAV file"),
            ({"source": "file", "file": str(two_tone_wav), "attraction_hz": 7900.0},
             "attraction_hz, attraction_width_hz: band attraction (7900:400 Hz): upper edge 8100 Hz"),
            ({"source": "microphone"}, "source: 'microphone' is not allowed"),
            ({"channels": 0}, "channels: 0 is out of range")]:
        with pytest.raises(mdn.MicParamError) as info:
            mdn.MicDriverNode(parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()])
        assert str(info.value).startswith(message)


def test_node_replays_on_the_node_clock_with_use_sim_time(ros, two_tone_wav):
    """No /clock, no readings; the sim clock advanced by 10 periods gives 10 readings more."""
    from rosgraph_msgs.msg import Clock
    h = Harness({"source": "file", "file": str(two_tone_wav), "use_sim_time": True})
    try:
        clock = h.peer.create_publisher(Clock, "/clock", 10)
        h.wait(lambda: clock.get_subscription_count() > 0, 10.0)
        time.sleep(0.3)                                  # 12 real-time periods: nothing
        assert h.got["mic/intensity"] == []
        for k in range(41):                              # 1.000 .. 1.250 s sim in 6.25 ms steps
            msg = Clock()
            msg.clock.sec, msg.clock.nanosec = 1, k * 6_250_000
            clock.publish(msg)
            time.sleep(0.01)
        h.wait(lambda: len(h.got["mic/intensity"]) >= 10)
        time.sleep(0.2)
        # one on the jump from 0 to 1 s, then one per 25 ms of sim time: 11 (+-1 on timing)
        assert 10 <= len(h.got["mic/intensity"]) <= 12
        assert h.got["mic/intensity"][0] == pytest.approx(TWO_TONE_EXPECTED[0][0], rel=1e-4)
    finally:
        h.close()


class FakeStream:
    """Stands in for sounddevice.InputStream: a thread feeds ``SIGNAL`` in blocks."""

    SIGNAL = None
    GO = threading.Event()    # set by the test once the subscriber has matched

    def __init__(self, device, samplerate, blocksize, channels, dtype, callback):
        assert dtype == "float32"
        self.samplerate, self.blocksize, self.channels = float(samplerate), blocksize, channels
        self.callback, self.thread = callback, None

    def start(self):
        def run():
            FakeStream.GO.wait(10.0)
            x = FakeStream.SIGNAL.astype(np.float32).reshape(-1, self.channels)
            for k, lo in enumerate(range(0, x.shape[0], self.blocksize)):
                status = types.SimpleNamespace(input_overflow=True) if k == 3 else None
                block = x[lo:lo + self.blocksize]
                self.callback(block, block.shape[0], None, status)
        self.thread = threading.Thread(target=run, daemon=True)
        self.thread.start()

    def stop(self):
        if self.thread is not None:
            self.thread.join()

    def close(self):
        pass


def fake_sounddevice(stream_class=FakeStream):
    return types.SimpleNamespace(InputStream=stream_class, PortAudioError=RuntimeError)


def test_node_captures_from_a_device_block_by_block(ros, monkeypatch):
    """Blocks of 256 frames (not a multiple of the 400-sample period), stereo mixed down."""
    monkeypatch.setitem(sys.modules, "sounddevice", fake_sounddevice())
    sig = np.concatenate([nyquist_square(0.25, 5 * N), tone(1000, 0.3, 5 * N), np.zeros(100)])
    FakeStream.SIGNAL = np.stack([sig, sig], axis=1)
    FakeStream.GO.clear()
    h = Harness({"source": "device", "device": "fake", "sample_rate": RATE, "block_size": 256,
                 "channels": 2, "gain": 4.0})
    try:
        h.wait(lambda: h.node.intensity_pub.get_subscription_count() > 0, 10.0)
        FakeStream.GO.set()
        h.wait(lambda: all(len(v) == 10 for v in h.got.values()), 10.0)
        assert h.got["mic/intensity"] == f32([4 * 0.25] * 5 + [4 * 0.3 / S2] * 5)
        assert h.got["mic/repulsion"] == pytest.approx([0.0] * 5 + [4 * 0.3 / S2] * 5, abs=1e-6)
        assert h.got["mic/attraction"] == pytest.approx([0.0] * 10, abs=1e-6)
        assert h.node.overflows == 1 and h.node.published == 10
        assert h.node.analyser.cfg.sample_rate == RATE
    finally:
        h.close()


def test_no_portaudio_or_no_device_is_one_clear_error(ros, monkeypatch):
    class Missing:   # import of sounddevice raises OSError as without libportaudio
        def find_spec(self, name, path=None, target=None):
            if name == "sounddevice":
                raise OSError("PortAudio library not found")
    monkeypatch.delitem(sys.modules, "sounddevice", raising=False)
    monkeypatch.setattr(sys, "meta_path", [Missing()] + sys.meta_path)
    with pytest.raises(mdn.DeviceError) as info:
        mdn.MicDriverNode()
    assert str(info.value) == ("no audio device: PortAudio library not found (install PortAudio, "
                               "e.g. apt install libportaudio2, or use source: file)")
    monkeypatch.setattr(sys, "meta_path", sys.meta_path[1:])

    def no_such(**kwargs):
        raise ValueError(f"No input device matching {kwargs['device']!r}")
    monkeypatch.setitem(sys.modules, "sounddevice", fake_sounddevice(no_such))
    with pytest.raises(mdn.DeviceError) as info:
        mdn.MicDriverNode(parameter_overrides=[Parameter("device", value="usb mic")])
    assert str(info.value) == ("no audio device: cannot open 'usb mic' (48000 Hz, 1 channel(s)): "
                               "No input device matching 'usb mic' (or use source: file)")


def test_main_without_a_device_prints_one_line_and_exits_non_zero():
    """The real thing, in a process: here PortAudio is missing; elsewhere the device is."""
    proc = subprocess.run([sys.executable, "-m", "repatt_ros.mic_driver_node", "--ros-args",
                           "-p", "device:=no-such-device-xyz"],
                          capture_output=True, text=True, timeout=60, env=dict(os.environ))
    assert proc.returncode == 1
    assert proc.stderr.startswith("mic_driver_node: error: no audio device: ")
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
