"""Sound model from data (SPEC section 6, item 6): fit eq 4 to logged intensities.

A robot drives towards a speaker and logs ``(time, distance, intensity)``; this
module fits ``A = A0 exp(-alpha d) + Ae`` (eq 4) to those samples by least
squares, quantifies the noise of eq 5 as the paper did, plots both and writes
the result as a partial parameter file (the ``signal`` section of
``config/params.yaml``) that ``load_params(FILE)`` merges over the defaults.

Units: time in seconds (s), distance in metres (m), intensity in the
microphone's units (whatever the log holds: the fitted ``A0`` and ``Ae`` are in
the same units; ``alpha`` is in 1/m; the noise ratio is dimensionless).  Arrays
are 1-D numpy float64 of shape ``[n]`` (one entry per sample), run labels int of
shape ``[n]``.

Data rules, checked by :func:`validate` (every loader calls it):

* every value is a finite number (no NaN, no inf);
* at least :data:`MIN_POINTS` samples in all;
* within each run, taken in time order, the distance is non-increasing (the
  robot approaches the source): ``d[i+1] <= d[i] + order_tolerance``
  (``order_tolerance`` m, default 0, allows for odometry jitter).

Noise (:func:`noise_ratio`): each run is cut into segments of ``segment_length``
(1 m) of distance, ``[k L, (k+1) L)``; a straight line (intensity against
distance) is fitted to each segment that holds at least ``min_points`` samples;
the segment's ratio is the residual deviation (standard deviation of the
residuals, ``n - 2`` degrees of freedom) over the segment's mean intensity; the
noise ratio is the mean over all such segments of all runs.  For data made by
eq 5, ``A (1 - N(0, sigma))``, it estimates ``sigma`` (the paper found 0.06).

Eq 4 and eq 5 are evaluated by :func:`repatt_ros.core.signals.sound_amplitude` and
:func:`repatt_ros.core.signals.noisy_amplitude` (each equation exists once).
"""
from __future__ import annotations

import csv
from dataclasses import dataclass, field
import datetime as _dt
import math
from pathlib import Path
from typing import Iterable, Sequence
import warnings

import numpy as np
import yaml

from repatt_ros.core.jit import njit
from repatt_ros.core.signals import noisy_amplitude, sound_amplitude

#: fewest samples accepted in all (3 parameters plus one degree of freedom for the errors)
MIN_POINTS = 4
#: columns a CSV log must have (``run`` is optional: without it a file is one run)
CSV_COLUMNS = ("run", "time", "distance", "intensity")
REQUIRED_COLUMNS = ("time", "distance", "intensity")
#: default relative topic names of an MCAP log (under the robot's namespace)
ODOM_TOPIC = "odom"
INTENSITY_TOPIC = "mic/intensity"
MCAP_MAGIC = b"\x89MCAP"


class SoundFitError(ValueError):
    """Bad input for the sound fit; the message is one line naming the file and the problem."""


@dataclass
class SoundLog:
    """Samples of one or more runs, sorted by (run, time).

    ``run``: int [n], index into ``run_names``; ``time``: float [n] s;
    ``distance``: float [n] m, robot to source; ``intensity``: float [n] microphone units.
    ``sources``: the input files, in order.
    """

    run: np.ndarray
    time: np.ndarray
    distance: np.ndarray
    intensity: np.ndarray
    run_names: list[str]
    sources: list[str] = field(default_factory=list)

    @property
    def n_points(self) -> int:
        return int(self.time.shape[0])

    @property
    def n_runs(self) -> int:
        return len(self.run_names)


@dataclass
class FitResult:
    """Eq 4 fitted: ``a0``, ``ae`` (intensity units), ``alpha`` (1/m), standard errors ``*_se``.

    ``cov``: 3x3 covariance of (a0, alpha, ae), computed as ``errors`` says (see
    :func:`fit`); ``rmse``: root mean square residual
    (intensity units); ``n_points``, ``n_runs``: the data used.
    """

    a0: float
    alpha: float
    ae: float
    a0_se: float
    alpha_se: float
    ae_se: float
    cov: np.ndarray
    rmse: float
    n_points: int
    n_runs: int
    errors: str = "robust"


