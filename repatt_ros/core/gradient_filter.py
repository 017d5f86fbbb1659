"""Averaging filter: the temporal gradient of a noisy reading (SPEC section 1).

A robot keeps the last Q instantaneous readings of each signal type; the
gradient is the mean of the current queue minus the mean of the previous
queue.  With Q = 1 both modes are eq 3, ``dI(t) = I(t) - I(t-1)``.

``block`` (default, [choice]): non-overlapping queues.  Readings 1..Q fill the
first queue, Q+1..2Q the second; when a queue is full the gradient becomes
``mean(queue) - mean(previous queue)`` and is held until the next queue is full.
The first gradient is available after 2Q readings; before that it is 0.

``sliding``: the queue is the last Q readings at every step, so the gradient
``mean(x[t-Q+1..t]) - mean(x[t-Q..t-1]) = (x[t] - x[t-Q]) / Q`` is new every
step, available once Q + 1 readings are in; before that it is 0.

``adjacent``: every step the mean of the last Q readings against the mean of the Q
readings before them, ``mean(x[t-Q+1..t]) - mean(x[t-2Q+1..t-Q])``, available once 2Q
readings are in; before that it is 0.  Each mean sums its Q readings oldest first.
It equals ``block`` at the steps where a block completes and is new at every step.

The queues restart (``filter_reset``) each time a robot enters searching and, with
``signal.filter_restart: search_and_turn``, when each random turn ends
(:func:`repatt_ros.core.policy.controller_step` calls it).

State is one :class:`FilterState` of arrays over robots and the two signal
types, so the same code filters one robot (ROS node, N = 1) or a swarm.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from repatt_ros.core.jit import njit
from repatt_ros.core.options import FILTER_ADJACENT, FILTER_SLIDING


class FilterState(NamedTuple):
    """Per robot i and signal type k (0 repulsion, 1 attraction)."""

    block_sum: np.ndarray   # float [n, 2], sum of the readings of the current block
    fill: np.ndarray        # int [n, 2], readings in the current block (block) / in the ring (sliding:
    #                         <= Q + 1, adjacent: <= 2Q)
    primed: np.ndarray      # bool [n, 2], a previous block exists (block)
    prev_mean: np.ndarray   # float [n, 2], mean of the previous complete block
    gradient: np.ndarray    # float [n, 2], the gradient now (held between blocks)
    ring: np.ndarray        # float [n, 2, 2Q], the last 2Q readings (sliding reads Q + 1 of them)
    ring_pos: np.ndarray    # int [n, 2], where the next reading goes in the ring


def make_filter_state(n: int, queue: int) -> FilterState:
    """Fresh filter for ``n`` robots with queue size ``queue`` (Q >= 1)."""
    if queue < 1:
        raise ValueError(f"queue must be >= 1, got {queue}")
    return FilterState(
        block_sum=np.zeros((n, 2)),
        fill=np.zeros((n, 2), dtype=np.int64),
        primed=np.zeros((n, 2), dtype=np.bool_),
        prev_mean=np.zeros((n, 2)),
        gradient=np.zeros((n, 2)),
        ring=np.zeros((n, 2, 2 * queue)),
        ring_pos=np.zeros((n, 2), dtype=np.int64),
    )


@njit
def filter_reset(f, i):
    """Restart both queues of robot ``i`` (it just entered searching)."""
    for k in range(2):
        f.block_sum[i, k] = 0.0
        f.fill[i, k] = 0
        f.primed[i, k] = False
        f.prev_mean[i, k] = 0.0
        f.gradient[i, k] = 0.0
        f.ring_pos[i, k] = 0


@njit
def filter_update(f, i, k, reading, mode):
    """Add one instantaneous ``reading`` of type ``k`` for robot ``i``; return the gradient now.

    ``mode`` is ``FILTER_BLOCK``, ``FILTER_SLIDING`` or ``FILTER_ADJACENT``
    (:mod:`repatt_ros.core.options`, the ``signal.filter`` code); Q is ``f.ring.shape[2] // 2``.
    """
    size = f.ring.shape[2]
    q = size // 2
    if mode == FILTER_SLIDING or mode == FILTER_ADJACENT:
        pos = f.ring_pos[i, k]
        f.ring[i, k, pos] = reading
        f.ring_pos[i, k] = pos + 1 if pos < size - 1 else 0
        if mode == FILTER_SLIDING:
            if f.fill[i, k] <= q:
                f.fill[i, k] += 1
            if f.fill[i, k] == q + 1:       # x[t - Q], written Q readings ago
                f.gradient[i, k] = (reading - f.ring[i, k, pos - q if pos >= q else pos - q + size]) / q
            return f.gradient[i, k]
        if f.fill[i, k] < size:
            f.fill[i, k] += 1
        if f.fill[i, k] == size:            # the ring holds the last 2Q readings, oldest at pos + 1
            older = 0.0
            newer = 0.0
            for j in range(1, q + 1):
                s = pos + j
                older += f.ring[i, k, s if s < size else s - size]
            for j in range(q + 1, size + 1):
                s = pos + j
                newer += f.ring[i, k, s if s < size else s - size]
            f.gradient[i, k] = newer / q - older / q
        return f.gradient[i, k]
    (f.block_sum[i, k], f.fill[i, k], f.primed[i, k], f.prev_mean[i, k],
     f.gradient[i, k]) = block_step(f.block_sum[i, k], f.fill[i, k], f.primed[i, k], f.prev_mean[i, k],
                                    f.gradient[i, k], reading, q)
    return f.gradient[i, k]


@njit(inline="always")
def block_step(block_sum, fill, primed, prev_mean, gradient, reading, q):
    """One reading into a ``block`` filter of queue size ``q``, on one robot's and type's values.

    Takes and returns ``(block_sum, fill, primed, prev_mean, gradient)`` (the
    :class:`FilterState` fields of one robot and type), so that a caller holding the arrays
    (:func:`repatt_ros.core.policy.controller_step`) passes scalars, not the state tuple: a
    tuple of arrays bound to a compiled call costs a reference-count pair per array.
    """
    block_sum += reading
    c = fill + 1
    if c == q:
        mean = block_sum / q
        if primed:
            gradient = mean - prev_mean
        prev_mean = mean
        primed = True
        block_sum = 0.0
        c = 0
    return block_sum, c, primed, prev_mean, gradient
