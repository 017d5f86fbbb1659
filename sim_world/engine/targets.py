"""Target search of the fast engine: which ground targets a robot sees, and the nearest one.

Targets are points (world frame, m) bucketed into square cells over the arena
(:func:`bucket`): a coarse grid of cells of side >= V_r whose ``near_count`` answers "no
target near" in one look-up, and a fine grid (a sixth of that side) scanned row by row
(:func:`nearest_fine`); :func:`nearest_target` is the plain search over the coarse cells
(also the Global Detector's, with an infinite radius).  The step's search
(:func:`nearest_fine_skipping`) gives a robot that sees nothing a clearance, a distance
it may drive blind without a search, exact because targets only ever leave the ground.
Used by :mod:`sim_world.engine.kernels`.
"""
from __future__ import annotations

import math

import numpy as np

from repatt_ros.core.jit import njit

SEARCH_SLACK = 1e-6  # m, the searches visit a cell when it may hold a target this much beyond the radius


def bucket(t, half_x, half_y, cell):
    """Targets float [m, 2] sorted into square cells of side ``cell`` (m) over the arena.

    Returns ``(ncx, ncy, order, start)``: the grid size, the target indices sorted by
    cell (stable) and the CSR offsets, int [ncx * ncy + 1], of each cell's run in ``order``.
    """
    ncx = max(1, int(math.ceil(2.0 * half_x / cell)))
    ncy = max(1, int(math.ceil(2.0 * half_y / cell)))
    if len(t):
        cx = np.clip(((t[:, 0] + half_x) / cell).astype(np.int64), 0, ncx - 1)
        cy = np.clip(((t[:, 1] + half_y) / cell).astype(np.int64), 0, ncy - 1)
        cid = cy * ncx + cx
        order = np.argsort(cid, kind="stable").astype(np.int64)
        counts = np.bincount(cid, minlength=ncx * ncy)
    else:
        order = np.zeros(0, dtype=np.int64)
        counts = np.zeros(ncx * ncy, dtype=np.int64)
    return ncx, ncy, order, np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)


@njit
def nearest_target(tx, ty, alive, cell_start, cell_items, near_count, cs, hx, hy, ncx, ncy,
                   x, y, radius):
    """(count of ground targets within ``radius`` of (x, y), index of the nearest or -1).

    ``radius`` must be <= the cell side ``cs`` (or infinite: every ground target
    counts).  ``near_count[c]`` holds the ground targets in the 3 x 3 block of cells
    around cell c, so a robot far from every target answers after one look-up.
    Ties go to the lower target index.  Arrays are passed one by one: unpacking the
    World tuple per robot costs more than the search.
    """
    count = 0
    best = -1
    best_d2 = math.inf
    if not math.isfinite(radius):
        for t in range(tx.shape[0]):
            if alive[t]:
                dx = tx[t] - x
                dy = ty[t] - y
                d2 = dx * dx + dy * dy
                count += 1
                if d2 < best_d2:
                    best_d2 = d2
                    best = t
        return count, best
    cx = min(max(int((x + hx) / cs), 0), ncx - 1)
    cy = min(max(int((y + hy) / cs), 0), ncy - 1)
    if near_count[cy * ncx + cx] == 0:
        return 0, -1
    r2 = radius * radius
    for gy in range(max(cy - 1, 0), min(cy + 2, ncy)):
        for gx in range(max(cx - 1, 0), min(cx + 2, ncx)):
            c = gy * ncx + gx
            for q in range(cell_start[c], cell_start[c + 1]):
                t = cell_items[q]
                if not alive[t]:
                    continue
                dx = tx[t] - x
                dy = ty[t] - y
                d2 = dx * dx + dy * dy
                if d2 <= r2:
                    count += 1
                    if d2 < best_d2 or (d2 == best_d2 and t < best):
                        best_d2 = d2
                        best = t
    return count, best


