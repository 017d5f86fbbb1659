"""Microphone intensity from audio samples: one reading per control period (no ROS).

The code both ``mic_driver_node`` (live capture or WAV replay) and ``repatt-mic
analyse`` run.  Conventions and units:

* **samples** are floats in *full-scale units*: 1.0 is the largest amplitude the
  format holds (int16 32767 ~ 1.0, -32768 = -1.0).  A block is an array of shape
  ``(n,)`` (mono) or ``(n, channels)``; multichannel audio is mixed down to mono
  by the **mean over channels** (a signal equal on all channels keeps its level;
  channels in opposite phase cancel).
* **times** in seconds from the start of the stream, **frequencies** in Hz.
* **period** (s): the stream is cut into control periods whose boundaries are at
  sample ``floor(k * period * sample_rate + 0.5)``, so the mean period is exact
  even when ``period * sample_rate`` is not an integer (periods then differ by
  one sample).  A trailing partial period is not reported.
* **rms** (full-scale units): ``sqrt(mean(x**2))`` of the mono period.
* **intensity** (linear): ``gain * rms``.  Linear, not dB, because the sound model
  of SPEC section 1 (``A0 exp(-alpha d) + Ae``, sources summed) only holds for
  linear amplitudes.  Calibration: record the room with no robot broadcasting,
  ``repatt-mic analyse room.wav`` and set ``gain = signal.ambient / mean rms``
  (48.18 / rms for the paper's fit); the gain is 1.0 (full-scale units) by default.
* **intensity_db**: ``20 log10(rms)``, dB relative to an RMS of 1.0 full scale
  (dBFS; a full-scale sine is -3.01 dB), floored at :data:`DB_FLOOR`; for people.
* **bands**: band RMS by the FFT bins of the period (rectangular window, no
  overlap) whose frequency lies in ``[centre - width/2, centre + width/2]``,
  weighted so that Parseval holds: the band power is
  ``sum_k w_k |X_k|^2 / n^2`` with ``X = rfft(x)``, ``w_k = 2`` except ``w = 1`` at
  DC and at the Nyquist bin of an even ``n``.  A band over the whole spectrum
  gives the RMS, and a tone of amplitude ``A`` on a bin gives ``A / sqrt(2)`` in
  its band (a tone between bins leaks a few per cent into neighbouring bins).
  Band intensities are ``gain * band rms``.
* **clip_fraction**: fraction of the period's frames in which any channel has
  ``|x| >= CLIP_LEVEL`` (0.999 full scale); the period is *clipped* if it is > 0.
* **silent**: ``rms < silence_threshold`` (full-scale units).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field
import math
import os
from typing import Iterator, Sequence
import warnings

import numpy as np

#: |x| at or above this (full-scale units) counts as clipped
CLIP_LEVEL = 0.999
#: intensity_db of a silent (all-zero) period, dB re full scale
DB_FLOOR = -200.0
#: default silence threshold, full-scale RMS (-80 dBFS)
SILENCE_THRESHOLD = 1e-4
#: names of the two bands, in the order of the signal types of SPEC section 1 (k = 0, 1)
BAND_NAMES = ("repulsion", "attraction")


class WavError(ValueError):
    """A WAV file cannot be read; the message is one line naming the file."""


class BandError(ValueError):
    """A band specification is invalid; the message is one line naming the band."""


def default_period() -> float:
    """Return the controller's control period, s: ``1 / robot.control_rate`` of config/params.yaml."""
    from repatt_ros.core.params import load_params  # lazy: start-up (yaml: 17 ms), repatt-mic --help skips it
    return 1.0 / float(load_params().get("robot.control_rate"))


# --- WAV input -----------------------------------------------------------------------

def to_full_scale(data: np.ndarray) -> np.ndarray:
    """Return samples of any WAV sample type as float64 full-scale units, same shape.

    int16 / int32 (scipy stores 24-bit as left-justified int32) / int64 are divided
    by 2**(bits-1); uint8 is offset by 128 and divided by 128; floats pass as they are.
    """
    data = np.asarray(data)
    if data.dtype == np.uint8:
        return (data.astype(np.float64) - 128.0) / 128.0
    if np.issubdtype(data.dtype, np.signedinteger):
        return data.astype(np.float64) / float(2 ** (8 * data.dtype.itemsize - 1))
    if np.issubdtype(data.dtype, np.floating):
        return data.astype(np.float64)
    raise WavError(f"unsupported sample type {data.dtype}")


