"""The fast headless engine: a 2-D kinematic foraging world, JIT-compiled.

Each control step (``p.dt`` = 0.025 s at 40 Hz), in this order:

1. **observe** (:func:`observe`): poses, the microphone readings of every robot
   from the speakers of the previous step (:func:`repatt_ros.signals.sense_intensities`,
   positions at the start of the step), bumps of the previous move, ground targets
   within V_r (a uniform grid of cells of side >= V_r; all ground targets for the
   Global Detector), load and processing flags;
2. **decide**: :func:`repatt_ros.policy.controller_step`, the controller the ROS
   node runs;
3. **requests** (:func:`apply_requests`): pick-ups (the nearest ground target
   within the robot's radius leaves the ground), finished pick-ups (into the load),
   deposits (at the nest: the load is delivered);
4. **move** (:func:`move`): robots in index order rotate by ``angular * dt`` and
   then advance ``linear * dt`` along the new heading; a move that would press into
   a wall, the nest (unless homing), an obstacle disc or a robot already placed this
   step (closer than the contact distance *and* closer than before) is refused and
   the robot reports a bump with the obstacle's outward normal.

The world is differential-drive kinematics with no slip; robots are discs of
radius ``p.radius``; targets are points.  Randomness: one ``numpy.random.Generator``
per run, drawn in the fixed order noise (receivers, types, emitters) then the
controller's draws (robot order); numba's Generator gives the very same numbers
as numpy's, so :mod:`sim_world.reference` reproduces a run exactly.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from repatt_ros.jit import njit
from repatt_ros.policy import HOMING, controller_step, wrap_angle
from repatt_ros.signals import sense_intensities

# indices of World.counters
C_STEP = 0        # control steps done
C_DELIVERED = 1   # targets deposited at the nest
C_GROUND = 2      # targets on the ground
C_EVENTS = 3      # deposit events recorded
C_GOAL_STEP = 4   # step at whose end the goal was reached (-1: not yet)

CONTACT_EPS = 1e-9  # m, slack of the touching tests


class World(NamedTuple):
    """Mutable world state (arrays; the scalars are 0-d-free floats)."""

    half_x: float
    half_y: float
    nest_radius: float
    px: np.ndarray           # float [n], m
    py: np.ndarray           # float [n], m
    heading: np.ndarray      # float [n], rad
    carried: np.ndarray      # int [n]
    processing: np.ndarray   # bool [n]
    bumped: np.ndarray       # bool [n]
    bump_normal: np.ndarray  # float [n], rad
    tx: np.ndarray           # float [m], m
    ty: np.ndarray           # float [m], m
    alive: np.ndarray        # bool [m], target on the ground
    cell_size: float         # m
    ncx: int
    ncy: int
    cell_start: np.ndarray   # int [ncx * ncy + 1], CSR offsets into cell_items
    cell_items: np.ndarray   # int [m], target indices sorted by cell
    near_count: np.ndarray   # int [ncx * ncy], ground targets in the 3 x 3 cells around each cell
    obstacles: np.ndarray    # float [o, 3], discs x, y, radius (nest excluded)
    ex: np.ndarray           # float [n + s], emitter positions (robots, then static sources)
    ey: np.ndarray           # float [n + s]
    e_on: np.ndarray         # bool [n + s, 2]
    counters: np.ndarray     # int [5], see C_*
    ev_time: np.ndarray      # float [m + 1], s, time of each deposit event
    ev_delivered: np.ndarray  # int [m + 1], delivered count after it


def make_world(scn, p):
    """World for a :class:`sim_world.scenario.Scenario` and CoreParams ``p``."""
    n = scn.n_robots
    t = scn.targets
    m = len(t)
    extent = 2.0 * max(scn.half_x, scn.half_y)
    cell = max(p.view_range, p.radius) if math.isfinite(p.view_range) else extent
    cell = min(max(cell, 1e-3), extent)
    ncx = max(1, int(math.ceil(2.0 * scn.half_x / cell)))
    ncy = max(1, int(math.ceil(2.0 * scn.half_y / cell)))
    if m:
        cx = np.clip(((t[:, 0] + scn.half_x) / cell).astype(np.int64), 0, ncx - 1)
        cy = np.clip(((t[:, 1] + scn.half_y) / cell).astype(np.int64), 0, ncy - 1)
        cid = cy * ncx + cx
        order = np.argsort(cid, kind="stable").astype(np.int64)
        counts = np.bincount(cid, minlength=ncx * ncy)
    else:
        order = np.zeros(0, dtype=np.int64)
        counts = np.zeros(ncx * ncy, dtype=np.int64)
    start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    grid = counts.reshape(ncy, ncx)
    padded = np.pad(grid, 1)
    near = sum(padded[1 + dy:1 + dy + ncy, 1 + dx:1 + dx + ncx]
               for dy in (-1, 0, 1) for dx in (-1, 0, 1)).reshape(-1).astype(np.int64)
    s = len(scn.sources)
    e_on = np.zeros((n + s, 2), dtype=np.bool_)
    ex = np.zeros(n + s)
    ey = np.zeros(n + s)
    for q in range(s):
        ex[n + q], ey[n + q] = scn.sources[q, 0], scn.sources[q, 1]
        e_on[n + q, int(scn.sources[q, 2])] = True
    counters = np.zeros(5, dtype=np.int64)
    counters[C_GROUND] = m
    counters[C_GOAL_STEP] = -1
    return World(
        half_x=float(scn.half_x), half_y=float(scn.half_y), nest_radius=float(scn.nest_radius),
        px=scn.robot_x.astype(float).copy(), py=scn.robot_y.astype(float).copy(),
        heading=scn.robot_heading.astype(float).copy(),
        carried=np.zeros(n, dtype=np.int64), processing=np.zeros(n, dtype=np.bool_),
        bumped=np.zeros(n, dtype=np.bool_), bump_normal=np.zeros(n),
        tx=t[:, 0].astype(float).copy() if m else np.zeros(0),
        ty=t[:, 1].astype(float).copy() if m else np.zeros(0),
        alive=np.ones(m, dtype=np.bool_), cell_size=float(cell), ncx=ncx, ncy=ncy,
        cell_start=start, cell_items=order, near_count=near,
        obstacles=np.asarray(scn.obstacle_xyr, dtype=float).reshape(-1, 3),
        ex=ex, ey=ey, e_on=e_on, counters=counters,
        ev_time=np.zeros(m + 1), ev_delivered=np.zeros(m + 1, dtype=np.int64),
    )


@njit
def _nearest_target(tx, ty, alive, cell_start, cell_items, near_count, cs, hx, hy, ncx, ncy,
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
def _take_target(w, t):
    """Target ``t`` leaves the ground."""
    w.alive[t] = False
    w.counters[C_GROUND] -= 1
    cx = min(max(int((w.tx[t] + w.half_x) / w.cell_size), 0), w.ncx - 1)
    cy = min(max(int((w.ty[t] + w.half_y) / w.cell_size), 0), w.ncy - 1)
    for gy in range(max(cy - 1, 0), min(cy + 2, w.ncy)):
        for gx in range(max(cx - 1, 0), min(cx + 2, w.ncx)):
            w.near_count[gy * w.ncx + gx] -= 1


@njit
def observe(w, obs, p, rng):
    """Fill ``obs`` from the world at the start of a step (see the module docstring)."""
    n = w.px.shape[0]
    tx, ty, alive = w.tx, w.ty, w.alive
    start, items, near = w.cell_start, w.cell_items, w.near_count
    cs, hx, hy, ncx, ncy = w.cell_size, w.half_x, w.half_y, w.ncx, w.ncy
    for i in range(n):
        obs.x[i] = w.px[i]
        obs.y[i] = w.py[i]
        obs.heading[i] = w.heading[i]
        w.ex[i] = w.px[i]
        w.ey[i] = w.py[i]
        obs.bumped[i] = w.bumped[i]
        obs.bump_normal[i] = w.bump_normal[i]
        obs.carried[i] = w.carried[i]
        obs.processing[i] = w.processing[i]
        count, best = _nearest_target(tx, ty, alive, start, items, near, cs, hx, hy, ncx, ncy,
                                      w.px[i], w.py[i], p.view_range)
        obs.n_seen[i] = count
        if best >= 0:
            obs.target_x[i] = w.tx[best]
            obs.target_y[i] = w.ty[best]
    sense_intensities(w.px, w.py, w.ex, w.ey, w.e_on, True, p, rng, obs.intensity)


@njit
def apply_requests(w, cmd, p):
    """Pick-ups, finished pick-ups and deposits of this step, in robot order."""
    n = w.px.shape[0]
    for i in range(n):
        if cmd.pickup[i] and not w.processing[i]:
            count, best = _nearest_target(w.tx, w.ty, w.alive, w.cell_start, w.cell_items,
                                          w.near_count, w.cell_size, w.half_x, w.half_y,
                                          w.ncx, w.ncy, w.px[i], w.py[i], p.radius + CONTACT_EPS)
            if best >= 0:
                _take_target(w, best)
                w.processing[i] = True
        if cmd.finish_pickup[i] and w.processing[i]:
            w.processing[i] = False
            w.carried[i] += 1
        if cmd.deposit[i] and w.carried[i] > 0:
            d2 = w.px[i] * w.px[i] + w.py[i] * w.py[i]
            reach = w.nest_radius + p.radius + CONTACT_EPS
            if d2 <= reach * reach:
                w.counters[C_DELIVERED] += w.carried[i]
                w.carried[i] = 0
                e = w.counters[C_EVENTS]
                w.ev_time[e] = (w.counters[C_STEP] + 1) * p.dt
                w.ev_delivered[e] = w.counters[C_DELIVERED]
                w.counters[C_EVENTS] = e + 1
        w.e_on[i, 0] = cmd.speaker[i, 0]
        w.e_on[i, 1] = cmd.speaker[i, 1]


@njit
def move(w, cmd, p):
    """Integrate the commands for one step; refused moves become bumps (module docstring)."""
    n = w.px.shape[0]
    r = p.radius
    contact2 = (2.0 * r) * (2.0 * r)
    for i in range(n):
        w.bumped[i] = False
        h = wrap_angle(w.heading[i] + cmd.angular[i] * p.dt)
        w.heading[i] = h
        step = cmd.linear[i] * p.dt
        if step == 0.0:
            continue
        x = w.px[i]
        y = w.py[i]
        nx = x + step * math.cos(h)
        ny = y + step * math.sin(h)
        blocked = False
        normal = 0.0
        if nx > w.half_x - r and nx > x:
            blocked, normal = True, math.pi
        elif nx < -w.half_x + r and nx < x:
            blocked, normal = True, 0.0
        elif ny > w.half_y - r and ny > y:
            blocked, normal = True, -0.5 * math.pi
        elif ny < -w.half_y + r and ny < y:
            blocked, normal = True, 0.5 * math.pi
        if not blocked and w.nest_radius > 0.0 and cmd.state[i] != HOMING:
            reach = w.nest_radius + r
            d2_new = nx * nx + ny * ny
            if d2_new < reach * reach and d2_new < x * x + y * y:
                blocked, normal = True, math.atan2(y, x)
        if not blocked:
            for o in range(w.obstacles.shape[0]):
                ox = w.obstacles[o, 0]
                oy = w.obstacles[o, 1]
                reach = w.obstacles[o, 2] + r
                d2_new = (nx - ox) * (nx - ox) + (ny - oy) * (ny - oy)
                if d2_new < reach * reach and d2_new < (x - ox) * (x - ox) + (y - oy) * (y - oy):
                    blocked, normal = True, math.atan2(y - oy, x - ox)
                    break
        if not blocked:
            for j in range(n):
                if j == i:
                    continue
                dxn = nx - w.px[j]
                dyn = ny - w.py[j]
                d2_new = dxn * dxn + dyn * dyn
                if d2_new < contact2:
                    dxo = x - w.px[j]
                    dyo = y - w.py[j]
                    if d2_new < dxo * dxo + dyo * dyo:
                        blocked, normal = True, math.atan2(dyo, dxo)
                        break
        if blocked:
            w.bumped[i] = True
            w.bump_normal[i] = normal
        else:
            w.px[i] = nx
            w.py[i] = ny


@njit
def advance(w, s, obs, cmd, p, rng, stop_step, goal_count):
    """Run control steps until ``stop_step`` or until ``goal_count`` targets are delivered."""
    while w.counters[C_STEP] < stop_step:
        observe(w, obs, p, rng)
        controller_step(s, obs, cmd, p, rng)
        apply_requests(w, cmd, p)
        move(w, cmd, p)
        w.counters[C_STEP] += 1
        if w.counters[C_DELIVERED] >= goal_count:
            if w.counters[C_GOAL_STEP] < 0:
                w.counters[C_GOAL_STEP] = w.counters[C_STEP]
            break
