"""The fast headless engine: a 2-D kinematic foraging world, JIT-compiled.

Each control step (``p.dt`` = 0.025 s at 40 Hz), in this order:

1. **observe** (:func:`observe`): poses, the microphone readings of every robot
   from the speakers of the previous step (:func:`repatt_ros.core.signals.sense_intensities`,
   positions at the start of the step), bumps of the previous move, ground targets
   within V_r (a coarse grid of cells of side >= V_r answers "none near" in one look-up,
   a fine grid of a sixth of that side is scanned row by row otherwise, and a robot that
   saw none drives its clearance blind, :func:`sim_world.engine.targets.nearest_fine_skipping`;
   all ground targets for the Global Detector), load and processing flags;
2. **decide**: :func:`repatt_ros.core.policy.controller_step`, the controller the ROS
   node runs;
3. **requests** (:func:`apply_requests`, the rules of :mod:`sim_world.rules`):
   pick-ups (the nearest ground target within the robot's radius plus
   ``controller.pickup_margin`` leaves the ground), finished pick-ups (into the load),
   deposits (at the nest: the load is delivered);
4. **move** (:func:`move`): robots in index order rotate by ``angular * dt`` and
   then advance ``linear * dt`` along the new heading; a move that would press into
   a wall, the nest (unless homing), an obstacle (:func:`sim_world.rules.obstacle_contact`:
   a box, a thick segment, a disc) or a robot already placed this step (closer than the
   contact distance *and* closer than before) is refused and the robot reports a bump
   with the obstacle's outward normal (the robots near are found in a grid, and a robot
   within its known room among the robots skips that look, :func:`move`).

The world is differential-drive kinematics with no slip; robots are discs of
radius ``p.radius``; targets are points.  Randomness: one ``numpy.random.Generator``
per run, drawn in the fixed order noise then the controller's draws (robot order).
The noise of the noisy sound model (``noise_kind: std``, the default) is one N(0, 1)
draw per reading that has a source in range, in receiver then type order (eq 5 summed
over the sources, :func:`repatt_ros.core.signals.noisy_total`; until cd3303d it was a
draw per receiver, type and source); ``noise_kind: bound`` and the physical model keep
their order.  numba's Generator gives the very same numbers as numpy's, so
:mod:`sim_world.engine.reference` reproduces a run exactly.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from repatt_ros.core.extension import is_builtin
from repatt_ros.core.jit import COMPILED_CALLERS_ONLY, HAVE_NUMBA, njit
from repatt_ros.core.policy import controller_step, wrap_angle
from repatt_ros.core.signals import grid_cells_bound, make_sound_scratch, sense_intensities, SoundScratch
from sim_world.engine.optional import blocked_sound, claims_search, unhidden_search
from sim_world.engine.targets import block_reach2, bucket, nearest_fine, nearest_fine_skipping, nearest_target
from sim_world.rules import (add_band_time, CONTACT_EPS, deposit_allowed, emitter_table, finish_allowed,
                             nest_is_obstacle, nest_reach, obstacle_contact, pickup_allowed, pickup_reach,
                             seen_count)

# indices of World.counters
C_STEP = 0        # control steps done
C_DELIVERED = 1   # targets deposited at the nest
C_GROUND = 2      # targets on the ground
C_EVENTS = 3      # deposit events recorded
C_GOAL_STEP = 4   # step at whose end the goal was reached (-1: not yet)

FINE_PER_CELL = 6   # fine cells per coarse cell side: the searches visit the fine cells a disc of V_r touches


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
    fine_size: float         # m, side of the fine cells (cell_size / FINE_PER_CELL) of the searches
    fncx: int
    fncy: int
    fine_start: np.ndarray   # int [fncx * fncy + 1], first slot of each fine cell (targets sorted by cell)
    fine_x: np.ndarray       # float [m], x of the target in each slot, m; inf once it left the ground
    fine_y: np.ndarray       # float [m], m; inf once it left the ground
    fine_id: np.ndarray      # int [m], target index in each slot
    slot_of: np.ndarray      # int [m], slot of each target
    nearest: np.ndarray      # int [n], scratch: nearest visible target of each robot (-1: none)
    clear_x: np.ndarray      # float [n], m, where each robot's clearance was measured (nearest_fine_skipping)
    clear_y: np.ndarray      # float [n], m
    clear2: np.ndarray       # float [n], m^2, how far (squared) it may move from there blind (< 0: search)
    claimed: np.ndarray      # int [n], scratch: targets claimed this step (world.target_claims)
    cos_h: np.ndarray        # float [n], cos(heading), recomputed when a robot drives on a changed heading
    sin_h: np.ndarray        # float [n], sin(heading)
    trig_stale: np.ndarray   # bool [n], the heading changed since cos_h / sin_h were computed
    rg_size: float           # m, side of the cells of the robot grid (>= the contact distance 2 r)
    rg_ncx: int
    rg_ncy: int
    rg_head: np.ndarray      # int [rg_ncx * rg_ncy], first robot in each cell (-1: none)
    rg_next: np.ndarray      # int [n], next robot in the same cell (-1: none)
    rg_prev: np.ndarray      # int [n], previous robot in the same cell (-1: it is the head)
    rg_cell: np.ndarray      # int [n], cell of each robot
    rc_x: np.ndarray         # float [n], m, where each robot's room among the robots was measured
    rc_y: np.ndarray         # float [n], m
    rc_room: np.ndarray      # float [n], m, how far it may move from there touching no robot (<= 0: none)
    rc_at: np.ndarray        # float [n], m, the odometer before the step it was measured in
    odometer: np.ndarray     # float [1], m, the sum over the steps of the farthest any robot may move in it
    obstacles: np.ndarray    # float [o, 6], obstacle rows (core.shapes.obstacle_rows; nest excluded)
    # the optional parts' fields: None when the option is off (sim_world.engine.optional)
    blockers: object         # float [k, 6], world.obstacles' rows if they hide targets or stop sound, or None
    claims: object           # int [n], ``claimed`` with world.target_claims, or None
    ex: np.ndarray           # float [n + s], emitter positions (robots, then static sources)
    ey: np.ndarray           # float [n + s]
    e_on: np.ndarray         # bool [n + s, 2]
    counters: np.ndarray     # int [5], see C_*
    ev_time: np.ndarray      # float [m + 1], s, time of each deposit event
    ev_delivered: np.ndarray  # int [m + 1], delivered count after it
    band_source: np.ndarray  # float [2], the first static source (nan: none), m
    band_edges: np.ndarray   # float [b], m, increasing
    band_time: np.ndarray    # float [b + 1], s robots spent at distance < e0, [e0, e1), ..., >= e_last
    scratch_count: np.ndarray  # int [1], the pick-up search's count
    scratch_best: np.ndarray   # int [1], the pick-up search's nearest target
    sound: SoundScratch      # the microphones' work arrays (the step allocates nothing)


ROBOT_CELL_MIN = 0.5  # m, smallest side of the robot grid's cells
ROOM_SLACK = 1e-6     # m, a robot's room is this much short of the measured distance (the moves' rounding)


@njit(inline="always")
def _robot_cell(x, y, hx, hy, size, ncx, ncy):
    """Cell of the robot grid holding (x, y) (clamped to the grid)."""
    cx = min(max(int((x + hx) / size), 0), ncx - 1)
    cy = min(max(int((y + hy) / size), 0), ncy - 1)
    return cy * ncx + cx


@njit(inline="always")
def _link(head, nxt, prev, cell, i, c):
    """Put robot ``i`` at the head of cell ``c``'s list."""
    h = head[c]
    nxt[i] = h
    prev[i] = -1
    if h >= 0:
        prev[h] = i
    head[c] = i
    cell[i] = c


