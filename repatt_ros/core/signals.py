"""Signal models: what a robot's microphone reads from the speakers around it.

Equations of SPEC section 1 (each exists here once):

* eq 1 :func:`linear_amplitude`  ``A = (C_max - d) / C_max`` for ``d <= C_max``, else 0
* eq 4 :func:`sound_amplitude`   ``A = A0 exp(-alpha d) + Ae``
* eq 5 :func:`noisy_amplitude`   ``A_noisy = A (1 - sigma z)``, ``z ~ N(0, 1)``
  ([choice] ``signal.noise_kind``: ``std``, default; ``bound``: ``z ~ U(-1, 1)``, so the
  factor is ``1 - U(-sigma, sigma)``; :func:`noise_draw`)
* eq 2 :func:`sense_intensities` ``I_i = sum over broadcasting j != i of A_ij``
  (eq 3, the temporal difference, is the Q = 1 case of :mod:`repatt_ros.core.gradient_filter`).

Two signal types, index ``k``: 0 repulsion, 1 attraction (:mod:`repatt_ros.core.options`).
Distances in metres, intensities in the units of the model (dimensionless for eq 1).

The sound model has two readings ([choice] ``signal.sound_model``):

* ``literal`` (default): eq 4 takes the place of eq 1 and nothing else changes;
  every broadcasting source within ``C_max`` adds ``A0 exp(-alpha d) + Ae`` with
  its own noise draw, a source beyond ``C_max`` adds nothing, and a robot with no
  source in range reads exactly 0.
* ``physical``: ambient once per reading, no range cut-off, the noise on the total.

All functions are numba-compilable (see :mod:`repatt_ros.core.jit`) and are called
unchanged by the fast engine, the reference world, the pybullet world node and
the replay tool.
"""
from __future__ import annotations

import math

import numpy as np

from repatt_ros.core.jit import njit
from repatt_ros.core.options import NOISE_STD, SIGNAL_LINEAR, SOUND_LITERAL


@njit(inline="always")
def linear_amplitude(d, c_max):
    """Eq 1: amplitude at distance ``d`` (m) of the idealised linear signal, range ``c_max`` (m)."""
    if d <= c_max:
        return (c_max - d) / c_max
    return 0.0


@njit(inline="always")
def sound_amplitude(d, a0, alpha, ambient):
    """Eq 4: sound intensity at distance ``d`` (m): ``a0 * exp(-alpha * d) + ambient``."""
    return a0 * math.exp(-alpha * d) + ambient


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


@njit
def _receivers_are_emitters(rx, ry, ex, ey):
    """Return True when receiver i sits exactly where emitter i is, for every receiver."""
    if ex.shape[0] < rx.shape[0]:
        return False
    for i in range(rx.shape[0]):
        if rx[i] != ex[i] or ry[i] != ey[i]:
            return False
    return True


@njit
def _sense_swarm_linear(rx, ry, ex, ey, e_on, c_max, out):
    """Noise-free linear model (eq 1) when receiver i is emitter i: the swarm hearing itself.

    The very sums of the general loop of :func:`sense_intensities`, term for term and
    in the same order (so the same bits), computed in branch-free loops over the
    receivers, which vectorise: for each broadcasting emitter in index order, its
    distance and amplitude at every receiver (``ex[j] - rx[i]``, the same expressions),
    then added to the sums of the types it broadcasts, with a term of exactly +0.0
    for a receiver out of range or the emitter itself (adding +0.0 to a sum that
    starts at +0.0 and has no negative term changes no bit).
    """
    n_r = rx.shape[0]
    acc0 = np.zeros(n_r)
    acc1 = np.zeros(n_r)
    arow = np.empty(n_r)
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
        if j < n_r:
            arow[j] = 0.0  # a robot does not hear itself
        if b0:
            for i in range(n_r):
                acc0[i] += arow[i]
        if b1:
            for i in range(n_r):
                acc1[i] += arow[i]
    for i in range(n_r):
        out[i, 0] = acc0[i]
        out[i, 1] = acc1[i]


@njit
def sense_intensities(rx, ry, ex, ey, e_on, skip_self, p, rng, out):
    """Eq 2: instantaneous intensity of both signal types at every receiver.

    Arguments (world frame, metres):
        rx, ry:    receiver positions, shape [n_r].
        ex, ey:    emitter positions, shape [n_e].
        e_on:      bool [n_e, 2], emitter j broadcasts type k.
        skip_self: True when receiver i is emitter i (robots hear every robot but themselves).
        p:         CoreParams; rng: numpy Generator (noise draws of :func:`noise_draw`, in
                   receiver, type, emitter order).
        out:       float [n_r, 2], written: out[i, k] is I_i for type k.

    Linear signals and the literal sound model sum :func:`source_amplitude` over
    broadcasting emitters; the physical sound model reads
    ``(Ae + sum A0 exp(-alpha d)) * (1 - sigma z)``, with no cut-off.
    """
    n_r = rx.shape[0]
    n_e = ex.shape[0]
    physical = p.signal_model != SIGNAL_LINEAR and p.sound_model != SOUND_LITERAL
    if (p.signal_model == SIGNAL_LINEAR and not p.noisy and skip_self
            and _receivers_are_emitters(rx, ry, ex, ey)):
        _sense_swarm_linear(rx, ry, ex, ey, e_on, p.c_max, out)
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
                            if p.noisy:
                                a = noisy_amplitude(a, noise_draw(rng, p.noise_kind), p.noise_std)
                            total += a
            out[i, k] = total
