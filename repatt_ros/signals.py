"""Signal models: what a robot's microphone reads from the speakers around it.

Equations of SPEC section 1 (each exists here once):

* eq 1 :func:`linear_amplitude`  ``A = (C_max - d) / C_max`` for ``d <= C_max``, else 0
* eq 4 :func:`sound_amplitude`   ``A = A0 exp(-alpha d) + Ae``
* eq 5 :func:`noisy_amplitude`   ``A_noisy = A (1 - sigma z)``, ``z ~ N(0, 1)``
* eq 2 :func:`sense_intensities` ``I_i = sum over broadcasting j != i of A_ij``
  (eq 3, the temporal difference, is the Q = 1 case of :mod:`repatt_ros.gradient_filter`).

Two signal types, index ``k``: 0 repulsion, 1 attraction.  Distances in metres,
intensities in the units of the model (dimensionless for eq 1).

The sound model has two readings ([choice] ``signal.sound_model``):

* ``literal`` (default): eq 4 takes the place of eq 1 and nothing else changes;
  every broadcasting source within ``C_max`` adds ``A0 exp(-alpha d) + Ae`` with
  its own noise draw, a source beyond ``C_max`` adds nothing, and a robot with no
  source in range reads exactly 0.
* ``physical``: ambient once per reading, no range cut-off, the noise on the total.

All functions are numba-compilable (see :mod:`repatt_ros.jit`) and are called
unchanged by the fast engine, the reference world, the pybullet world node and
the replay tool.
"""
from __future__ import annotations

import math

import numpy as np

from repatt_ros.jit import njit

REPULSION = 0
ATTRACTION = 1

_LINEAR = 0
_LITERAL = 0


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
    """Eq 5: multiplicative noise, ``amplitude * (1 - noise_std * z)`` with ``z`` a standard normal draw."""
    return amplitude * (1.0 - noise_std * z)


@njit(inline="always")
def source_amplitude(d, p):
    """Noise-free amplitude one broadcasting source at ``d`` metres adds (literal model).

    Eq 1 for the linear model, eq 4 for sound; 0 beyond ``p.c_max``.  ``p`` is
    :class:`repatt_ros.params.CoreParams`.
    """
    if d > p.c_max:
        return 0.0
    if p.signal_model == _LINEAR:
        return linear_amplitude(d, p.c_max)
    return sound_amplitude(d, p.a0, p.alpha, p.ambient)


@njit
def _receivers_are_emitters(rx, ry, ex, ey):
    """True when receiver i sits exactly where emitter i is, for every receiver."""
    if ex.shape[0] < rx.shape[0]:
        return False
    for i in range(rx.shape[0]):
        if rx[i] != ex[i] or ry[i] != ey[i]:
            return False
    return True