@njit(inline="always")
def _unlink(head, nxt, prev, cell, i):
    """Take robot ``i`` out of its cell's list."""
    a = prev[i]
    b = nxt[i]
    if a >= 0:
        nxt[a] = b
    else:
        head[cell[i]] = b
    if b >= 0:
        prev[b] = a


@njit(inline="always")
def _room(x, y, low2, gx, gy, hx, hy, size):
    """Return a lower bound (m) on the distance from (x, y), in the robot grid cell (gx, gy), to the others.

    ``low2``: the least squared distance (m^2) to the robots of the 3 x 3 cells around it
    (inf: none); every other robot is farther than :func:`sim_world.engine.targets.block_reach2`.
    """
    return math.sqrt(min(low2, block_reach2(x, y, gx, gy, size, hx, hy)))


def make_world(scn, p):
    """World for a :class:`sim_world.scenario.Scenario` and CoreParams ``p``."""
    n = scn.n_robots
    t = scn.targets
    m = len(t)
    extent = 2.0 * max(scn.half_x, scn.half_y)
    # the searches need the view range and the pick-up reach within one cell side
    cell = max(p.view_range, pickup_reach(p.radius, p.pickup_margin)) if math.isfinite(p.view_range) \
        else extent
    cell = min(max(cell, 1e-3), extent)
    ncx, ncy, order, start = bucket(t, scn.half_x, scn.half_y, cell)
    counts = np.diff(start)
    grid = counts.reshape(ncy, ncx)
    padded = np.pad(grid, 1)
    near = sum(padded[1 + dy:1 + dy + ncy, 1 + dx:1 + dx + ncx]
               for dy in (-1, 0, 1) for dx in (-1, 0, 1)).reshape(-1).astype(np.int64)
    fine = max(cell / FINE_PER_CELL, 1e-3)
    fncx, fncy, fine_id, fine_start = bucket(t, scn.half_x, scn.half_y, fine)
    slot_of = np.zeros(m, dtype=np.int64)
    slot_of[fine_id] = np.arange(m, dtype=np.int64)
    s = len(scn.sources)
    ex, ey, e_on = emitter_table(n, scn.sources)
    heading = scn.robot_heading.astype(float).copy()
    px = scn.robot_x.astype(float).copy()
    py = scn.robot_y.astype(float).copy()
    rg_size = max(2.0 * p.radius, ROBOT_CELL_MIN)
    rg_ncx = max(1, int(math.ceil(2.0 * scn.half_x / rg_size)))
    rg_ncy = max(1, int(math.ceil(2.0 * scn.half_y / rg_size)))
    rg_head = np.full(rg_ncx * rg_ncy, -1, dtype=np.int64)
    rg_next = np.full(n, -1, dtype=np.int64)
    rg_prev = np.full(n, -1, dtype=np.int64)
    rg_cell = np.zeros(n, dtype=np.int64)
    cell_of = getattr(_robot_cell, "py_func", _robot_cell)   # plain Python here: nothing to compile
    link = getattr(_link, "py_func", _link)
    for i in range(n - 1, -1, -1):
        link(rg_head, rg_next, rg_prev, rg_cell, i,
             cell_of(px[i], py[i], scn.half_x, scn.half_y, rg_size, rg_ncx, rg_ncy))
    claimed = np.zeros(n, dtype=np.int64)
    counters = np.zeros(5, dtype=np.int64)
    counters[C_GROUND] = m
    counters[C_GOAL_STEP] = -1
    return World(
        half_x=float(scn.half_x), half_y=float(scn.half_y), nest_radius=float(scn.nest_radius),
        px=px, py=py, heading=heading,
        carried=np.zeros(n, dtype=np.int64), processing=np.zeros(n, dtype=np.bool_),
        bumped=np.zeros(n, dtype=np.bool_), bump_normal=np.zeros(n),
        tx=t[:, 0].astype(float).copy() if m else np.zeros(0),
        ty=t[:, 1].astype(float).copy() if m else np.zeros(0),
        alive=np.ones(m, dtype=np.bool_), cell_size=float(cell), ncx=ncx, ncy=ncy,
        cell_start=start, cell_items=order, near_count=near,
        fine_size=float(fine), fncx=fncx, fncy=fncy, fine_start=fine_start,
        fine_x=t[fine_id, 0].astype(float).copy() if m else np.zeros(0),
        fine_y=t[fine_id, 1].astype(float).copy() if m else np.zeros(0),
        fine_id=fine_id, slot_of=slot_of, nearest=np.full(n, -1, dtype=np.int64),
        clear_x=np.zeros(n), clear_y=np.zeros(n), clear2=np.full(n, -1.0),
        claimed=claimed,
        cos_h=np.cos(heading), sin_h=np.sin(heading), trig_stale=np.zeros(n, dtype=np.bool_),
        rg_size=float(rg_size), rg_ncx=rg_ncx,
        rg_ncy=rg_ncy, rg_head=rg_head, rg_next=rg_next, rg_prev=rg_prev, rg_cell=rg_cell,
        rc_x=np.zeros(n), rc_y=np.zeros(n), rc_room=np.full(n, -1.0), rc_at=np.zeros(n), odometer=np.zeros(1),
        obstacles=scn.obstacles,
        # None without the option: the step loop compiled for that World has none of its code
        blockers=(np.ascontiguousarray(scn.shapes, dtype=float).reshape(-1, 6)
                  if p.block_sight or p.block_sound else None),
        claims=claimed if p.target_claims else None,
        ex=ex, ey=ey, e_on=e_on, counters=counters,
        ev_time=np.zeros(m + 1), ev_delivered=np.zeros(m + 1, dtype=np.int64),
        band_source=(np.asarray(scn.sources[0, :2], dtype=float).copy() if s
                     else np.full(2, np.nan)),
        band_edges=np.asarray(scn.band_edges, dtype=float),
        band_time=np.zeros(len(scn.band_edges) + 1),
        scratch_count=np.zeros(1, dtype=np.int64), scratch_best=np.full(1, -1, dtype=np.int64),
        # the robots stay in the arena: a grid over it (one cell of slack per side) is enough
        sound=make_sound_scratch(n, grid_cells_bound(2.0 * scn.half_x + 2.0 * p.c_max,
                                                     2.0 * scn.half_y + 2.0 * p.c_max, p.c_max)),
    )