@dataclass
class Segment:
    """One segment of one run: distances ``[d_lo, d_hi)`` m, ``n`` samples, the ratio."""

    run: int
    d_lo: float
    d_hi: float
    n: int
    mean_intensity: float
    residual_std: float
    ratio: float


@dataclass
class NoiseResult:
    """Noise ratio (mean of the per-segment ratios), its standard error and the segments."""

    ratio: float
    ratio_se: float
    segments: list[Segment]
    segment_length: float
    min_points: int


# --------------------------------------------------------------------------- eq 4 and 5 on arrays

@njit
def _sound_amplitudes(d, a0, alpha, ae):
    out = np.empty(d.shape[0])
    for i in range(d.shape[0]):
        out[i] = sound_amplitude(d[i], a0, alpha, ae)
    return out


@njit
def _noisy_amplitudes(amplitude, z, noise_std):
    out = np.empty(amplitude.shape[0])
    for i in range(amplitude.shape[0]):
        out[i] = noisy_amplitude(amplitude[i], z[i], noise_std)
    return out


def model(distance, a0: float, alpha: float, ae: float) -> np.ndarray:
    """Eq 4 at every distance (m, shape [n]): intensity, shape [n]."""
    d = np.ascontiguousarray(distance, dtype=np.float64).reshape(-1)
    args = (d, float(a0), float(alpha), float(ae))
    from repatt_ros.core import compile_notice  # lazy: kept out of the kernels' numba cache key
    compile_notice.announce_call(_sound_amplitudes, args, "the sound model's kernel", "2 s")
    return _sound_amplitudes(*args)


def _jacobian(distance, a0, alpha, ae):
    """d(eq 4)/d(a0, alpha, ae), shape [n, 3]; exp(-alpha d) is eq 4 with a0 = 1, ae = 0."""
    e = model(distance, 1.0, alpha, 0.0)
    return np.column_stack([e, -a0 * distance * e, np.ones_like(e)])


# --------------------------------------------------------------------------- synthesis

def synthesize(a0: float, alpha: float, ae: float, noise: float, runs: int = 5, seed: int = 0,
               start_distance: float = 15.0, speed: float = 0.1, rate: float = 40.0) -> SoundLog:
    """Return a log like the paper's experiment: ``runs`` approaches from ``start_distance`` m to 0.

    The robot drives at ``speed`` m/s and samples at ``rate`` Hz, so each run holds
    ``round(start_distance / speed * rate) + 1`` samples (6001 by default) at times
    ``0, 1/rate, ...`` s and distances ``start_distance - speed t`` m; intensity is
    eq 5 of eq 4, ``(a0 exp(-alpha d) + ae) (1 - N(0, noise))``, an independent
    standard normal draw per sample (numpy ``default_rng(seed)``).
    """
    if runs < 1:
        raise SoundFitError(f"--runs {runs}: at least 1 run")
    if not (start_distance > 0 and speed > 0 and rate > 0):
        raise SoundFitError("start distance, speed and rate must be > 0")
    if noise < 0:
        raise SoundFitError(f"--noise {noise}: must be >= 0 (a standard deviation)")
    rng = np.random.default_rng(seed)
    n = int(round(start_distance / speed * rate)) + 1
    t = np.arange(n) / rate
    d = np.maximum(start_distance - speed * t, 0.0)
    pure = model(d, a0, alpha, ae)
    cols = {"run": [], "time": [], "distance": [], "intensity": []}
    for r in range(runs):
        z = rng.standard_normal(n)
        cols["run"].append(np.full(n, r))
        cols["time"].append(t)
        cols["distance"].append(d)
        cols["intensity"].append(_noisy_amplitudes(pure, z, float(noise)))
    return SoundLog(*(np.concatenate(cols[k]) for k in ("run", "time", "distance", "intensity")),
                    run_names=[str(r + 1) for r in range(runs)], sources=["synthesized"])