@njit
def nearest_fine(fx, fy, fid, fstart, near_count, cs, fs, hx, hy, ncx, ncy, fncx, fncy,
                 xs, ys, radius, enough, count, best):
    """:func:`nearest_target` for every point (xs[i], ys[i]) at once, on the fine grid.

    Writes ``best[i]`` (the nearest ground target within ``radius``, finite and <= ``cs``;
    ties to the lower target index; -1 when none), the same answer as
    :func:`nearest_target`, and ``count[i]``: the ground targets within ``radius``,
    counted up to ``enough`` (``min(count, enough)``: the controller only compares the
    count with 0 and c_m, :func:`sim_world.rules.seen_count`).

    A point far from every target answers after the coarse ``near_count`` look-up.
    Otherwise the rows of fine cells a disc of ``radius`` (plus SEARCH_SLACK) touches are
    visited from the point's row outwards; in each, the slots of the cells the disc
    touches are scanned as one run (a row's cells are consecutive slots).  Once
    ``enough`` targets are counted, the disc shrinks to the nearest distance so far: rows
    and cells beyond it are not visited.  Taken targets stay in their slots at infinity,
    so they are never within reach.  One call for all points: a call per robot, with
    its reference counting of the array arguments, costs more than the search.
    """
    r2 = radius * radius
    reach = radius + SEARCH_SLACK
    inv = 1.0 / fs   # cell ranges by a product: they are padded by SEARCH_SLACK, far beyond its rounding
    for i in range(xs.shape[0]):
        n_in, b = _search_fine(fx, fy, fid, fstart, near_count, cs, fs, hx, hy, ncx, ncy, fncx, fncy,
                               xs[i], ys[i], r2, reach, inv, enough)
        count[i] = min(n_in, enough)
        best[i] = b


@njit(inline="always")
def _search_fine(fx, fy, fid, fstart, near_count, cs, fs, hx, hy, ncx, ncy, fncx, fncy,
                 x, y, r2, reach, inv, enough):
    """Search of :func:`nearest_fine` for one point (x, y): (targets counted, nearest or -1).

    ``r2`` is the radius squared, ``reach`` the radius plus SEARCH_SLACK, ``inv`` 1 / fs;
    the count stops growing the disc's reach once ``enough`` are found.
    """
    n_in = 0
    b = -1
    cx = min(max(int((x + hx) / cs), 0), ncx - 1)
    cy = min(max(int((y + hy) / cs), 0), ncy - 1)
    if near_count[cy * ncx + cx] > 0:
        best_d2 = math.inf
        gy0 = min(max(int((y - reach + hy) * inv), 0), fncy - 1)
        gy1 = min(max(int((y + reach + hy) * inv), 0), fncy - 1)
        gyc = min(max(int((y + hy) * inv), 0), fncy - 1)
        span = max(gyc - gy0, gy1 - gyc)
        for step in range(2 * span + 1):
            off = (step + 1) // 2
            gy = gyc + off if step % 2 == 1 else gyc - off
            if gy < gy0 or gy > gy1:
                continue
            lo = gy * fs - hy
            gap = 0.0
            if y < lo:
                gap = lo - y
            elif y > lo + fs:
                gap = y - (lo + fs)
            gap = max(gap - SEARCH_SLACK, 0.0)
            lim = reach
            if n_in >= enough:
                if gap * gap > best_d2:
                    continue      # every target of this row is farther than the nearest so far
                lim = min(reach, math.sqrt(best_d2) + SEARCH_SLACK)
            half = math.sqrt(max(lim * lim - gap * gap, 0.0)) + SEARCH_SLACK
            gx0 = min(max(int((x - half + hx) * inv), 0), fncx - 1)
            gx1 = min(max(int((x + half + hx) * inv), 0), fncx - 1)
            row = gy * fncx
            for q in range(fstart[row + gx0], fstart[row + gx1 + 1]):
                dx = fx[q] - x
                dy = fy[q] - y
                d2 = dx * dx + dy * dy
                if d2 <= r2:
                    n_in += 1
                    t = fid[q]
                    if d2 < best_d2 or (d2 == best_d2 and t < b):
                        best_d2 = d2
                        b = t
    return n_in, b