@njit(**COMPILED_CALLERS_ONLY)
def _take_target(w, t):
    """Target ``t`` leaves the ground (``alive``, the coarse counts, the fine slots)."""
    w.alive[t] = False
    w.counters[C_GROUND] -= 1
    cx = min(max(int((w.tx[t] + w.half_x) / w.cell_size), 0), w.ncx - 1)
    cy = min(max(int((w.ty[t] + w.half_y) / w.cell_size), 0), w.ncy - 1)
    for gy in range(max(cy - 1, 0), min(cy + 2, w.ncy)):
        for gx in range(max(cx - 1, 0), min(cx + 2, w.ncx)):
            w.near_count[gy * w.ncx + gx] -= 1
    w.fine_x[w.slot_of[t]] = math.inf
    w.fine_y[w.slot_of[t]] = math.inf


@njit(inline="always")
def observe_poses(w, obs):
    """Observation part 1: poses, bumps, loads and processing flags; robot speakers at their poses.

    The arrays are taken out of the tuples once: per-robot attribute look-ups on
    the World / Observation tuples cost more than the work.
    """
    px, py, heading = w.px, w.py, w.heading
    ex, ey = w.ex, w.ey
    bumped, bump_normal, carried, processing = w.bumped, w.bump_normal, w.carried, w.processing
    o_x, o_y, o_heading = obs.x, obs.y, obs.heading
    o_bumped, o_normal, o_carried, o_processing = obs.bumped, obs.bump_normal, obs.carried, obs.processing
    for i in range(px.shape[0]):
        o_x[i] = px[i]
        o_y[i] = py[i]
        o_heading[i] = heading[i]
        ex[i] = px[i]
        ey[i] = py[i]
        o_bumped[i] = bumped[i]
        o_normal[i] = bump_normal[i]
        o_carried[i] = carried[i]
        o_processing[i] = processing[i]