def write_csv(log: SoundLog, path) -> None:
    """CSV with the columns ``run,time,distance,intensity`` (full float precision)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(CSV_COLUMNS)
        for r, t, d, a in zip(log.run, log.time, log.distance, log.intensity):
            w.writerow((log.run_names[r], repr(float(t)), repr(float(d)), repr(float(a))))


# --------------------------------------------------------------------------- loading

def _finish(name: str, labels: list[str], time, distance, intensity, order_tolerance: float,
            sources: list[str]) -> SoundLog:
    """Return the SoundLog of raw columns (run labels as strings), sorted by run then time, validated."""
    run_names = list(dict.fromkeys(labels))
    index = {lab: i for i, lab in enumerate(run_names)}
    run = np.array([index[lab] for lab in labels], dtype=np.int64)
    time = np.asarray(time, dtype=np.float64)
    order = np.lexsort((time, run))  # stable: equal times keep their order
    log = SoundLog(run[order], time[order], np.asarray(distance, dtype=np.float64)[order],
                   np.asarray(intensity, dtype=np.float64)[order], run_names, sources)
    validate(log, order_tolerance, name)
    return log


def load_csv(path, order_tolerance: float = 0.0) -> SoundLog:
    """Read a CSV log with a header holding ``time,distance,intensity`` (and optionally ``run``).

    Extra columns are ignored.  Without a ``run`` column the file is one run.
    Raises :class:`SoundFitError` on an empty file, a missing column, a value that is
    not a finite number, too few rows or a run whose distance increases.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise SoundFitError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise SoundFitError(f"{path}: not a text CSV file (nor an MCAP log)") from None
    if not text.strip():
        raise SoundFitError(f"{path}: empty file (expected a header {','.join(CSV_COLUMNS)})")
    rows = csv.reader(text.splitlines())
    header = [h.strip() for h in next(rows)]
    missing = [c for c in REQUIRED_COLUMNS if c not in header]
    if missing:
        raise SoundFitError(f"{path}: missing column(s) {', '.join(missing)} "
                            f"(header is {','.join(header)}; expected {','.join(CSV_COLUMNS)})")
    col = {c: header.index(c) for c in CSV_COLUMNS if c in header}
    labels, values = [], {c: [] for c in REQUIRED_COLUMNS}
    for lineno, row in enumerate(rows, start=2):
        if not row or all(not x.strip() for x in row):
            continue
        if len(row) < len(header):
            raise SoundFitError(f"{path} line {lineno}: {len(row)} fields, the header has {len(header)}")
        for c in REQUIRED_COLUMNS:
            raw = row[col[c]].strip()
            try:
                v = float(raw)
            except ValueError:
                raise SoundFitError(f"{path} line {lineno}: {c} {raw!r} is not a number") from None
            if not math.isfinite(v):
                raise SoundFitError(f"{path} line {lineno}: {c} is {raw} (values must be finite numbers)")
            values[c].append(v)
        labels.append(row[col["run"]].strip() if "run" in col else "1")
    if not labels:
        raise SoundFitError(f"{path}: no data rows after the header")
    return _finish(str(path), labels, values["time"], values["distance"], values["intensity"],
                   order_tolerance, [str(path)])


def _ns(namespace: str) -> str:
    ns = namespace.strip().strip("/")
    return f"/{ns}" if ns else ""


def mcap_topics(path) -> list[str]:
    """Topic names of an MCAP log (from its summary, else by reading it through)."""
    from repatt_ros.tools.mcap.reading import McapLog  # lazy: kept out of the kernels' numba cache key
    with McapLog(path) as log:          # the project's one reader: summary CRC checked
        if log.indexed:
            return sorted({ch.topic for ch in log.channels.values()})
    from repatt_ros.tools.mcap.log import read_messages  # lazy: optional (mcap); out of the numba cache key
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return sorted({topic for topic, _, _ in read_messages(path, decode=False)})