@njit
def _sense_swarm(rx, ry, ex, ey, e_on, p, rng, out):
    """Literal / linear model when receiver i is emitter i (the swarm hearing itself).

    The same sums as the general loop of :func:`sense_intensities`, term for term
    and in the same order (so bit-identical, noise draws included), but each
    distance and noise-free amplitude is computed once per pair: only broadcasting
    emitters are visited, and the amplitude robot i hears from a broadcasting robot
    j < i is the one robot j heard from i when i broadcasts too (d_ij == d_ji
    exactly, as ``a - b == -(b - a)`` in floating point).
    """
    n_r = rx.shape[0]
    n_e = ex.shape[0]
    c_max = p.c_max
    linear = p.signal_model == _LINEAR
    noisy = p.noisy
    sigma = p.noise_std
    a0 = p.a0
    alpha = p.alpha
    ambient = p.ambient
    on = np.empty(n_e, dtype=np.int64)      # broadcasting emitters (either type), in index order
    on0 = np.empty(n_e, dtype=np.bool_)     # ... and whether each broadcasts type 0 / type 1
    on1 = np.empty(n_e, dtype=np.bool_)
    slot = np.full(n_r, -1, dtype=np.int64)  # robot i's place in ``on``, -1 when silent
    n_on = 0
    for j in range(n_e):
        b0 = e_on[j, 0]
        b1 = e_on[j, 1]
        if b0 or b1:
            on[n_on] = j
            on0[n_on] = b0
            on1[n_on] = b1
            if j < n_r:
                slot[j] = n_on
            n_on += 1
    amp = np.zeros((n_r, max(n_on, 1)))        # amp[i, q]: emitter on[q] heard by receiver i
    hit = np.zeros((n_r, max(n_on, 1)), dtype=np.bool_)  # ... within c_max
    for i in range(n_r):
        si = slot[i]
        xi = rx[i]
        yi = ry[i]
        for q in range(n_on):
            j = on[q]
            if j == i:
                continue
            if j < i and si >= 0:  # j < n_r: computed when j heard i
                amp[i, q] = amp[j, si]
                hit[i, q] = hit[j, si]
                continue
            dx = ex[j] - xi
            dy = ey[j] - yi
            d = math.sqrt(dx * dx + dy * dy)
            if d <= c_max:
                hit[i, q] = True
                if linear:
                    amp[i, q] = linear_amplitude(d, c_max)
                else:
                    amp[i, q] = sound_amplitude(d, a0, alpha, ambient)
        if noisy:
            total = 0.0
            for q in range(n_on):
                if on0[q] and hit[i, q] and on[q] != i:
                    total += noisy_amplitude(amp[i, q], rng.standard_normal(), sigma)
            out[i, 0] = total
            total = 0.0
            for q in range(n_on):
                if on1[q] and hit[i, q] and on[q] != i:
                    total += noisy_amplitude(amp[i, q], rng.standard_normal(), sigma)
            out[i, 1] = total
        else:
            t0 = 0.0
            t1 = 0.0
            for q in range(n_on):
                if hit[i, q] and on[q] != i:
                    if on0[q]:
                        t0 += amp[i, q]
                    if on1[q]:
                        t1 += amp[i, q]
            out[i, 0] = t0
            out[i, 1] = t1


@njit
def sense_intensities(rx, ry, ex, ey, e_on, skip_self, p, rng, out):
    """Eq 2: instantaneous intensity of both signal types at every receiver.

    Arguments (world frame, metres):
        rx, ry:    receiver positions, shape [n_r].
        ex, ey:    emitter positions, shape [n_e].
        e_on:      bool [n_e, 2], emitter j broadcasts type k.
        skip_self: True when receiver i is emitter i (robots hear every robot but themselves).
        p:         CoreParams; rng: numpy Generator (noise draws, in receiver, type, emitter order).
        out:       float [n_r, 2], written: out[i, k] is I_i for type k.

    Linear signals and the literal sound model sum :func:`source_amplitude` over
    broadcasting emitters; the physical sound model reads
    ``(Ae + sum A0 exp(-alpha d)) * (1 - sigma z)``, with no cut-off.
    """
    n_r = rx.shape[0]
    n_e = ex.shape[0]
    physical = p.signal_model != _LINEAR and p.sound_model != _LITERAL
    if not physical and skip_self and _receivers_are_emitters(rx, ry, ex, ey):
        _sense_swarm(rx, ry, ex, ey, e_on, p, rng, out)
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
                    total = noisy_amplitude(total, rng.standard_normal(), p.noise_std)
            else:
                for j in range(n_e):
                    if e_on[j, k] and not (skip_self and j == i):
                        dx = ex[j] - rx[i]
                        dy = ey[j] - ry[i]
                        d = math.sqrt(dx * dx + dy * dy)
                        if d <= p.c_max:
                            a = source_amplitude(d, p)
                            if p.noisy:
                                a = noisy_amplitude(a, rng.standard_normal(), p.noise_std)
                            total += a
            out[i, k] = total