@njit(inline="always")
def observe_targets(w, obs, p):
    """Observation part 2: ground targets within V_r, their count and the nearest one's position."""
    px, py, tx, ty = w.px, w.py, w.tx, w.ty
    o_seen, o_tx, o_ty = obs.n_seen, obs.target_x, obs.target_y
    nearest = w.nearest
    n = px.shape[0]
    view = p.view_range
    if p.block_sight:
        unhidden_search(w, p, o_seen, nearest, w.blockers)
    elif math.isfinite(view):
        nearest_fine_skipping(w.fine_x, w.fine_y, w.fine_id, w.fine_start, w.near_count, w.cell_size,
                              w.fine_size, w.half_x, w.half_y, w.ncx, w.ncy, w.fncx, w.fncy,
                              px, py, view, p.capacity + 1, o_seen, nearest,
                              tx, ty, w.alive, w.cell_start, w.cell_items, w.clear_x, w.clear_y, w.clear2)
    elif p.target_claims:
        claims_search(w, p, o_seen, nearest, w.claims)
    else:
        for i in range(n):
            seen, nearest[i] = nearest_target(
                tx, ty, w.alive, w.cell_start, w.cell_items, w.near_count, w.cell_size,
                w.half_x, w.half_y, w.ncx, w.ncy, px[i], py[i], view)
            o_seen[i] = seen_count(seen, p.capacity)
    for i in range(n):
        b = nearest[i]
        if b >= 0:
            o_tx[i] = tx[b]
            o_ty[i] = ty[b]


