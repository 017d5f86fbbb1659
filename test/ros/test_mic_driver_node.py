"""mic_driver_node by real publish / subscribe: file replay, device capture, parameters."""
import math
import os
import subprocess
import sys
import threading
import time
import types

import numpy as np
import pytest

from helpers import (BANDS, N, nyquist_square, RATE, S2, tone, TWO_TONE_EXPECTED,  # noqa: F401
                     wait_until, WallTicks)
from repatt_ros.core import mic_analysis as ma

# --- mic_driver_node by real publish / subscribe -----------------------------------------

try:   # the analysis and CLI tests above run without ROS
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from std_msgs.msg import Float32

    from repatt_ros.ros import mic_driver_node as mdn
    from repatt_ros.core.params import ParamError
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
                self.wait(lambda p=pubs[topic]: p.get_subscription_count() > 0)

    def _recorder(self, topic):
        def record(msg):
            self.got[topic].append(msg.data)
            if topic == "mic/intensity":
                self.times.append(time.monotonic())
        return record

    def wait(self, cond, timeout=120.0):
        return wait_until(cond, timeout)

    def _spin(self):
        # spin_once until told to stop: Executor.shutdown() from another thread while spin()
        # runs races with it (a guard condition destroyed under the waiting thread)
        while not self.stop.is_set():
            self.ex.spin_once(timeout_sec=0.05)

    def close(self):
        self.stop.set()
        self.thread.join(120.0)   # before the shutdown: a loaded machine is slow
        self.ex.shutdown()
        self.node.destroy_node()
        self.peer.destroy_node()


def f32(values):
    return [float(np.float32(v)) for v in values]


def test_node_replays_a_file_in_real_time_with_the_expected_readings(ros, two_tone_wav):
    h = Harness({"source": "file", "file": str(two_tone_wav), "rate": 1.0, "gain": 2.0})
    try:
        h.wait(lambda: h.node.done.done() and all(len(v) == 30 for v in h.got.values()))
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
        assert 0.6 < span                        # paced (a loaded machine only makes it slower)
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
        h.wait(lambda: len(h.got["mic/intensity"]) >= 24)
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
        with pytest.raises(ParamError) as info:
            mdn.MicDriverNode(parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()])
        assert str(info.value).startswith(message)


def test_node_replays_on_the_node_clock_with_use_sim_time(ros, two_tone_wav):
    """No /clock, no readings; the sim clock advanced by 10 periods gives 10 readings more."""
    from rosgraph_msgs.msg import Clock
    h = Harness({"source": "file", "file": str(two_tone_wav), "use_sim_time": True})
    try:
        clock = h.peer.create_publisher(Clock, "/clock", 10)
        h.wait(lambda: clock.get_subscription_count() > 0)
        ticks = WallTicks(h.peer, 0.025)                 # spun by the node's executor
        ticks.wait(12)                                   # 12 real-time periods served: nothing
        assert h.got["mic/intensity"] == []
        for k in range(41):                              # 1.000 .. 1.250 s sim in 6.25 ms steps
            msg = Clock()
            msg.clock.sec, msg.clock.nanosec = 1, k * 6_250_000
            clock.publish(msg)
            h.wait(lambda: h.node.get_clock().now().nanoseconds == 1_000_000_000 + k * 6_250_000)
        h.wait(lambda: len(h.got["mic/intensity"]) >= 10)
        ticks.wait(8)                                    # 8 more periods served: no more readings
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
            FakeStream.GO.wait(300.0)     # the test sets it (or fails) well before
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
        h.wait(lambda: h.node.intensity_pub.get_subscription_count() > 0)
        FakeStream.GO.set()
        h.wait(lambda: all(len(v) == 10 for v in h.got.values()))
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
    proc = subprocess.run([sys.executable, "-m", "repatt_ros.ros.mic_driver_node", "--ros-args",
                           "-p", "device:=no-such-device-xyz"],
                          capture_output=True, text=True, timeout=60, env=dict(os.environ))
    assert proc.returncode == 1
    assert proc.stderr.startswith("mic_driver_node: error: no audio device: ")
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