def load_mcap(path, source_x: float, source_y: float, robot_namespace: str | None = None,
              intensity_topic: str = INTENSITY_TOPIC, odom_topic: str = ODOM_TOPIC,
              order_tolerance: float = 0.0) -> SoundLog:
    """One run from an MCAP log: distance from ``<ns>/odom``, intensity from ``<ns>/mic/intensity``.

    ``source_x``, ``source_y``: the speaker's position (m) in the odometry frame.
    ``robot_namespace``: e.g. ``/robot_0``; ``None`` finds the one topic ending in
    ``intensity_topic``.  odom is nav_msgs/Odometry (``pose.pose.position.x/y``),
    the intensity std_msgs/Float32 (``data``).  Each intensity sample is paired
    with the latest odom message logged at or before it (log time); samples before
    the first odom are dropped.  Times are log times in s.
    """
    from repatt_ros.tools.mcap.log import read_messages  # lazy: optional (mcap); out of the numba cache key
    path = Path(path)
    rel_i = intensity_topic.strip("/")
    rel_o = odom_topic.strip("/")
    topics = mcap_topics(path)
    if robot_namespace is None:
        found = [t for t in topics if t.strip("/") == rel_i or t.endswith("/" + rel_i)]
        if len(found) != 1:
            what = "no" if not found else f"{len(found)} ({', '.join(found)})"
            raise SoundFitError(f"{path}: {what} */{rel_i} topic(s); "
                                "name the robot with --robot-namespace")
        ns = _ns(found[0][: len(found[0]) - len(rel_i)])
    else:
        ns = _ns(robot_namespace)
    t_int, t_odom = f"{ns}/{rel_i}", f"{ns}/{rel_o}"
    for t in (t_int, t_odom):
        if t not in topics:
            raise SoundFitError(f"{path}: no topic {t} in the log")
    odom_t, odom_x, odom_y, mic_t, mic_v = [], [], [], [], []
    for topic, log_time, msg in read_messages(str(path), topics=[t_int, t_odom]):
        if topic == t_odom:
            p = msg.pose.pose.position
            odom_t.append(log_time)
            odom_x.append(p.x)
            odom_y.append(p.y)
        else:
            mic_t.append(log_time)
            mic_v.append(msg.data)
    if not mic_t:
        raise SoundFitError(f"{path}: no messages on {t_int}")
    if not odom_t:
        raise SoundFitError(f"{path}: no messages on {t_odom}")
    o_order = np.argsort(np.asarray(odom_t, dtype=np.int64), kind="stable")
    o_t = np.asarray(odom_t, dtype=np.int64)[o_order]
    o_x = np.asarray(odom_x, dtype=np.float64)[o_order]
    o_y = np.asarray(odom_y, dtype=np.float64)[o_order]
    m_t = np.asarray(mic_t, dtype=np.int64)
    k = np.searchsorted(o_t, m_t, side="right") - 1   # latest odom at or before
    keep = k >= 0
    k = k[keep]
    dist = np.hypot(o_x[k] - source_x, o_y[k] - source_y)
    time = m_t[keep] * 1e-9
    inten = np.asarray(mic_v, dtype=np.float64)[keep]
    if time.size == 0:
        raise SoundFitError(f"{path}: every {t_int} message comes before the first {t_odom}")
    return _finish(str(path), [str(path)] * time.size, time, dist, inten, order_tolerance,
                   [str(path)])


def is_mcap(path) -> bool:
    """Return True when the file starts with the MCAP magic bytes."""
    try:
        with open(path, "rb") as f:
            return f.read(len(MCAP_MAGIC)) == MCAP_MAGIC
    except OSError:
        return False