@njit(inline="always")
def observe_sound(w, obs, p, rng):
    """Observation part 3: the microphones, from the robots' and static speakers of the previous step.

    With ``world.obstacles_block_sound``: :func:`sim_world.rules.sense_blocked`.
    """
    if p.block_sound:
        blocked_sound(w.px, w.py, w.ex, w.ey, w.e_on, True, p, rng, obs.intensity, w.blockers)
    else:
        sense_intensities(w.px, w.py, w.ex, w.ey, w.e_on, True, p, rng, obs.intensity, w.sound)


@njit(inline="always")
def observe(w, obs, p, rng):
    """Fill ``obs`` from the world at the start of a step (see the module docstring).

    Poses (:func:`observe_poses`), targets in view (:func:`observe_targets`), then the
    microphone readings from the speakers of the previous step (:func:`observe_sound`).
    """
    observe_poses(w, obs)
    observe_targets(w, obs, p)
    observe_sound(w, obs, p, rng)


@njit(inline="always")
def apply_requests(w, cmd, p):
    """Pick-ups, finished pick-ups and deposits of this step.

    In robot order (the rules of :mod:`sim_world.rules`; the pick-up's nearest-target search is the fine
    grid's).
    """
    px, py, carried, processing, e_on = w.px, w.py, w.carried, w.processing, w.e_on
    pickup, finish, deposit, speaker = cmd.pickup, cmd.finish_pickup, cmd.deposit, cmd.speaker
    counters = w.counters
    n = px.shape[0]
    grab = pickup_reach(p.radius, p.pickup_margin)
    reach = nest_reach(w.nest_radius, p.radius, CONTACT_EPS)
    for i in range(n):
        if pickup_allowed(pickup[i], processing[i]):
            one = w.scratch_count
            found = w.scratch_best
            nearest_fine(w.fine_x, w.fine_y, w.fine_id, w.fine_start, w.near_count, w.cell_size,
                         w.fine_size, w.half_x, w.half_y, w.ncx, w.ncy, w.fncx, w.fncy,
                         px[i:i + 1], py[i:i + 1], grab, 1, one, found)
            best = found[0]
            if best >= 0:
                _take_target(w, best)
                processing[i] = True
        if finish_allowed(finish[i], processing[i]):
            processing[i] = False
            carried[i] += 1
        if deposit_allowed(deposit[i], carried[i], px[i], py[i], reach):
            counters[C_DELIVERED] += carried[i]
            carried[i] = 0
            e = counters[C_EVENTS]
            w.ev_time[e] = (counters[C_STEP] + 1) * p.dt
            w.ev_delivered[e] = counters[C_DELIVERED]
            counters[C_EVENTS] = e + 1
        e_on[i, 0] = speaker[i, 0]
        e_on[i, 1] = speaker[i, 1]