def read_wav(path: str | os.PathLike) -> tuple[np.ndarray, float]:
    """Read a WAV file: ``(samples, sample_rate)``.

    ``samples`` has shape ``(n, channels)`` in full-scale units (float64; mono files
    give ``channels = 1``), ``sample_rate`` is in Hz.  Raises :class:`WavError` with
    one line for a missing, unreadable, empty or non-WAV file.
    """
    from scipy.io import wavfile  # lazy: optional dependency (scipy)

    path = os.fspath(path)
    if not os.path.exists(path):
        raise WavError(f"{path}: no such file")
    if os.path.isdir(path):
        raise WavError(f"{path}: is a directory, not a WAV file")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", wavfile.WavFileWarning)   # e.g. unknown chunks
            rate, data = wavfile.read(path)
    except OSError as exc:
        raise WavError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except (ValueError, EOFError, IndexError) as exc:   # not RIFF/WAVE, truncated, bad header
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise WavError(f"{path}: not a readable WAV file ({msg})") from None
    try:
        samples = to_full_scale(data)
    except WavError as exc:
        raise WavError(f"{path}: {exc}") from None
    if samples.ndim == 1:
        samples = samples[:, None]
    if samples.shape[0] == 0:
        raise WavError(f"{path}: holds no samples")
    if rate <= 0:
        raise WavError(f"{path}: bad sample rate {rate}")
    return samples, float(rate)


def write_wav(path: str | os.PathLike, samples: np.ndarray, sample_rate: int,
              dtype: str = "int16") -> None:
    """Write full-scale ``samples`` (shape ``(n,)`` or ``(n, channels)``) as a WAV file.

    ``dtype`` ``int16`` / ``int32`` rounds to the nearest code (clipped to the
    format's range), ``float32`` writes IEEE floats.  For tests and recordings.
    """
    from scipy.io import wavfile  # lazy: optional dependency (scipy)

    x = np.asarray(samples, dtype=np.float64)
    if dtype in ("int16", "int32"):
        info = np.iinfo(dtype)
        x = np.clip(np.rint(x * (info.max + 1.0)), info.min, info.max).astype(dtype)
    elif dtype == "float32":
        x = x.astype(np.float32)
    else:
        raise ValueError(f"dtype {dtype!r}: expected int16, int32 or float32")
    wavfile.write(os.fspath(path), int(sample_rate), x)


# --- bands ----------------------------------------------------------------------------

@dataclass(frozen=True)
class Band:
    """A frequency band: ``name``, ``centre_hz`` and full ``width_hz`` (Hz)."""

    name: str
    centre_hz: float
    width_hz: float

    @property
    def low_hz(self) -> float:
        return self.centre_hz - self.width_hz / 2.0

    @property
    def high_hz(self) -> float:
        return self.centre_hz + self.width_hz / 2.0

    def describe(self) -> str:
        return f"{self.name} ({self.centre_hz:g}:{self.width_hz:g} Hz)"

    def bins(self, n: int, sample_rate: float) -> np.ndarray:
        """Return the ``rfft`` indices of ``n`` samples whose frequency lies in the band, shape ``(m,)``."""
        freqs = np.fft.rfftfreq(n, d=1.0 / sample_rate)
        return np.flatnonzero((freqs >= self.low_hz - 1e-9) & (freqs <= self.high_hz + 1e-9))


def parse_bands(text: str, names: Sequence[str] = BAND_NAMES) -> tuple[Band, ...]:
    """``"CENTRE:WIDTH,CENTRE:WIDTH"`` (Hz) -> one :class:`Band` per name (repulsion, attraction).

    Raises :class:`BandError` (one line) for a wrong count, a non-number, a width
    <= 0 or a lower edge below 0 Hz.
    """
    parts = [p.strip() for p in text.split(",") if p.strip()]
    if len(parts) != len(names):
        raise BandError(f"bands {text!r}: expected {len(names)} bands CENTRE:WIDTH (Hz) "
                        f"separated by a comma ({', '.join(names)})")
    bands = []
    for name, part in zip(names, parts):
        try:
            centre, width = (float(v) for v in part.split(":"))
        except ValueError:
            raise BandError(f"band {part!r}: expected CENTRE:WIDTH in Hz, e.g. 1000:400") from None
        bands.append(make_band(name, centre, width))
    check_overlap(bands)
    return tuple(bands)


def make_band(name: str, centre_hz: float, width_hz: float) -> Band:
    """Return a validated band (finite, width > 0, lower edge >= 0 Hz), else :class:`BandError`."""
    band = Band(name, float(centre_hz), float(width_hz))
    if not (math.isfinite(band.centre_hz) and math.isfinite(band.width_hz)):
        raise BandError(f"band {band.describe()}: centre and width must be finite")
    if band.width_hz <= 0:
        raise BandError(f"band {band.describe()}: width must be > 0 Hz")
    if band.low_hz < 0:
        raise BandError(f"band {band.describe()}: lower edge {band.low_hz:g} Hz is below 0 Hz")
    return band


