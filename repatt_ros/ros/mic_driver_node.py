"""mic_driver_node: a Turtlebot2's microphone as per-control-period intensities (ROS 2).

Captures audio with ``sounddevice`` (PortAudio; ``source: device``) or replays a
WAV file (``source: file``, for tests and recordings), cuts it into control
periods (``period``, default ``1 / robot.control_rate`` = 1/40 s) and publishes,
per period, with :mod:`repatt_ros.core.mic_analysis` (the code ``repatt-mic analyse`` runs):

================ ================ =======================================================
topic            type             content
================ ================ =======================================================
mic/intensity    std_msgs/Float32 ``gain * RMS`` of the period, linear (RMS in full scale)
mic/intensity_db std_msgs/Float32 ``20 log10(RMS)``, dB re full scale (for people)
mic/repulsion    std_msgs/Float32 ``gain * band RMS``, repulsion band (when bands are set)
mic/attraction   std_msgs/Float32 ``gain * band RMS``, attraction band (when bands are set)
================ ================ =======================================================

Intensities are linear because the sound model (SPEC section 1) adds the ambient
level and sums sources, which holds for amplitudes, not decibels.  Clipped
(any sample at >= 0.999 full scale) and silent (RMS < ``silence_threshold``)
periods are logged as warnings (throttled) and counted (``clipped_periods``,
``silent_periods``; input overflows of the device in ``overflows``).

Input checks (:mod:`repatt_ros.ros.wire.input_checks`): a reading whose intensity or band
intensity is not finite (a float WAV with NaN or inf samples, a broken driver) is dropped and
counted (:attr:`MicDriverNode.drops`), never published; the counts go out on
``/diagnostics`` once a second of the node's clock (:mod:`repatt_ros.ros.diagnostics`).

A file is replayed on a timer of the node's clock (so ``use_sim_time`` works):
one period every ``period / rate`` s (``rate`` 1.0 real time, 0 as fast as the
executor goes: a slow subscriber with a keep-last queue may then drop readings,
so replay losslessly with a rate > 0), once ``mic/intensity`` has
``wait_for_subscribers`` subscribers; at its end it starts again (``loop``) or
stops, and ``main`` exits 0.  A device is read in PortAudio's callback thread; blocks are handed to
the executor through a guard condition, so readings follow the audio clock.

Parameters: config/mic_driver_node.yaml, declared and checked through
:mod:`repatt_ros.ros.node_params` (``ros2 param describe`` shows each one's unit and
range).  A bad value is refused with a message naming the parameter (at start-up:
one line on stderr, exit status 2); no audio device (PortAudio missing, device not
found) is one line on stderr, exit status 1.  ``gain``, ``silence_threshold``,
``loop`` and the band parameters can be changed while running; the others are
read-only (fixed at start-up).
"""
from __future__ import annotations

import queue
import sys

import rclpy
from rclpy.task import Future
from std_msgs.msg import Float32

from repatt_ros.core import mic_analysis as ma
from repatt_ros.core.params import ParamError
from repatt_ros.ros.diagnostics import NodeDiagnostics
from repatt_ros.ros.node_main import run_node
from repatt_ros.ros.node_params import MIC_BANDS as BAND_PARAMS, SchemaNode
from repatt_ros.ros.wire import topics
from repatt_ros.ros.wire.input_checks import DropCounts, mic_ok

MIC_INTENSITY = "mic/intensity"
MIC_INTENSITY_DB = "mic/intensity_db"


class DeviceError(RuntimeError):
    """No usable audio input; the message is one line."""


# --- the rules across parameters (no ROS) ------------------------------------------------

def check_rules(values: dict) -> tuple[ma.Band, ...]:
    """Return the rules that tie the (each already checked) parameter values together.

    A file for ``source: file``, both bands or neither, band widths and overlap; returns the bands, else
    :class:`ParamError` naming the parameters.
    """
    if values["source"] == "file" and not values["file"]:
        raise ParamError("file: empty; source: file needs the path of a WAV file")
    centres = [values[c] for c, _ in BAND_PARAMS.values()]
    if any(centres) and not all(centres):
        raise ParamError(", ".join(c for c, _ in BAND_PARAMS.values()) +
                         ": set both bands or neither (both 0 = no bands)")
    return bands(values)


def bands(values: dict) -> tuple[ma.Band, ...]:
    """Return the configured bands, none when both centres are 0; raise :class:`ParamError` if bad."""
    if not any(values[c] for c, _ in BAND_PARAMS.values()):
        return ()
    out = []
    for name, (c, w) in BAND_PARAMS.items():
        try:
            out.append(ma.make_band(name, values[c], values[w]))
        except ma.BandError as exc:
            raise ParamError(f"{c}, {w}: {exc}") from None
    try:
        ma.check_overlap(out)
    except ma.BandError as exc:
        raise ParamError(", ".join(p for pair in BAND_PARAMS.values() for p in pair) +
                         f": {exc}") from None
    return tuple(out)