@njit(inline="always")
def move(w, cmd, p):
    """Integrate the commands for one step; refused moves become bumps (module docstring).

    The heading's cosine and sine are kept per robot and recomputed only when the robot
    drives after its heading changed (the same values: ``math.cos`` of the same heading).  The robots
    that might block a move are found in the robot grid (cells of side >= 2 r around
    the new position); the first blocking robot in index order gives the normal, as a
    scan over every robot would.  The scan also measures the robot's room (:func:`_room`, a
    lower bound on the distance to the others less the contact distance); while its new
    position stays within that room of where it was measured, less what the others may
    have moved since (the odometer), no robot can be within the contact distance there,
    and the scan, which would find none, is skipped.
    """
    px, py, heading, bumped, bump_normal = w.px, w.py, w.heading, w.bumped, w.bump_normal
    cos_h, sin_h = w.cos_h, w.sin_h
    rg_head, rg_next, rg_prev, rg_cell = w.rg_head, w.rg_next, w.rg_prev, w.rg_cell
    rg_size, rg_ncx, rg_ncy = w.rg_size, w.rg_ncx, w.rg_ncy
    linear, angular, state = cmd.linear, cmd.angular, cmd.state
    obstacles = w.obstacles
    half_x, half_y, nest_radius = w.half_x, w.half_y, w.nest_radius
    dt = p.dt
    n = px.shape[0]
    r = p.radius
    contact2 = (2.0 * r) * (2.0 * r)
    trig_stale = w.trig_stale
    rc_x, rc_y, rc_room, rc_at = w.rc_x, w.rc_y, w.rc_room, w.rc_at
    odo_before = w.odometer[0]
    farthest = 0.0
    for i in range(n):
        farthest = max(farthest, abs(linear[i]))
    odo = odo_before + farthest * dt      # no robot moves farther than this step's share of it
    w.odometer[0] = odo
    for i in range(n):
        bumped[i] = False
        old = heading[i]
        h = wrap_angle(old + angular[i] * dt)
        heading[i] = h
        if h != old:
            trig_stale[i] = True
        step = linear[i] * dt
        if step == 0.0:
            continue
        if trig_stale[i]:   # a robot rotating in place needs no trigonometry until it drives
            cos_h[i] = math.cos(h)
            sin_h[i] = math.sin(h)
            trig_stale[i] = False
        x = px[i]
        y = py[i]
        nx = x + step * cos_h[i]
        ny = y + step * sin_h[i]
        blocked = False
        normal = 0.0
        if nx > half_x - r and nx > x:
            blocked, normal = True, math.pi
        elif nx < -half_x + r and nx < x:
            blocked, normal = True, 0.0
        elif ny > half_y - r and ny > y:
            blocked, normal = True, -0.5 * math.pi
        elif ny < -half_y + r and ny < y:
            blocked, normal = True, 0.5 * math.pi
        if not blocked and nest_radius > 0.0 and nest_is_obstacle(state[i]):
            reach = nest_radius + r
            d2_new = nx * nx + ny * ny
            if d2_new < reach * reach and d2_new < x * x + y * y:
                blocked, normal = True, math.atan2(y, x)
        if not blocked:
            for o in range(obstacles.shape[0]):
                blocked, normal = obstacle_contact(obstacles[o, 0], obstacles[o, 1], obstacles[o, 2],
                                                   obstacles[o, 3], obstacles[o, 4], obstacles[o, 5],
                                                   r, x, y, nx, ny)
                if blocked:
                    break
        room = rc_room[i] - (odo - rc_at[i])   # the others moved at most odo - rc_at since it was measured
        dxr = nx - rc_x[i]
        dyr = ny - rc_y[i]
        if not blocked and not (room > 0.0 and dxr * dxr + dyr * dyr < room * room):
            first = n
            low2 = math.inf
            gx = min(max(int((nx + half_x) / rg_size), 0), rg_ncx - 1)
            gy = min(max(int((ny + half_y) / rg_size), 0), rg_ncy - 1)
            for cy in range(max(gy - 1, 0), min(gy + 2, rg_ncy)):
                for cx in range(max(gx - 1, 0), min(gx + 2, rg_ncx)):
                    j = rg_head[cy * rg_ncx + cx]
                    while j >= 0:
                        if j != i:
                            dxn = nx - px[j]
                            dyn = ny - py[j]
                            d2_new = dxn * dxn + dyn * dyn
                            low2 = min(low2, d2_new)
                            if j < first and d2_new < contact2:
                                dxo = x - px[j]
                                dyo = y - py[j]
                                if d2_new < dxo * dxo + dyo * dyo:
                                    first = j
                        j = rg_next[j]
            rc_x[i] = nx
            rc_y[i] = ny
            rc_room[i] = _room(nx, ny, low2, gx, gy, half_x, half_y, rg_size) - 2.0 * r - ROOM_SLACK
            rc_at[i] = odo_before
            if first < n:
                blocked, normal = True, math.atan2(y - py[first], x - px[first])
        if blocked:
            bumped[i] = True
            bump_normal[i] = normal
        else:
            px[i] = nx
            py[i] = ny
            c = _robot_cell(nx, ny, half_x, half_y, rg_size, rg_ncx, rg_ncy)
            if c != rg_cell[i]:
                _unlink(rg_head, rg_next, rg_prev, rg_cell, i)
                _link(rg_head, rg_next, rg_prev, rg_cell, i, c)


