"""Signal models: what a robot's microphone reads from the speakers around it.

Equations of SPEC section 1 (each exists here once):

* eq 1 :func:`linear_amplitude`  ``A = (C_max - d) / C_max`` for ``d <= C_max``, else 0
* eq 4 :func:`sound_amplitude`   ``A = A0 exp(-alpha d) + Ae``
* eq 5 :func:`noisy_amplitude`   ``A_noisy = A (1 - sigma z)``, ``z ~ N(0, 1)``
  ([choice] ``signal.noise_kind``: ``std``, default; ``bound``: ``z ~ U(-1, 1)``, so the
  factor is ``1 - U(-sigma, sigma)``; :func:`noise_draw`); summed over the sources of
  one reading, :func:`noisy_total` (one normal draw per reading, ``std`` only)
* eq 2 :func:`sense_intensities` ``I_i = sum over broadcasting j != i of A_ij``
  (eq 3, the temporal difference, is the Q = 1 case of :mod:`repatt_ros.core.gradient_filter`).

Two signal types, index ``k``: 0 repulsion, 1 attraction (:mod:`repatt_ros.core.options`).
Distances in metres, intensities in the units of the model (dimensionless for eq 1).

The sound model has two readings ([choice] ``signal.sound_model``):

* ``literal`` (default): eq 4 takes the place of eq 1 and nothing else changes;
  every broadcasting source within ``C_max`` adds ``A0 exp(-alpha d) + Ae`` with
  its own noise (summed into one normal term per reading, :func:`noisy_total`), a
  source beyond ``C_max`` adds nothing, and a robot with no source in range reads
  exactly 0.
* ``physical``: ambient once per reading, no range cut-off, the noise on the total.

All functions are numba-compilable (see :mod:`repatt_ros.core.jit`) and are called
unchanged by the fast engine, the reference world, the pybullet world node and
the replay tool.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from repatt_ros.core import fast_exp
from repatt_ros.core.jit import COMPILED_CALLERS_ONLY, njit, overload as _overload, types as _types
from repatt_ros.core.options import NOISE_STD, SIGNAL_LINEAR, SOUND_LITERAL


@njit(inline="always")
def linear_amplitude(d, c_max):
    """Eq 1: amplitude at distance ``d`` (m) of the idealised linear signal, range ``c_max`` (m)."""
    if d <= c_max:
        return (c_max - d) / c_max
    return 0.0


@njit(inline="always")
def sound_amplitude(d, a0, alpha, ambient):
    """Eq 4: sound intensity at distance ``d`` (m): ``a0 * exp(-alpha * d) + ambient``.

    ``exp`` is :func:`repatt_ros.core.fast_exp.exp` (within 1 ulp of the C library's; it
    vectorises, and gives the same bits on every machine).
    """
    return a0 * fast_exp.exp(-alpha * d) + ambient


@njit(inline="always")
def noisy_amplitude(amplitude, z, noise_std):
    """Eq 5: multiplicative noise, ``amplitude * (1 - noise_std * z)``, ``z`` from :func:`noise_draw`."""
    return amplitude * (1.0 - noise_std * z)


@njit(inline="always")
def noise_draw(rng, kind):
    """Draw the ``z`` of eq 5 for the ``signal.noise_kind`` code ``kind``.

    N(0, 1) for ``NOISE_STD``; else U(-1, 1) as ``2 u - 1`` from one U(0, 1) draw (``NOISE_BOUND``).
    """
    if kind == NOISE_STD:
        return rng.standard_normal()
    return 2.0 * rng.random() - 1.0


@njit(inline="always")
def source_amplitude(d, p):
    """Noise-free amplitude one broadcasting source at ``d`` metres adds (literal model).

    Eq 1 for the linear model, eq 4 for sound; 0 beyond ``p.c_max``.  ``p`` is
    :class:`repatt_ros.core.params.CoreParams`.
    """
    if d > p.c_max:
        return 0.0
    if p.signal_model == SIGNAL_LINEAR:
        return linear_amplitude(d, p.c_max)
    return sound_amplitude(d, p.a0, p.alpha, p.ambient)


@njit(inline="always")
def noisy_total(total, sum_sq, z, noise_std):
    """Eq 5 summed over the sources of one reading: ``total - noise_std * sqrt(sum_sq) * z``.

    Each source j adds ``A_j (1 - noise_std z_j)`` with independent N(0, 1) draws ``z_j``,
    so the reading is ``sum_j A_j`` plus a normal term of variance ``noise_std^2 sum_j A_j^2``:
    the very distribution of one N(0, 1) draw ``z`` scaled by ``sqrt(sum_sq)``, where
    ``sum_sq = sum_j A_j^2``.  One draw per reading instead of one per pair
    (``signal.noise_kind: std``; a sum of uniform draws is not uniform, so ``bound``
    keeps a draw per source).
    """
    return total - noise_std * math.sqrt(sum_sq) * z


#: receivers from which :func:`sense_intensities` sorts them into cells of side ``c_max``
GRID_MIN_RECEIVERS = 64


class SoundScratch(NamedTuple):
    """Work arrays of :func:`sense_intensities` for ``n_r`` receivers (reused from step to step).

    A caller that senses every step (the fast engine) keeps one, so that the step allocates
    nothing (the engine's step runs without numba's reference counting, which needs that).
    """

    sum_sq: np.ndarray   # float [n_r, 2], sums of the squared amplitudes (noisy readings)
    order: np.ndarray    # int [n_r], receivers sorted by grid cell
    cell: np.ndarray     # int [n_r], grid cell of each receiver
    start: np.ndarray    # int [cells + 1], CSR offsets of the cells' runs in ``order``
    fill: np.ndarray     # int [cells], next free slot of each cell while sorting
    rows: np.ndarray     # float [n_r * n_r] (from GRID_MIN_RECEIVERS on [n_r]), emitters' amplitude rows
    near: np.ndarray     # int [n_r], the receivers in reach of one emitter (the receiver grid)


def grid_cells_bound(width, height, c_max) -> int:
    """Most grid cells :func:`sense_intensities` uses for receivers spread over ``width`` x ``height`` m.

    Its cells have a side of at least ``c_max`` m; 0 when it uses no grid (``c_max``
    infinite or not positive).
    """
    if not (math.isfinite(c_max) and c_max > 0.0):
        return 0
    return (int(width / c_max) + 1) * (int(height / c_max) + 1)


def make_sound_scratch(n_r: int, cells: int) -> SoundScratch:
    """Work arrays for ``n_r`` receivers and a receiver grid of at most ``cells`` cells."""
    m = n_r if n_r < GRID_MIN_RECEIVERS else 1
    return SoundScratch(sum_sq=np.zeros((n_r, 2)), order=np.zeros(n_r, dtype=np.int64),
                        cell=np.zeros(n_r, dtype=np.int64), start=np.zeros(cells + 1, dtype=np.int64),
                        fill=np.zeros(cells, dtype=np.int64), rows=np.zeros(m * n_r),
                        near=np.zeros(n_r, dtype=np.int64))


def _scratch_for(scratch, rx, ry, c_max):
    """Return ``scratch``, or (None) new work arrays for the receivers (rx, ry) [n_r]."""
    if scratch is not None:
        return scratch
    n_r = rx.shape[0]
    cells = 0
    if n_r > 0:
        cells = grid_cells_bound(rx.max() - rx.min(), ry.max() - ry.min(), c_max)
    return make_sound_scratch(n_r, cells)


if _overload is not None:  # pragma: no branch - depends on the install
    @_overload(grid_cells_bound, inline="always")
    def _grid_cells_bound_compiled(width, height, c_max):
        def impl(width, height, c_max):
            if not (math.isfinite(c_max) and c_max > 0.0):
                return 0
            return (int(width / c_max) + 1) * (int(height / c_max) + 1)
        return impl

    @_overload(make_sound_scratch)
    def _make_sound_scratch_compiled(n_r, cells):
        def impl(n_r, cells):
            m = n_r if n_r < GRID_MIN_RECEIVERS else 1
            return SoundScratch(np.zeros((n_r, 2)), np.zeros(n_r, dtype=np.int64),
                                np.zeros(n_r, dtype=np.int64), np.zeros(cells + 1, dtype=np.int64),
                                np.zeros(cells, dtype=np.int64), np.zeros(m * n_r),
                                np.zeros(n_r, dtype=np.int64))
        return impl

    @_overload(_scratch_for)
    def _scratch_for_compiled(scratch, rx, ry, c_max):
        if isinstance(scratch, (_types.NoneType, _types.Omitted)):
            def make(scratch, rx, ry, c_max):
                n_r = rx.shape[0]
                cells = 0
                if n_r > 0:
                    cells = grid_cells_bound(rx.max() - rx.min(), ry.max() - ry.min(), c_max)
                return make_sound_scratch(n_r, cells)
            return make
        return lambda scratch, rx, ry, c_max: scratch


@njit(inline="always")
def _add_term(i, a, b0, b1, noisy, out, sum_sq):
    """Add one source's amplitude ``a`` to receiver i's sums of the types it broadcasts (``b0``, ``b1``).

    ``out[i, k] += a`` and, when ``noisy``, ``sum_sq[i, k] += a^2``.
    """
    if b0:
        out[i, 0] += a
        if noisy:
            sum_sq[i, 0] += a * a
    if b1:
        out[i, 1] += a
        if noisy:
            sum_sq[i, 1] += a * a


@njit(inline="always")
def _add_row(rows, base, n_r, k, noisy, out, sum_sq):
    """Add one emitter's row ``rows[base:base + n_r]`` to each receiver's sums of type k (vectorises)."""
    if noisy:
        for i in range(n_r):
            a = rows[base + i]
            out[i, k] += a
            sum_sq[i, k] += a * a
    else:
        for i in range(n_r):
            out[i, k] += rows[base + i]


@njit(inline="always")
def _sound_within(d, c_max, a0, alpha, ambient):
    """Eq 4 at ``d`` m, 0 beyond ``c_max``: computed at ``min(d, c_max)`` then selected, no branch around it.

    So that a loop of it vectorises; in range the value is :func:`sound_amplitude`'s.
    """
    a = sound_amplitude(min(d, c_max), a0, alpha, ambient)
    return a if d <= c_max else 0.0


@njit(inline="always")
def _add_run(j, xj, yj, b0, b1, rx, ry, order, lo, hi, skip_self, c_max, c2, noisy, out, sum_sq):
    """Add emitter j's eq 1 amplitude (linear signals) at the receivers ``order[lo:hi]`` to their sums.

    ``out[i, k] += A`` and, when ``noisy``, ``sum_sq[i, k] += A^2`` for the types k it
    broadcasts, for each receiver i within ``c_max`` m (not itself when ``skip_self``).
    ``c2`` is a bound just above ``c_max^2``: pairs beyond it are skipped before the
    square root; the cut-off itself is ``d <= c_max``.  One pair at a time (the receiver
    grid's linear sums; the sound model's: :func:`_near_run` and :func:`_add_near`).
    """
    for q in range(lo, hi):
        i = order[q]
        if skip_self and i == j:
            continue
        dx = xj - rx[i]
        dy = yj - ry[i]
        d2 = dx * dx + dy * dy
        if d2 > c2:
            continue
        d = math.sqrt(d2)
        if d > c_max:
            continue
        _add_term(i, linear_amplitude(d, c_max), b0, b1, noisy, out, sum_sq)


@njit(inline="always")
def _near_run(j, xj, yj, rx, ry, order, lo, hi, skip_self, c2, d2s, near, m):
    """Append the receivers ``order[lo:hi]`` within ``sqrt(c2)`` of emitter j; return the new count.

    ``near`` (int) gets the receivers, ``d2s`` (float) their squared distances, from place ``m`` on.
    Branch-free: each receiver is written at place ``m``, which moves on only for one in reach
    (and not the emitter itself when ``skip_self``).
    """
    for q in range(lo, hi):
        i = order[q]
        dx = xj - rx[i]
        dy = yj - ry[i]
        d2 = dx * dx + dy * dy
        d2s[m] = d2
        near[m] = i
        m += 1 if (d2 <= c2 and not (skip_self and i == j)) else 0
    return m


@njit(inline="always")
def _add_near(b0, b1, m, c_max, p, noisy, out, sum_sq, d2s, near):
    """Add one emitter's sound amplitude at the ``m`` receivers ``near[:m]`` (squared distances ``d2s[:m]``).

    The amplitudes first, in a loop that vectorises (eq 4's values, 0 beyond
    ``c_max``: a pair just outside adds +0.0, the same bits as skipping it), then each
    receiver's sums, ``out[i, k] += A`` and, when ``noisy``, ``sum_sq[i, k] += A^2``.
    """
    a0 = p.a0
    alpha = p.alpha
    ambient = p.ambient
    for t in range(m):
        d2s[t] = _sound_within(math.sqrt(d2s[t]), c_max, a0, alpha, ambient)
    for t in range(m):
        _add_term(near[t], d2s[t], b0, b1, noisy, out, sum_sq)


@njit(inline="always")
def _linear_rows(rx, ry, ex, ey, e_on, skip_self, c_max, out, arow):
    """Add every broadcasting emitter's eq 1 terms (noise-free linear signals), one emitter at a time.

    ``arow`` (float [>= n_r]): its first n_r places hold one emitter's amplitudes at every
    receiver (a loop that vectorises), then added to the receivers' sums ``out`` (float [n_r, 2]).
    """
    n_r = rx.shape[0]
    for j in range(ex.shape[0]):
        b0 = e_on[j, 0]
        b1 = e_on[j, 1]
        if not (b0 or b1):
            continue
        xj = ex[j]
        yj = ey[j]
        for i in range(n_r):
            dx = xj - rx[i]
            dy = yj - ry[i]
            d = math.sqrt(dx * dx + dy * dy)
            arow[i] = linear_amplitude(d, c_max) if d <= c_max else 0.0
        if skip_self and j < n_r:
            arow[j] = 0.0   # a robot does not hear itself
        if b0:
            for i in range(n_r):
                out[i, 0] += arow[i]
        if b1:
            for i in range(n_r):
                out[i, 1] += arow[i]


@njit(inline="always")
def _sum_rows(rx, ry, ex, ey, e_on, skip_self, p, noisy, out, sum_sq, rows, emitters):
    """Add every broadcasting emitter's terms of eq 2, its amplitudes at all receivers computed as one row.

    The emitters are taken in index order, as many at a time as ``rows`` (float [>= n_r]) holds
    rows of ``n_r``; ``emitters`` (int [>= that many]) keeps the broadcasting ones' indices.
    Three loops without a branch on the data, each of which LLVM vectorises: the distances of a
    row, the amplitudes of all rows at once (:func:`source_amplitude`'s values, 0 beyond
    ``c_max``: :func:`_sound_within` for the sound model, whose ``exp`` is
    :func:`repatt_ros.core.fast_exp.exp` for that), and each receiver's sums, in emitter order
    (:func:`_add_row`; a receiver out of range, or the emitter itself, adds exactly +0.0, which
    changes no bit of a sum of non-negative terms that starts at +0.0).  ``out`` and ``sum_sq``
    (float [n_r, 2]) start at 0.
    """
    n_r = rx.shape[0]
    n_e = ex.shape[0]
    c_max = p.c_max
    linear = p.signal_model == SIGNAL_LINEAR
    cap = rows.shape[0] // n_r
    for j0 in range(0, n_e, cap):
        m = 0
        for j in range(j0, min(j0 + cap, n_e)):
            if e_on[j, 0] or e_on[j, 1]:
                emitters[m] = j
                xj = ex[j]
                yj = ey[j]
                base = m * n_r
                for i in range(n_r):
                    dx = xj - rx[i]
                    dy = yj - ry[i]
                    rows[base + i] = math.sqrt(dx * dx + dy * dy)
                m += 1
        # the amplitude at min(d, c_max), computed for every receiver, then 0 beyond c_max: no
        # branch around the arithmetic, so that the loop vectorises (the same values in range)
        if linear:
            for q in range(m * n_r):
                d = rows[q]
                a = linear_amplitude(min(d, c_max), c_max)
                rows[q] = a if d <= c_max else 0.0
        else:
            a0 = p.a0
            alpha = p.alpha
            ambient = p.ambient
            for q in range(m * n_r):
                rows[q] = _sound_within(rows[q], c_max, a0, alpha, ambient)
        for t in range(m):
            e = emitters[t]
            base = t * n_r
            if skip_self and e < n_r:
                rows[base + e] = 0.0   # a robot does not hear itself
            if e_on[e, 0]:
                _add_row(rows, base, n_r, 0, noisy, out, sum_sq)
            if e_on[e, 1]:
                _add_row(rows, base, n_r, 1, noisy, out, sum_sq)


@njit(inline="always")
def _any_on(e_on):
    """Return True when some emitter of ``e_on`` (bool [n_e, 2]) broadcasts (Random Walk: none does)."""
    for j in range(e_on.shape[0]):
        if e_on[j, 0] or e_on[j, 1]:
            return True
    return False


@njit(inline="always")
def _min_max(a):
    """(smallest, largest) of the non-empty float array ``a`` (a loop: numpy's reductions allocate)."""
    lo = a[0]
    hi = a[0]
    for v in a:
        if v < lo:
            lo = v
        elif v > hi:
            hi = v
    return lo, hi


@njit(**COMPILED_CALLERS_ONLY)
def _sum_by_emitter(rx, ry, ex, ey, e_on, skip_self, p, out, noisy, ws):
    """Eq 2's sums (literal and linear models), emitter by emitter in index order.

    Each receiver's sum gets its terms in emitter index order, as a loop over the
    emitters per receiver would add them (the same bits).  Below GRID_MIN_RECEIVERS
    receivers the sums take branch-free loops over the receivers, which vectorise (a
    receiver out of range, or the emitter itself, adds exactly +0.0, which changes no bit
    of a sum of non-negative terms that starts at +0.0): one emitter at a time for
    noise-free linear signals, else the rows of many emitters at once (:func:`_sum_rows`).
    With at least GRID_MIN_RECEIVERS receivers the receivers are sorted into square cells of
    side >= ``c_max`` (counting sort) and each emitter visits only the (at most 3 x 3) cells
    within ``c_max`` of it: the cost per receiver stays flat as the swarm grows at a fixed
    density (a grid larger than ``ws`` holds takes the rows instead: the same sums); there the
    linear sums go pair by pair (:func:`_add_run`), the sound model's by batches
    (:func:`_near_run`, :func:`_add_near`).  When ``noisy``, ``ws.sum_sq`` gets the sums of the
    squared amplitudes.  ``ws``: :class:`SoundScratch`; nothing is allocated.
    """
    n_r = rx.shape[0]
    if ws.rows.shape[0] < n_r or ws.near.shape[0] < n_r or ws.order.shape[0] < n_r:
        raise ValueError("SoundScratch too small for the receivers: make it by make_sound_scratch")
    c_max = p.c_max
    c2 = c_max * c_max * (1.0 + 1e-12) + 1e-300
    sum_sq = ws.sum_sq
    for i in range(n_r):
        out[i, 0] = 0.0
        out[i, 1] = 0.0
    if noisy:
        for i in range(n_r):
            sum_sq[i, 0] = 0.0
            sum_sq[i, 1] = 0.0
    if n_r == 0 or not _any_on(e_on):
        return
    grid = n_r >= GRID_MIN_RECEIVERS and math.isfinite(c_max) and c_max > 0.0
    ncx = 0
    ncy = 0
    x0 = 0.0
    y0 = 0.0
    inv = 0.0
    if grid:
        x0, x1 = _min_max(rx)
        y0, y1 = _min_max(ry)
        # cells of side >= c_max, at most about 4 receivers' worth of cells
        side = max(c_max, math.sqrt((x1 - x0) * (y1 - y0) / (4.0 * n_r)))
        inv = 1.0 / side
        ncx = int((x1 - x0) * inv) + 1
        ncy = int((y1 - y0) * inv) + 1
        grid = ncx * ncy <= ws.fill.shape[0]
    order = ws.order
    if not grid:
        if p.signal_model == SIGNAL_LINEAR and not noisy:
            _linear_rows(rx, ry, ex, ey, e_on, skip_self, c_max, out, ws.rows)
            return
        _sum_rows(rx, ry, ex, ey, e_on, skip_self, p, noisy, out, sum_sq, ws.rows, order)
        return
    reach = c_max * inv + 1e-9   # c_max in cells, with a margin for the rounding of the floors
    cell = ws.cell
    start = ws.start
    fill = ws.fill
    for c in range(ncx * ncy + 1):
        start[c] = 0
    for i in range(n_r):
        c = min(int((ry[i] - y0) * inv), ncy - 1) * ncx + min(int((rx[i] - x0) * inv), ncx - 1)
        cell[i] = c
        start[c + 1] += 1
    for c in range(ncx * ncy):
        start[c + 1] += start[c]
        fill[c] = start[c]
    for i in range(n_r):
        order[fill[cell[i]]] = i
        fill[cell[i]] += 1
    linear = p.signal_model == SIGNAL_LINEAR   # pair by pair; the sound model's exp in batches
    for j in range(ex.shape[0]):
        b0 = e_on[j, 0]
        b1 = e_on[j, 1]
        if not (b0 or b1):
            continue
        xj = ex[j]
        yj = ey[j]
        # the cells of the receivers within c_max of the emitter (the floors of its cell
        # coordinate pushed out by c_max on either side)
        gx0 = max(int(math.floor((xj - x0) * inv - reach)), 0)
        gx1 = min(int(math.floor((xj - x0) * inv + reach)), ncx - 1)
        gy0 = max(int(math.floor((yj - y0) * inv - reach)), 0)
        gy1 = min(int(math.floor((yj - y0) * inv + reach)), ncy - 1)
        if not linear:
            m = 0
            for cy in range(gy0, gy1 + 1):
                row = cy * ncx   # the cells gx0..gx1 of a row are one run of ``order``
                if gx0 <= gx1:
                    m = _near_run(j, xj, yj, rx, ry, order, start[row + gx0], start[row + gx1 + 1],
                                  skip_self, c2, ws.rows, ws.near, m)
            _add_near(b0, b1, m, c_max, p, noisy, out, sum_sq, ws.rows, ws.near)
            continue
        for cy in range(gy0, gy1 + 1):
            row = cy * ncx
            if gx0 <= gx1:
                _add_run(j, xj, yj, b0, b1, rx, ry, order, start[row + gx0], start[row + gx1 + 1],
                         skip_self, c_max, c2, noisy, out, sum_sq)


@njit
def sense_intensities(rx, ry, ex, ey, e_on, skip_self, p, rng, out, scratch=None):
    """Eq 2: instantaneous intensity of both signal types at every receiver.

    Arguments (world frame, metres):
        rx, ry:    receiver positions, shape [n_r].
        ex, ey:    emitter positions, shape [n_e].
        e_on:      bool [n_e, 2], emitter j broadcasts type k.
        skip_self: True when receiver i is emitter i (robots hear every robot but themselves).
        p:         CoreParams; rng: numpy Generator (noise draws, see below).
        out:       float [n_r, 2], written: out[i, k] is I_i for type k.
        scratch:   :class:`SoundScratch` for these receivers (:func:`make_sound_scratch`,
                   with a grid of :func:`grid_cells_bound` cells for the receivers' extent),
                   or None: made for this call.

    Linear signals and the literal sound model sum :func:`source_amplitude` over the
    broadcasting emitters within ``c_max`` (in emitter index order, :func:`_sum_by_emitter`);
    with noise (``noise_kind: std``) each reading with a source in range then takes one
    N(0, 1) draw, in receiver then type order (:func:`noisy_total`).  The physical sound
    model reads ``(Ae + sum A0 exp(-alpha d)) * (1 - sigma z)``, with no cut-off, one draw
    per reading; ``noise_kind: bound`` draws per source, in receiver, type, emitter order.
    """
    n_r = rx.shape[0]
    n_e = ex.shape[0]
    physical = p.signal_model != SIGNAL_LINEAR and p.sound_model != SOUND_LITERAL
    if not physical and not (p.noisy and p.noise_kind != NOISE_STD):
        ws = _scratch_for(scratch, rx, ry, p.c_max)
        _sum_by_emitter(rx, ry, ex, ey, e_on, skip_self, p, out, p.noisy, ws)
        if p.noisy:
            sum_sq = ws.sum_sq
            for i in range(n_r):
                for k in range(2):
                    if sum_sq[i, k] > 0.0:
                        out[i, k] = noisy_total(out[i, k], sum_sq[i, k], rng.standard_normal(), p.noise_std)
        return
    for i in range(n_r):
        for k in range(2):
            total = 0.0
            if physical:
                for j in range(n_e):
                    if e_on[j, k] and not (skip_self and j == i):
                        dx = ex[j] - rx[i]
                        dy = ey[j] - ry[i]
                        total += sound_amplitude(math.sqrt(dx * dx + dy * dy), p.a0, p.alpha, 0.0)
                total = p.ambient + total
                if p.noisy:
                    total = noisy_amplitude(total, noise_draw(rng, p.noise_kind), p.noise_std)
            else:
                for j in range(n_e):
                    if e_on[j, k] and not (skip_self and j == i):
                        dx = ex[j] - rx[i]
                        dy = ey[j] - ry[i]
                        d = math.sqrt(dx * dx + dy * dy)
                        if d <= p.c_max:
                            a = source_amplitude(d, p)
                            total += noisy_amplitude(a, noise_draw(rng, p.noise_kind), p.noise_std)
            out[i, k] = total
