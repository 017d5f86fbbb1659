"""The step loop's optional parts, compiled only into the kernels of the worlds that use them.

A World field that an option needs is None when the option is off
(:func:`sim_world.engine.kernels.make_world`): ``World.blockers`` without obstacles that hide
targets or stop sound, ``World.claims`` without ``world.target_claims``.  numba compiles one
step loop per World type, and the functions here, called by that loop, compile from the
field's type: for None to nothing, for an array to the option's code.  So the default run's
kernel never compiles the claims search, the blocked sight or the blocked sound (the cold
start: docs/performance.md, "Cold start"), and a run with an option compiles (and caches)
the kernel of its type.  Run from Python (the reference world, tests, ``REPATT_NO_JIT``), the
same test is made on the value; the results are the same.  (The obstacle contacts stay in
every kernel: compiled out of the move, they left the engine at 0.85-0.95 of its speed with
them in; docs/performance.md, "Cold start: the optional parts".)
"""
from __future__ import annotations

from repatt_ros.core.jit import COMPILED_CALLERS_ONLY, njit, overload, types
from sim_world.engine.targets import nearest_target
from sim_world.rules import claims_target, nearest_visible, seen_count, sense_blocked


@njit(**COMPILED_CALLERS_ONLY)
def nearest_claimed(w, p, o_seen, nearest):
    """Run the Global Detector's search with ``world.target_claims`` (:func:`sim_world.rules.claims_target`).

    Robots in index order: each sees the nearest ground target not claimed before it this
    step and, unless processing or full, claims it (hidden by ``alive`` False until the
    loop ends; ``w.claimed`` holds them).  ``o_seen``, ``nearest``: int [n], written.
    """
    claimed = w.claimed
    k = 0
    for i in range(w.px.shape[0]):
        seen, nearest[i] = nearest_target(
            w.tx, w.ty, w.alive, w.cell_start, w.cell_items, w.near_count, w.cell_size,
            w.half_x, w.half_y, w.ncx, w.ncy, w.px[i], w.py[i], p.view_range)
        o_seen[i] = seen_count(seen, p.capacity)
        if nearest[i] >= 0 and claims_target(True, w.processing[i], w.carried[i], p.capacity):
            w.alive[nearest[i]] = False
            claimed[k] = nearest[i]
            k += 1
    for j in range(k):                    # back on the ground for the rest of the step
        w.alive[claimed[j]] = True


@njit(**COMPILED_CALLERS_ONLY)
def nearest_unhidden(w, p, o_seen, nearest):
    """Run the targets' search with ``world.obstacles_block_sight`` (:func:`sim_world.rules.nearest_visible`).

    Every ground target within V_r that no obstacle hides (no grid: the option costs a
    look at each target per robot); with ``world.target_claims`` the robots claim as in
    :func:`nearest_claimed`.
    """
    claimed = w.claimed
    k = 0
    for i in range(w.px.shape[0]):
        seen, nearest[i] = nearest_visible(w.tx, w.ty, w.alive, w.px[i], w.py[i], p.view_range, w.blockers)
        o_seen[i] = seen_count(seen, p.capacity)
        claims = p.target_claims and claims_target(True, w.processing[i], w.carried[i], p.capacity)
        if claims and nearest[i] >= 0:
            w.alive[nearest[i]] = False
            claimed[k] = nearest[i]
            k += 1
    for j in range(k):                    # back on the ground for the rest of the step
        w.alive[claimed[j]] = True


def claims_search(w, p, o_seen, nearest, claims):
    """Run :func:`nearest_claimed` (``claims``: ``World.claims``, an array); for None, nothing."""
    if claims is not None:
        nearest_claimed(w, p, o_seen, nearest)


def unhidden_search(w, p, o_seen, nearest, blockers):
    """Run :func:`nearest_unhidden` (``blockers``: ``World.blockers``, an array); for None, nothing."""
    if blockers is not None:
        nearest_unhidden(w, p, o_seen, nearest)


def blocked_sound(rx, ry, ex, ey, e_on, skip_self, p, rng, out, blockers):
    """Run :func:`sim_world.rules.sense_blocked` (``blockers`` an array); compiled for None, nothing."""
    if blockers is not None:
        sense_blocked(rx, ry, ex, ey, e_on, skip_self, p, rng, out, blockers)


if overload is not None:  # pragma: no branch - depends on the install
    @overload(claims_search, inline="always")
    def _claims_search_compiled(w, p, o_seen, nearest, claims):
        if isinstance(claims, types.NoneType):
            return lambda w, p, o_seen, nearest, claims: None
        return lambda w, p, o_seen, nearest, claims: nearest_claimed(w, p, o_seen, nearest)

    @overload(unhidden_search, inline="always")
    def _unhidden_search_compiled(w, p, o_seen, nearest, blockers):
        if isinstance(blockers, types.NoneType):
            return lambda w, p, o_seen, nearest, blockers: None
        return lambda w, p, o_seen, nearest, blockers: nearest_unhidden(w, p, o_seen, nearest)

    @overload(blocked_sound, inline="always")
    def _blocked_sound_compiled(rx, ry, ex, ey, e_on, skip_self, p, rng, out, blockers):
        if isinstance(blockers, types.NoneType):
            return lambda rx, ry, ex, ey, e_on, skip_self, p, rng, out, blockers: None
        return lambda rx, ry, ex, ey, e_on, skip_self, p, rng, out, blockers: sense_blocked(
            rx, ry, ex, ey, e_on, skip_self, p, rng, out, blockers)