# The controller, compiled into the step loop below (the same source, inlined by numba):
# a call per step to a compiled function taking the state tuples costs an atomic
# reference-count increment and decrement per array in them, more than the step's work.
_controller_step_inlined = njit(inline="always", cache=False)(
    getattr(controller_step, "py_func", controller_step))


#: numba options of the step loop: no reference counting (``_nrt=False``).  With it, every
#: array taken out of a state tuple in each phase costs an atomic increment and decrement
#: per step (apply_requests alone: 19 -> 2.3 ns per robot-step measured without it); the
#: price is that nothing in the step may allocate: every work array lives in the World.
ADVANCE_OPTIONS = {"_nrt": False}


@njit(**ADVANCE_OPTIONS)
def advance(w, s, obs, cmd, p, rng, stop_step, goal_count):
    """Run control steps until ``stop_step`` or until ``goal_count`` targets are delivered.

    observe, the controller, apply_requests and move are inlined into this loop
    (see ``_controller_step_inlined``).  Nothing here allocates (``ADVANCE_OPTIONS``).
    """
    counters = w.counters
    while counters[C_STEP] < stop_step:
        observe(w, obs, p, rng)
        _controller_step_inlined(s, obs, cmd, p, rng)
        apply_requests(w, cmd, p)
        move(w, cmd, p)
        if not math.isnan(w.band_source[0]):
            add_band_time(w.px, w.py, w.band_source[0], w.band_source[1], w.band_edges,
                          w.band_time, p.dt)
        counters[C_STEP] += 1
        if counters[C_DELIVERED] >= goal_count:
            if counters[C_GOAL_STEP] < 0:
                counters[C_GOAL_STEP] = counters[C_STEP]
            break


#: ``advance`` compiled apart, uncached, for plugin variants (see :func:`advance_function`)
_advance_uncached = njit(cache=False, **ADVANCE_OPTIONS)(advance.py_func) if HAVE_NUMBA else advance


def advance_function(ext):
    """Return the compiled :func:`advance` for a controller state whose ``ext`` is ``ext``.

    A built-in variant gets the cached kernel; a plugin variant a copy compiled in this
    process, never cached (:func:`repatt_ros.core.policy.step_function` says why).
    """
    return advance if is_builtin(ext) else _advance_uncached