@njit(inline="always")
def block_reach2(x, y, cx, cy, side, hx, hy):
    """Return the squared distance (m^2) from (x, y) beyond which lies all outside its 3 x 3 cells.

    (x, y) is in cell (cx, cy) of a grid of square cells of ``side`` m whose corner is
    (-hx, -hy); anything outside the 3 x 3 block of cells around it is farther than a cell
    side plus the point's gap to its own cell's edges.  The target search's clearance
    (:func:`_clearance`) and the contact scan's room (``kernels._room``) both stand on it.
    """
    x0 = cx * side - hx
    y0 = cy * side - hy
    gap = min(min(x - x0, x0 + side - x), min(y - y0, y0 + side - y))
    return (side + max(gap, 0.0)) ** 2


@njit(inline="always")
def _clearance(tx, ty, alive, cell_start, cell_items, near_count, cs, hx, hy, ncx, ncy, x, y):
    """Return a lower bound (m) on the distance from (x, y) to every ground target.

    Targets outside the 3 x 3 block of coarse cells around the point's cell are farther
    than :func:`block_reach2` says; those inside (``near_count``
    says whether there are any) are measured.  SEARCH_SLACK below the exact figure, so
    the rounding of the cells and of the distances cannot make it too large.
    """
    cx = min(max(int((x + hx) / cs), 0), ncx - 1)
    cy = min(max(int((y + hy) / cs), 0), ncy - 1)
    low2 = block_reach2(x, y, cx, cy, cs, hx, hy)
    if near_count[cy * ncx + cx] > 0:
        for gy in range(max(cy - 1, 0), min(cy + 2, ncy)):
            for gx in range(max(cx - 1, 0), min(cx + 2, ncx)):
                c = gy * ncx + gx
                for q in range(cell_start[c], cell_start[c + 1]):
                    t = cell_items[q]
                    if alive[t]:
                        dx = tx[t] - x
                        dy = ty[t] - y
                        low2 = min(low2, dx * dx + dy * dy)
    return math.sqrt(low2) - SEARCH_SLACK


@njit
def nearest_fine_skipping(fx, fy, fid, fstart, near_count, cs, fs, hx, hy, ncx, ncy, fncx, fncy,
                          xs, ys, radius, enough, count, best,
                          tx, ty, alive, cell_start, cell_items, clear_x, clear_y, clear2):
    """:func:`nearest_fine` (the same ``count`` and ``best``) that skips points known to see nothing.

    A point whose search finds no target within ``radius`` gets a clearance
    (:func:`_clearance`, a lower bound on its distance to every ground target): while it
    stays closer than ``clearance - radius - SEARCH_SLACK`` (m) to where it was then,
    ``(clear_x[i], clear_y[i])``, no target can be within ``radius`` and it answers
    "none" without a search.  ``clear2[i]`` float [n] holds that distance squared (< 0:
    search).  Targets only ever leave the ground, so a clearance never runs out but by
    the point's own move.  The caller keeps the three arrays from step to step; a point
    moved by anything but a step must have ``clear2[i]`` set below 0.
    """
    r2 = radius * radius
    reach = radius + SEARCH_SLACK
    inv = 1.0 / fs
    for i in range(xs.shape[0]):
        x = xs[i]
        y = ys[i]
        dx = x - clear_x[i]
        dy = y - clear_y[i]
        if dx * dx + dy * dy < clear2[i]:
            count[i] = 0
            best[i] = -1
            continue
        n_in, b = _search_fine(fx, fy, fid, fstart, near_count, cs, fs, hx, hy, ncx, ncy, fncx, fncy,
                               x, y, r2, reach, inv, enough)
        count[i] = min(n_in, enough)
        best[i] = b
        clear2[i] = -1.0
        if n_in == 0:
            free = _clearance(tx, ty, alive, cell_start, cell_items, near_count, cs, hx, hy, ncx, ncy,
                              x, y) - reach - SEARCH_SLACK
            if free > 0.0:
                clear_x[i] = x
                clear_y[i] = y
                clear2[i] = free * free