def check_overlap(bands: Sequence[Band]) -> None:
    """Raise :class:`BandError` if two bands share a frequency."""
    ordered = sorted(bands, key=lambda b: b.low_hz)
    for a, b in zip(ordered, ordered[1:]):
        if b.low_hz <= a.high_hz:
            raise BandError(f"bands {a.describe()} and {b.describe()} overlap")


# --- configuration and readings -------------------------------------------------------

@dataclass(frozen=True)
class MicConfig:
    """What turns samples into readings.

    ``sample_rate`` Hz, ``period`` s, ``gain`` (intensity per full-scale RMS),
    ``bands`` (none, or one per signal type), ``silence_threshold`` full-scale RMS.
    """

    sample_rate: float
    period: float
    gain: float = 1.0
    bands: tuple[Band, ...] = ()
    silence_threshold: float = SILENCE_THRESHOLD

    @property
    def samples_per_period(self) -> float:
        """Mean period length in samples (not necessarily an integer)."""
        return self.period * self.sample_rate

    def bound(self, k: int) -> int:
        """Return the sample index where period ``k`` starts (the period spans bounds ``k`` to ``k + 1``)."""
        return int(math.floor(k * self.samples_per_period + 0.5))

    def count_periods(self, n: int) -> int:
        """Complete periods in a stream of ``n`` samples."""
        k = int((n + 0.5) / self.samples_per_period) + 1
        while k > 0 and self.bound(k) > n:
            k -= 1
        return k

    def check(self) -> None:
        """Raise ValueError / :class:`BandError` (one line, naming the value) if unusable."""
        if not (self.sample_rate > 0 and math.isfinite(self.sample_rate)):
            raise ValueError(f"sample rate {self.sample_rate!r} Hz: must be > 0")
        if not (self.period > 0 and math.isfinite(self.period)):
            raise ValueError(f"period {self.period!r} s: must be > 0")
        if self.bound(1) < 1:
            raise ValueError(f"period {self.period:g} s is shorter than one sample at "
                             f"{self.sample_rate:g} Hz")
        if not (self.gain > 0 and math.isfinite(self.gain)):
            raise ValueError(f"gain {self.gain!r}: must be > 0")
        if not (self.silence_threshold >= 0 and math.isfinite(self.silence_threshold)):
            raise ValueError(f"silence threshold {self.silence_threshold!r}: must be >= 0")
        nyquist = self.sample_rate / 2.0
        shortest = min(self.bound(k + 1) - self.bound(k) for k in range(2))
        for band in self.bands:
            if band.high_hz > nyquist:
                raise BandError(f"band {band.describe()}: upper edge {band.high_hz:g} Hz is above "
                                f"the Nyquist frequency {nyquist:g} Hz")
            if band.bins(shortest, self.sample_rate).size == 0:
                raise BandError(f"band {band.describe()}: holds no FFT bin at a period of "
                                f"{self.period:g} s (bin spacing {self.sample_rate / shortest:g} Hz);"
                                f" widen it or lengthen the period")
        check_overlap(self.bands)


@dataclass(frozen=True)
class Reading:
    """One control period's reading.

    ``index`` of the period, ``t_start`` / ``t_end`` (s from the stream start),
    ``rms`` (full scale), ``intensity`` (gain * rms), ``intensity_db`` (dBFS of rms),
    ``bands`` (gain * band rms, in the order of ``MicConfig.bands``),
    ``clip_fraction`` (0..1), ``clipped``, ``silent``.
    """

    index: int
    t_start: float
    t_end: float
    rms: float
    intensity: float
    intensity_db: float
    bands: tuple[float, ...] = field(default=())
    clip_fraction: float = 0.0
    clipped: bool = False
    silent: bool = False

    def as_row(self, band_names: Sequence[str] = ()) -> dict:
        """Flat dict (bands by name) for CSV / JSON."""
        row = asdict(self)
        del row["bands"]
        row.update(zip(band_names, self.bands))
        return row


def as_frames(block: np.ndarray) -> np.ndarray:
    """Return a block as float64 of shape ``(n, channels)``."""
    x = np.asarray(block, dtype=np.float64)
    if x.ndim == 1:
        return x[:, None]
    if x.ndim != 2:
        raise ValueError(f"audio block of shape {x.shape}: expected (n,) or (n, channels)")
    return x


def band_rms(mono: np.ndarray, sample_rate: float, bands: Sequence[Band]) -> tuple[float, ...]:
    """Parseval-consistent RMS of ``mono`` (shape ``(n,)``) in each band, full-scale units."""
    n = mono.shape[0]
    if not bands or n == 0:
        return tuple(0.0 for _ in bands)
    power = np.abs(np.fft.rfft(mono)) ** 2
    weight = np.full(power.shape, 2.0)
    weight[0] = 1.0
    if n % 2 == 0:
        weight[-1] = 1.0
    power *= weight / float(n) ** 2
    return tuple(float(math.sqrt(power[b.bins(n, sample_rate)].sum())) for b in bands)