def combine(logs: Sequence[SoundLog], order_tolerance: float = 0.0) -> SoundLog:
    """One log of several: every run of every input is a run (labels ``file:run`` when several files)."""
    if len(logs) == 1:
        return logs[0]
    names, run, parts = [], [], {k: [] for k in ("time", "distance", "intensity")}
    sources: list[str] = []
    for log in logs:
        src = log.sources[0] if log.sources else "?"
        offset = len(names)
        names += [n if n == src else f"{src}:{n}" for n in log.run_names]
        run.append(log.run + offset)
        for k in parts:
            parts[k].append(getattr(log, k))
        sources += log.sources
    out = SoundLog(np.concatenate(run), *(np.concatenate(parts[k]) for k in parts),
                   run_names=names, sources=sources)
    validate(out, order_tolerance, ", ".join(sources))
    return out


def validate(log: SoundLog, order_tolerance: float = 0.0, name: str = "data") -> None:
    """Raise :class:`SoundFitError` unless the log follows the data rules of the module docstring."""
    n = log.n_points
    for k in ("time", "distance", "intensity"):
        a = getattr(log, k)
        if a.shape != (n,):
            raise SoundFitError(f"{name}: {k} has shape {a.shape}, expected ({n},)")
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            raise SoundFitError(f"{name}: {k} of sample {bad[0]} is {a[bad[0]]} "
                                "(values must be finite numbers)")
    if n < MIN_POINTS:
        raise SoundFitError(f"{name}: too few points ({n}; at least {MIN_POINTS} are needed to fit "
                            "A0, alpha, Ae with standard errors)")
    if np.any(log.distance < 0):
        raise SoundFitError(f"{name}: negative distance {log.distance.min():g} m")
    same_run = log.run[1:] == log.run[:-1]
    rises = same_run & (log.distance[1:] > log.distance[:-1] + order_tolerance)
    bad = np.flatnonzero(rises)
    if bad.size:
        i = bad[0]
        raise SoundFitError(
            f"{name}: run {log.run_names[log.run[i]]}: distance increases from "
            f"{log.distance[i]:.6g} m to {log.distance[i + 1]:.6g} m at time {log.time[i + 1]:.6g} s "
            "(the robot must approach the source: distance non-increasing in time within a run)")


# --------------------------------------------------------------------------- fitting

def _initial_guess(d, a):
    """(a0, alpha, ae) for curve_fit: for each alpha on a grid, a0 and ae by linear least squares."""
    span = max(float(np.ptp(d)), 1e-9)
    best = None
    for alpha in np.geomspace(1e-3 / span, 50.0 / span, 120):
        e = model(d, 1.0, alpha, 0.0)
        X = np.column_stack([e, np.ones_like(e)])
        coef, *_ = np.linalg.lstsq(X, a, rcond=None)
        sse = float(np.sum((X @ coef - a) ** 2))
        if best is None or sse < best[0]:
            best = (sse, coef[0], alpha, coef[1])
    return best[1:]


#: ways of computing the standard errors (see :func:`fit`)
ERROR_MODES = ("robust", "ols")