def mic_config(values: dict, sample_rate: float, period: float) -> ma.MicConfig:
    """Return the analysis configuration of validated ``values`` at ``sample_rate`` Hz, ``period`` s."""
    cfg = ma.MicConfig(sample_rate=float(sample_rate), period=period, gain=values["gain"],
                       bands=bands(values), silence_threshold=values["silence_threshold"])
    try:
        cfg.check()
    except ma.BandError as exc:
        names = next((f"{c}, {w}" for n, (c, w) in BAND_PARAMS.items() if f"band {n} " in str(exc)),
                     "bands")
        raise ParamError(f"{names}: {exc}") from None
    except ValueError as exc:
        raise ParamError(f"period: {exc}") from None
    return cfg


def open_input_stream(values: dict, callback):
    """Return an unstarted ``sounddevice.InputStream`` (float32 blocks) calling ``callback``.

    Raises :class:`DeviceError` (one line) when the sounddevice package or the
    PortAudio library is missing or the device cannot be opened.
    """
    hint = "or use source: file"
    try:
        import sounddevice as sd  # lazy: optional dependency (sounddevice, PortAudio), source: device only
    except OSError as exc:   # the module is there, the PortAudio shared library is not
        raise DeviceError(f"no audio device: {exc} (install PortAudio, e.g. apt install "
                          f"libportaudio2, {hint})") from None
    except ImportError:
        raise DeviceError(f"no audio device: the sounddevice package is not installed "
                          f"(pip install sounddevice, {hint})") from None
    device = values["device"]
    if isinstance(device, str) and device.strip().isdigit():
        device = int(device)
    where = repr(device) if device != "" else "the default input"
    try:
        return sd.InputStream(device=device if device != "" else None,
                              samplerate=values["sample_rate"], blocksize=values["block_size"],
                              channels=values["channels"], dtype="float32", callback=callback)
    except Exception as exc:   # noqa: BLE001 - sd.PortAudioError, ValueError (no such device), ...
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise DeviceError(f"no audio device: cannot open {where} ({values['sample_rate']:g} Hz, "
                          f"{values['channels']} channel(s)): {msg} ({hint})") from None


# --- the node -------------------------------------------------------------------------