def analyse_period(block: np.ndarray, cfg: MicConfig, index: int = 0,
                   start: int | None = None) -> Reading:
    """Return the reading of one period ``block`` (shape ``(n,)`` or ``(n, channels)``, full scale).

    ``index`` is the period's number; ``start`` its first sample (default ``cfg.bound(index)``).
    """
    frames = as_frames(block)
    n = frames.shape[0]
    start = cfg.bound(index) if start is None else start
    mono = frames.mean(axis=1)
    rms = float(math.sqrt(np.mean(mono * mono))) if n else 0.0
    clip = float(np.mean(np.any(np.abs(frames) >= CLIP_LEVEL, axis=1))) if n else 0.0
    db = 20.0 * math.log10(rms) if rms > 0 else DB_FLOOR
    return Reading(
        index=index, t_start=start / cfg.sample_rate, t_end=(start + n) / cfg.sample_rate,
        rms=rms, intensity=cfg.gain * rms, intensity_db=max(db, DB_FLOOR),
        bands=tuple(cfg.gain * b for b in band_rms(mono, cfg.sample_rate, cfg.bands)),
        clip_fraction=clip, clipped=clip > 0.0, silent=rms < cfg.silence_threshold)


class MicAnalyser:
    """Streaming analysis: feed audio blocks of any length, get each completed period's reading.

    ``cfg`` may be replaced between feeds (gain, bands, threshold) as long as the
    sample rate and period stay.  ``reset()`` starts again at period 0, time 0.
    """

    def __init__(self, cfg: MicConfig):
        cfg.check()
        self.cfg = cfg
        self.reset()

    def reset(self) -> None:
        self.next_index = 0            # number of the next period to complete
        self._buf = np.zeros((0, 0))   # samples not yet in a reported period
        self._buf_start = 0            # stream index of _buf[0]

    def feed(self, block: np.ndarray) -> list[Reading]:
        """Append ``block`` (shape ``(n,)`` or ``(n, channels)``); readings of the periods it completes."""
        frames = as_frames(block)
        if self._buf.size == 0 and self._buf.shape[1:] != frames.shape[1:]:
            self._buf = np.zeros((0, frames.shape[1]))
        if frames.shape[1] != self._buf.shape[1]:
            raise ValueError(f"audio block has {frames.shape[1]} channels, the stream "
                             f"{self._buf.shape[1]}")
        buf = np.concatenate([self._buf, frames]) if self._buf.shape[0] else frames
        out = []
        while True:
            lo, hi = self.cfg.bound(self.next_index), self.cfg.bound(self.next_index + 1)
            if hi - self._buf_start > buf.shape[0]:
                break
            out.append(analyse_period(buf[lo - self._buf_start:hi - self._buf_start], self.cfg,
                                      self.next_index, lo))
            self.next_index += 1
        consumed = self.cfg.bound(self.next_index) - self._buf_start
        self._buf = buf[consumed:]
        self._buf_start += consumed
        return out


def iter_readings(samples: np.ndarray, cfg: MicConfig) -> Iterator[Reading]:
    """Yield the readings of every complete period of ``samples`` (shape ``(n,)`` or ``(n, channels)``)."""
    frames = as_frames(samples)
    analyser = MicAnalyser(cfg)
    for k in range(cfg.count_periods(frames.shape[0])):
        yield from analyser.feed(frames[cfg.bound(k):cfg.bound(k + 1)])


def analyse_file(path: str | os.PathLike, period: float | None = None, gain: float = 1.0,
                 bands: Sequence[Band] = (), silence_threshold: float = SILENCE_THRESHOLD
                 ) -> tuple[MicConfig, np.ndarray, list[Reading]]:
    """Read a WAV file and analyse it: ``(cfg, samples (n, channels), readings)``.

    ``period`` in s (None: :func:`default_period`).  Raises :class:`WavError`,
    :class:`BandError` or ValueError with one line.
    """
    samples, rate = read_wav(path)
    cfg = MicConfig(sample_rate=rate, period=default_period() if period is None else period,
                    gain=gain, bands=tuple(bands), silence_threshold=silence_threshold)
    cfg.check()
    return cfg, samples, list(iter_readings(samples, cfg))


def summary(readings: Sequence[Reading]) -> dict:
    """Return counts and means over readings: periods, clipped, silent, mean rms / intensity."""
    n = len(readings)
    return {
        "periods": n,
        "clipped_periods": sum(r.clipped for r in readings),
        "silent_periods": sum(r.silent for r in readings),
        "mean_rms": float(np.mean([r.rms for r in readings])) if n else 0.0,
        "mean_intensity": float(np.mean([r.intensity for r in readings])) if n else 0.0,
    }