def fit(log: SoundLog, errors: str = "robust") -> FitResult:
    """Least-squares fit of eq 4 (scipy.optimize.curve_fit, unweighted, as the paper).

    Standard errors (square roots of the diagonal of ``cov``), both assuming
    independent samples:

    * ``errors="robust"`` (default): the heteroscedasticity-consistent sandwich
      ``B J^T diag(r^2) J B n / (n - 3)``, ``B = (J^T J)^-1``, ``J`` the Jacobian of eq 4
      and ``r`` the residuals at the optimum.  Right for the multiplicative noise of
      eq 5, whose spread grows with the intensity (checked by simulation: the errors
      of repeated fits are about one robust standard error wide).
    * ``errors="ols"``: curve_fit's own ``(J^T J)^-1 s^2``, ``s^2`` the residual
      variance with ``n - 3`` degrees of freedom (right for constant noise only).
    """
    from scipy.optimize import OptimizeWarning, curve_fit  # lazy: optional dependency (scipy)

    d, a = log.distance, log.intensity
    if np.unique(d).size < 3:
        raise SoundFitError(f"too few distinct distances ({np.unique(d).size}) to fit A0, alpha, Ae")
    p0 = _initial_guess(d, a)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", OptimizeWarning)
            popt, pcov = curve_fit(lambda x, a0, alpha, ae: model(x, a0, alpha, ae), d, a, p0=p0,
                                   jac=lambda x, a0, alpha, ae: _jacobian(x, a0, alpha, ae),
                                   maxfev=10000)
    except RuntimeError as exc:
        raise SoundFitError(f"the least-squares fit did not converge: {exc}") from None
    if errors not in ERROR_MODES:
        raise SoundFitError(f"errors {errors!r}: expected one of {', '.join(ERROR_MODES)}")
    resid = a - model(d, *popt)
    if errors == "robust" and np.all(np.isfinite(pcov)):
        J = _jacobian(d, *popt)
        try:
            B = np.linalg.inv(J.T @ J)
        except np.linalg.LinAlgError:
            B = np.full((3, 3), np.inf)
        n = d.size
        pcov = B @ ((J.T * resid ** 2) @ J) @ B * (n / (n - 3))
    se = np.sqrt(np.diag(pcov))
    if not np.all(np.isfinite(se)):
        raise SoundFitError("the data do not determine A0, alpha and Ae (singular fit: "
                            f"distances span only {np.ptp(d):.3g} m)")
    return FitResult(a0=float(popt[0]), alpha=float(popt[1]), ae=float(popt[2]),
                     a0_se=float(se[0]), alpha_se=float(se[1]), ae_se=float(se[2]), cov=pcov,
                     rmse=float(np.sqrt(np.mean(resid ** 2))), n_points=log.n_points,
                     n_runs=log.n_runs, errors=errors)


def noise_ratio(log: SoundLog, segment_length: float = 1.0, min_points: int = 10) -> NoiseResult:
    """Noise as SPEC section 6 item 6 (see the module docstring): mean residual std / mean intensity.

    ``segment_length`` m; segments with fewer than ``min_points`` samples (at least 3)
    are skipped.  Raises :class:`SoundFitError` when no segment is left.
    """
    if not segment_length > 0:
        raise SoundFitError(f"segment length {segment_length}: must be > 0 m")
    min_points = max(int(min_points), 3)
    segments: list[Segment] = []
    seg = np.floor(log.distance / segment_length).astype(np.int64)
    for r in range(log.n_runs):
        in_run = log.run == r
        for k in np.unique(seg[in_run]):
            m = in_run & (seg == k)
            n = int(m.sum())
            if n < min_points:
                continue
            x, y = log.distance[m], log.intensity[m]
            X = np.column_stack([np.ones(n), x - x.mean()])
            coef, _, rank, _ = np.linalg.lstsq(X, y, rcond=None)
            res = y - X @ coef
            sd = float(np.sqrt(np.sum(res ** 2) / (n - rank)))
            mean = float(y.mean())
            ratio = sd / mean if mean != 0 else math.inf
            segments.append(Segment(run=r, d_lo=float(k * segment_length),
                                    d_hi=float((k + 1) * segment_length), n=n,
                                    mean_intensity=mean, residual_std=sd, ratio=ratio))
    if not segments:
        raise SoundFitError(f"too few points for the noise: no {segment_length:g} m segment of a run "
                            f"holds at least {min_points} samples")
    ratios = np.array([s.ratio for s in segments])
    se = float(ratios.std(ddof=1) / math.sqrt(ratios.size)) if ratios.size > 1 else math.nan
    return NoiseResult(ratio=float(ratios.mean()), ratio_se=se, segments=segments,
                       segment_length=float(segment_length), min_points=min_points)


# --------------------------------------------------------------------------- outputs