class MicDriverNode(SchemaNode):
    def __init__(self, name: str = "mic_driver_node", **kwargs):
        super().__init__(name, **kwargs)
        self.clipped_periods = self.silent_periods = self.overflows = 0
        self.published = 0           # readings published
        self.loops = 0               # times a file started again
        self.last = None             # the last Reading published
        self.done = Future()         # set when a file replay ended (loop false)
        self.stream = None
        self._timer = None
        qos = 10
        self.intensity_pub = self.create_publisher(Float32, MIC_INTENSITY, qos)
        self.db_pub = self.create_publisher(Float32, MIC_INTENSITY_DB, qos)
        self.rep_pub = self.create_publisher(Float32, topics.MIC_REPULSION, qos)
        self.att_pub = self.create_publisher(Float32, topics.MIC_ATTRACTION, qos)
        self.drops = DropCounts((MIC_INTENSITY,))
        self.diagnostics = NodeDiagnostics(self, self.get_namespace().strip("/"))
        self.create_timer(1.0, self._publish_diagnostics)
        try:
            self.values, _ = self.declare_schema("mic_driver_node", self._derive, self._apply)
            self.period = self.values["period"] or ma.default_period()
            if self.values["source"] == "file":
                self._open_file()
            else:
                self._open_device()
        except Exception:
            self.destroy_node()
            raise

    # --- sources ---------------------------------------------------------------
    def _open_file(self):
        try:
            self.samples, rate = ma.read_wav(self.values["file"])
        except ma.WavError as exc:
            raise ParamError(f"file: {exc}") from None
        self.analyser = ma.MicAnalyser(mic_config(self.values, rate, self.period))
        self.n_periods = self.analyser.cfg.count_periods(self.samples.shape[0])
        if self.n_periods == 0:
            raise ParamError(f"file: {self.values['file']}: shorter than one period "
                             f"({self.period:g} s)")
        rate = self.values["rate"]
        self._timer = self.create_timer(self.period / rate if rate > 0 else 0.0, self._tick_file)
        self.get_logger().info(
            f"replaying {self.values['file']} ({self.n_periods} periods of {self.period:g} s, "
            f"{self.samples.shape[1]} channel(s) at {self.analyser.cfg.sample_rate:g} Hz, "
            f"rate {rate:g}{', looping' if self.values['loop'] else ''})")

    def _tick_file(self):
        if self.intensity_pub.get_subscription_count() < self.values["wait_for_subscribers"]:
            return
        if self.analyser.next_index >= self.n_periods:   # only when looping
            self.analyser.reset()
            self.loops += 1
        cfg, k = self.analyser.cfg, self.analyser.next_index
        for reading in self.analyser.feed(self.samples[cfg.bound(k):cfg.bound(k + 1)]):
            self._publish(reading)
        if self.analyser.next_index >= self.n_periods and not self.values["loop"]:
            self._timer.cancel()
            self.get_logger().info(f"end of {self.values['file']}: {self.published} readings "
                                   f"published, {self.clipped_periods} clipped, "
                                   f"{self.silent_periods} silent")
            if not self.done.done():
                self.done.set_result(self.published)

    def _open_device(self):
        self._blocks = queue.SimpleQueue()
        self._wake = self.create_guard_condition(self._drain)
        self.stream = open_input_stream(self.values, self._audio_callback)
        self.analyser = ma.MicAnalyser(mic_config(self.values, self.stream.samplerate, self.period))
        try:
            self.stream.start()
        except Exception as exc:   # noqa: BLE001 - PortAudioError
            raise DeviceError(f"no audio device: cannot start the input stream: {exc}") from None
        self.get_logger().info(f"capturing {self.values['device'] or 'the default input'} at "
                               f"{self.stream.samplerate:g} Hz, {self.values['channels']} "
                               f"channel(s), periods of {self.period:g} s")

    def _audio_callback(self, indata, frames, time_info, status):
        """Hand the block to the executor (runs in PortAudio's thread)."""
        self._blocks.put((indata.copy(), bool(status and getattr(status, "input_overflow", False))))
        self._wake.trigger()

    def _drain(self):
        while True:
            try:
                block, overflow = self._blocks.get_nowait()
            except queue.Empty:
                return
            if overflow:
                self.overflows += 1
                self.get_logger().warn(f"audio input overflow: samples lost ({self.overflows} so "
                                       f"far); a larger block_size may help",
                                       throttle_duration_sec=5.0)
            for reading in self.analyser.feed(block):
                self._publish(reading)

    # --- output ----------------------------------------------------------------
    def _publish_diagnostics(self):
        self.diagnostics.publish(self.get_clock().now().nanoseconds * 1e-9, self.published,
                                 self.drops.counts)

    def _publish(self, r: ma.Reading):
        if not (mic_ok(r.intensity) and all(mic_ok(b) for b in r.bands)):
            self.drops.drop(MIC_INTENSITY)
            self.get_logger().warn(f"period {r.index}: non-finite intensity dropped "
                                   f"({self.drops.total} so far)", throttle_duration_sec=5.0)
            return
        if r.bands:
            self.rep_pub.publish(Float32(data=float(r.bands[0])))
            self.att_pub.publish(Float32(data=float(r.bands[1])))
        self.db_pub.publish(Float32(data=float(r.intensity_db)))
        self.intensity_pub.publish(Float32(data=float(r.intensity)))
        self.published += 1
        self.last = r
        if r.clipped:
            self.clipped_periods += 1
            self.get_logger().warn(
                f"clipping: {r.clip_fraction:.1%} of period {r.index} at or above "
                f"{ma.CLIP_LEVEL} full scale; lower the input level ({self.clipped_periods} "
                f"clipped periods so far)", throttle_duration_sec=5.0)
        if r.silent:
            self.silent_periods += 1
            self.get_logger().warn(
                f"silence: RMS {r.rms:.3g} ({r.intensity_db:.1f} dBFS) below silence_threshold "
                f"{self.analyser.cfg.silence_threshold:g}; microphone muted or unplugged? "
                f"({self.silent_periods} silent periods so far)", throttle_duration_sec=5.0)

    # --- parameters ------------------------------------------------------------
    def _derive(self, values: dict):
        """Return the rules across parameters; once running, the analysis configuration they give."""
        check_rules(values)
        if not hasattr(self, "analyser"):
            return None      # start-up: the sample rate is the file's or the device's, not known yet
        return mic_config(values, self.analyser.cfg.sample_rate, self.period)

    def _apply(self, values: dict, cfg: ma.MicConfig, changed: set) -> None:
        self.values = values
        self.analyser.cfg = cfg

    def destroy_node(self):
        if self.stream is not None:
            try:
                self.stream.stop()
                self.stream.close()
            except Exception:  # noqa: BLE001 - closing a broken stream: nothing more to do
                pass
            self.stream = None
        return super().destroy_node()


def main(args=None) -> int:
    return run_node("mic_driver_node", MicDriverNode, args, {ParamError: 2, DeviceError: 1},
                    spin=lambda node: rclpy.spin_until_future_complete(node, node.done))


if __name__ == "__main__":
    sys.exit(main())