def summary(result: FitResult, noise: NoiseResult) -> dict:
    """Return the JSON object of ``repatt-fit-sound --json``."""
    return {
        "a0": result.a0, "alpha": result.alpha, "ae": result.ae,
        "a0_se": result.a0_se, "alpha_se": result.alpha_se, "ae_se": result.ae_se,
        "noise_ratio": noise.ratio, "noise_ratio_se": noise.ratio_se,
        "rmse": result.rmse, "n_points": result.n_points, "n_runs": result.n_runs,
        "segments": len(noise.segments), "segment_length": noise.segment_length,
        "errors": result.errors,
    }


def plot(log: SoundLog, result: FitResult, noise: NoiseResult, path) -> None:
    """PNG: top, the samples (intensity against distance) and the fitted eq 4; bottom, per-segment ratios."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # lazy: matplotlib, only for --plot (0.25 s)
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 7), dpi=100)
    FigureCanvasAgg(fig)
    ax1, ax2 = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    for r in range(log.n_runs):
        m = log.run == r
        ax1.plot(log.distance[m], log.intensity[m], ".", ms=1.5, alpha=0.3,
                 label=f"run {log.run_names[r]}" if log.n_runs <= 10 else None)
    dd = np.linspace(0.0, float(log.distance.max()), 300)
    ax1.plot(dd, model(dd, result.a0, result.alpha, result.ae), "k-", lw=2,
             label=(f"fit: {result.a0:.4g} exp(-{result.alpha:.4g} d) + {result.ae:.4g}"))
    ax1.set_ylabel("intensity")
    ax1.set_title(f"Sound model (eq 4): {result.n_points} samples, {result.n_runs} run(s)")
    ax1.legend(fontsize=7, markerscale=6, loc="upper right")
    centres = np.array([(s.d_lo + s.d_hi) / 2 for s in noise.segments])
    ratios = np.array([s.ratio for s in noise.segments])
    ax2.plot(centres, ratios, "o", ms=3, alpha=0.6, label="segment: residual std / mean")
    ax2.axhline(noise.ratio, color="k", lw=1.5, label=f"mean {noise.ratio:.4g}")
    ax2.set_xlabel("distance to source (m)")
    ax2.set_ylabel("noise ratio")
    ax2.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, format="png")


def write_yaml(path, result: FitResult, noise: NoiseResult, command: str = "",
               inputs: Iterable[str] = ()) -> None:
    """Partial params file: ``signal: {a0, alpha, ambient, noise_std}`` under a comment header.

    The values are checked against :data:`repatt_ros.core.params.SCHEMA` first (a
    :class:`SoundFitError` when, e.g., a fitted value is negative), so the file
    always loads with ``load_params(path)``.
    """
    from repatt_ros.core.params import SCHEMA, ParamError  # lazy: kept out of the kernels' numba cache key

    values = {"a0": result.a0, "alpha": result.alpha, "ambient": result.ae,
              "noise_std": noise.ratio}
    for key, v in values.items():
        try:
            SCHEMA["signal"][key].check(f"signal.{key}", v)
        except ParamError as exc:
            raise SoundFitError(f"the fitted sound model is not a valid parameter set: {exc}") from None
    date = _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat()
    header = [
        "Sound model (SPEC eq 4 and 5) fitted by repatt-fit-sound; a partial params file:",
        "  repatt-sim --config THIS_FILE --comm noisy_sound   (or load_params(THIS_FILE))",
        f"command: {command}" if command else "command: (library call)",
        "inputs: " + (", ".join(inputs) or "(none)"),
        f"date: {date}",
        f"standard errors ({result.errors}): a0 {result.a0_se:.6g}, alpha {result.alpha_se:.6g} 1/m, "
        f"ambient {result.ae_se:.6g}, noise_std {noise.ratio_se:.6g}",
        f"samples: {result.n_points} in {result.n_runs} run(s); rmse {result.rmse:.6g}; "
        f"noise from {len(noise.segments)} segments of {noise.segment_length:g} m",
    ]
    text = "".join("# " + " ".join(line.splitlines()) + "\n" for line in header)
    text += yaml.safe_dump({"signal": {k: float(v) for k, v in values.items()}},
                           sort_keys=False, default_flow_style=False)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
