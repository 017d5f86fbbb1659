"""World rules shared by every world: the fast engine, the reference world, the pybullet world.

What a world does with a robot's requests, which speakers sound, and how a run is
scored is written here once.  The per-step rules are ``njit(inline="always")``
(:mod:`repatt_ros.core.jit`): the reference and pybullet worlds call them, the numba
engine (:mod:`sim_world.engine.kernels`) compiles them inline into its step loop;
where the engine needs a grid to be fast (the nearest-target search) it keeps a
compiled twin of its own.  ``test/worlds/test_rules.py`` checks the rules on
hand-computed cases, the compiled rules against their Python source and the twins
against the rules.

Units: metres, seconds; world frame, the nest at the origin.

Observation: a robot sees the ground targets within V_r; with ``world.target_claims`` (a
reading of the Global Detector, :func:`claims_target`) the robots in index order each
claim the nearest target they see, hidden from the robots after them that step.

Requests (a robot's, in this order within one step, robots in index order):

* pick-up (:func:`pickup_allowed`, :func:`pickup_reach`, :func:`nearest_within`): a
  robot not processing takes the nearest ground target within ``radius +
  pickup_margin + CONTACT_EPS`` of its centre (``controller.pickup_margin``, 0 by default:
  the target touches the disc; ties to the lower index) off the ground and starts
  processing it; nothing happens when none is in reach;
* finish (:func:`finish_allowed`): a processing robot moves its target into its load;
* deposit (:func:`deposit_allowed`, :func:`nest_reach`): a robot with a load whose
  centre is within ``nest_radius + radius + slack`` of the nest delivers the load
  (slack: ``CONTACT_EPS`` in the kinematic worlds, ``bullet`` world: a resting
  body's ``DEPOSIT_SLACK``).

The nest is an obstacle for every robot but a homing one (:func:`nest_is_obstacle`):
a homing robot may touch it to deposit.  Distance bands (:func:`band_index`,
:func:`add_band_time`) measure the time robots spend near the first static source.

Obstacles (``world.obstacles`` and a static source's disc) are rows of
:func:`repatt_ros.core.shapes.obstacle_rows`: a core (a point, a segment or a box) and an
inflation.  A robot's move from (x, y) to (nx, ny) is refused by one
(:func:`obstacle_contact`) when the new centre is closer than ``inflation + radius`` to
the core *and* closer to it than before; the bump's outward normal points from the
core's point nearest the old centre to the old centre (a disc: from its centre, as
before the shapes; a box's face: straight out of it), and the front bumpers' side
follows from it as for a disc.  Whether an obstacle hides a target
(``world.obstacles_block_sight``) or a sound (``world.obstacles_block_sound``) is
:func:`path_blocked`: the straight line between the two points passes through the
shape.
"""
from __future__ import annotations

import math

import numpy as np

from repatt_ros.core.jit import njit
from repatt_ros.core.options import HOMING, NOISE_STD, SIGNAL_LINEAR, SOUND_LITERAL
from repatt_ros.core.shapes import closest_point, SHAPE_BOX  # noqa: F401 - closest_point: the rules' too
from repatt_ros.core.signals import (noise_draw, noisy_amplitude, noisy_total, sound_amplitude,
                                     source_amplitude)

#: m, slack of the touching tests of the kinematic worlds (pick-up, deposit)
CONTACT_EPS = 1e-9


def goal_count(total: int, fraction: float) -> int:
    """Targets that must be delivered to end a run: ``ceil(fraction * total)``.

    ``total``: targets in the world (>= 0); ``fraction``: ``run.goal_fraction`` in (0, 1].
    """
    return int(math.ceil(fraction * total - 1e-9))


def run_goal(total: int, fraction: float) -> int | None:
    """Deliveries that end a run (:func:`goal_count`), or None for a world without targets.

    Such a run has no goal and goes to the time cap.
    """
    return goal_count(total, fraction) if total > 0 else None


@njit(inline="always")
def pickup_reach(radius, margin=0.0):
    """Return the largest centre-to-target distance (m) of a pick-up.

    ``radius``: the robot's, m; ``margin``: ``controller.pickup_margin``, m (the controller
    requests a pick-up within ``radius + margin``).
    """
    return radius + margin + CONTACT_EPS


@njit(inline="always")
def nest_reach(nest_radius, radius, slack):
    """Largest centre-to-nest-centre distance (m) of a deposit: the disc touches the nest."""
    return nest_radius + radius + slack


@njit(inline="always")
def pickup_allowed(requested, processing):
    """Return a pick-up request is served unless the robot is processing a target already."""
    return requested and not processing


@njit(inline="always")
def finish_allowed(requested, processing):
    """Return a finished pick-up is served when the robot is processing a target."""
    return requested and processing


@njit(inline="always")
def deposit_allowed(requested, carried, x, y, reach):
    """Tell whether a deposit is served: the robot carries targets and is by the nest.

    By the nest: its centre (x, y) within ``reach`` m (:func:`nest_reach`) of the nest at the
    origin.
    """
    return requested and carried > 0 and x * x + y * y <= reach * reach


@njit(inline="always")
def nest_is_obstacle(state):
    """Return True when the nest blocks a robot whose last command's state is ``state``.

    ``state``: a state code, or an int array of them (then elementwise); the nest blocks every
    state but HOMING.
    """
    return state != HOMING


@njit(inline="always")
def nearest_within(tx, ty, on_ground, x, y, reach):
    """(count, index) of the ground targets within ``reach`` m of (x, y).

    How many, and the nearest (ties to the lower index; -1 when none).

    ``tx``, ``ty``: target positions [m] (arrays or lists); ``on_ground``: bool [m];
    ``reach`` may be infinite (every ground target counts).  :func:`nearest_visible` with no
    obstacle row.
    """
    return nearest_visible(tx, ty, on_ground, x, y, reach, _NO_ROWS)


@njit(inline="always")
def claims_target(claims, processing, carried, capacity):
    """Return True when a robot claims the target it sees (``world.target_claims``, the Global Detector).

    With ``claims`` on, each step the robots in index order see the nearest ground target
    not claimed by a robot before them, and a robot that is neither processing nor full
    (``carried < capacity``) claims it: the robots after it do not see it that step.
    """
    return claims and not processing and carried < capacity


@njit(inline="always")
def seen_count(count, capacity):
    """Return the targets-in-view count a world reports: ``count`` up to ``capacity + 1``.

    The controller compares ``Observation.n_seen`` only with 0 and with c_m
    (``capacity``: acquire, home, broadcast attraction when more than c_m are in view),
    so a count past c_m + 1 changes no decision; the fast engine stops counting there.
    """
    return min(count, capacity + 1)


@njit(inline="always")
def band_index(d, edges):
    """Distance band of ``d`` m for increasing ``edges`` [b] (m).

    0 for d < e0, k for e_{k-1} <= d < e_k, b for d >= e_last (the count of edges <= d).
    """
    k = 0
    while k < len(edges) and d >= edges[k]:
        k += 1
    return k


@njit(inline="always")
def add_band_time(px, py, source_x, source_y, edges, band_time, dt):
    """Credit ``dt`` s to ``band_time`` [b + 1] for each robot (px[i], py[i]) in band b.

    The band (:func:`band_index`) of its distance from the static source (source_x, source_y).
    Called after each step's move, when the world has a static source.
    """
    for i in range(len(px)):
        dx = px[i] - source_x
        dy = py[i] - source_y
        band_time[band_index(math.sqrt(dx * dx + dy * dy), edges)] += dt


def band_fractions(band_time, robot_time):
    """Share of ``robot_time`` (robots x simulated s) spent in each band, [] when zero."""
    return [float(t / robot_time) for t in band_time] if robot_time > 0 else []


def band_labels(edges) -> list[str]:
    """Names of the bands of ``edges`` (m): ``[0.5, 1, 2]`` -> ``< 0.5 m, 0.5–1 m, 1–2 m, > 2 m``."""
    e = [f"{float(x):g}" for x in edges]
    return [f"< {e[0]} m"] + [f"{a}–{b} m" for a, b in zip(e, e[1:])] + [f"> {e[-1]} m"]


def band_text(edges, fractions, digits: int = 3) -> str:
    """One line of time fractions per band: ``< 0.5 m 0.047, 0.5–1 m 0.163, ...`` (``digits`` decimals)."""
    return ", ".join(f"{label} {float(f):.{digits}f}" for label, f in zip(band_labels(edges), fractions))


def emitter_table(n_robots: int, sources):
    """Return the speakers of a world: robots first (0 .. n-1), then the static sources.

    ``sources``: float [s, 3] (x m, y m, signal type k) of the scenario.  Returns
    ``(ex, ey, e_on)``: float [n + s], float [n + s], bool [n + s, 2]; the robots' rows
    are zero (their positions and speakers are written each step), a static source
    sounds its type always.
    """
    s = len(sources)
    ex = np.zeros(n_robots + s)
    ey = np.zeros(n_robots + s)
    e_on = np.zeros((n_robots + s, 2), dtype=np.bool_)
    for q in range(s):
        ex[n_robots + q], ey[n_robots + q] = sources[q, 0], sources[q, 1]
        e_on[n_robots + q, int(sources[q, 2])] = True
    return ex, ey, e_on


@njit(inline="always")
def obstacle_contact(code, x0, y0, x1, y1, inflation, radius, x, y, nx, ny):
    """Return ``(blocked, normal)`` of a robot of ``radius`` m moving from (x, y) to (nx, ny).

    Blocked: the new centre lies within ``inflation + radius`` of the row's core and closer
    to it than the old one (moving away or along it is free); ``normal`` (rad) points from
    the core's point nearest the old centre to the old centre (0 when not blocked).  A disc
    row computes exactly what the engine computed for a disc before the shapes.
    """
    qx, qy = closest_point(code, x0, y0, x1, y1, nx, ny)
    reach = inflation + radius
    d2_new = (nx - qx) * (nx - qx) + (ny - qy) * (ny - qy)
    if d2_new < reach * reach:
        ox, oy = closest_point(code, x0, y0, x1, y1, x, y)
        if d2_new < (x - ox) * (x - ox) + (y - oy) * (y - oy):
            return True, math.atan2(y - oy, x - ox)
    return False, 0.0


@njit(inline="always")
def clearance(code, x0, y0, x1, y1, inflation, x, y):
    """Return the distance (m) from (x, y) to an obstacle row's shape (negative inside it)."""
    qx, qy = closest_point(code, x0, y0, x1, y1, x, y)
    d = math.sqrt((x - qx) * (x - qx) + (y - qy) * (y - qy))
    if code == SHAPE_BOX and d == 0.0:
        return -min(x - x0, x1 - x, y - y0, y1 - y)
    return d - inflation


@njit(inline="always")
def _segment_distance2(ax, ay, bx, by, cx, cy, dx, dy):
    """Squared distance between the segments a-b and c-d (0 when they cross)."""
    ux, uy, vx, vy = bx - ax, by - ay, dx - cx, dy - cy
    den = ux * vy - uy * vx
    if den != 0.0:
        s = ((cx - ax) * vy - (cy - ay) * vx) / den
        t = ((cx - ax) * uy - (cy - ay) * ux) / den
        if 0.0 <= s <= 1.0 and 0.0 <= t <= 1.0:
            return 0.0
    best = math.inf
    ends = ((ax, ay, cx, cy, dx, dy), (bx, by, cx, cy, dx, dy), (cx, cy, ax, ay, bx, by),
            (dx, dy, ax, ay, bx, by))
    for px, py, qx0, qy0, qx1, qy1 in ends:
        wx, wy = qx1 - qx0, qy1 - qy0
        ww = wx * wx + wy * wy
        t = ((px - qx0) * wx + (py - qy0) * wy) / ww if ww > 0.0 else 0.0
        t = min(max(t, 0.0), 1.0)
        ex, ey = px - qx0 - t * wx, py - qy0 - t * wy
        best = min(best, ex * ex + ey * ey)
    return best


@njit(inline="always")
def path_blocked(code, x0, y0, x1, y1, inflation, ax, ay, bx, by):
    """Return True when the straight line from (ax, ay) to (bx, by) passes through an obstacle row's shape.

    A disc or a segment: the line comes closer than ``inflation`` to the core; a box: the
    line meets the box's interior (slab test; touching an edge or a corner does not block).
    """
    if code != SHAPE_BOX:
        return _segment_distance2(ax, ay, bx, by, x0, y0, x1, y1) < inflation * inflation
    lo = 0.0
    hi = 1.0
    for a, d, mn, mx in ((ax, bx - ax, x0, x1), (ay, by - ay, y0, y1)):
        if d == 0.0:
            if a <= mn or a >= mx:
                return False
        else:
            t0 = (mn - a) / d
            t1 = (mx - a) / d
            if t0 > t1:
                t0, t1 = t1, t0
            lo = max(lo, t0)
            hi = min(hi, t1)
    return lo < hi


#: no obstacle row (float [0, 6]): :func:`nearest_within` is :func:`nearest_visible` with these
_NO_ROWS = np.zeros((0, 6))


@njit(inline="always")
def any_blocked(rows, ax, ay, bx, by):
    """Return True when one of the obstacle ``rows`` (float [o, 6]) blocks the line (ax, ay)-(bx, by)."""
    for o in range(rows.shape[0]):
        if path_blocked(rows[o, 0], rows[o, 1], rows[o, 2], rows[o, 3], rows[o, 4], rows[o, 5],
                        ax, ay, bx, by):
            return True
    return False


@njit(inline="always")
def nearest_visible(tx, ty, on_ground, x, y, reach, rows):
    """(count, index) as :func:`nearest_within`, of the targets no obstacle row hides from (x, y).

    ``world.obstacles_block_sight``: a ground target within ``reach`` counts only when the
    line from (x, y) to it passes through none of ``rows`` (float [o, 6], :func:`path_blocked`;
    none: :data:`_NO_ROWS`, every target within ``reach``).
    """
    count = 0
    best = -1
    best_d2 = math.inf
    r2 = reach * reach
    for t in range(len(tx)):
        if not on_ground[t]:
            continue
        dx = tx[t] - x
        dy = ty[t] - y
        d2 = dx * dx + dy * dy
        if d2 <= r2 and not any_blocked(rows, x, y, tx[t], ty[t]):
            count += 1
            if d2 < best_d2:
                best_d2 = d2
                best = t
    return count, best


@njit
def sense_blocked(rx, ry, ex, ey, e_on, skip_self, p, rng, out, rows):
    """Eq 2 with ``world.obstacles_block_sound``: a speaker an obstacle row hides adds nothing.

    The arguments of :func:`repatt_ros.core.signals.sense_intensities` and ``rows`` (float
    [o, 6], :func:`path_blocked` on the line from speaker to microphone).  Its models and
    draws: each reading's terms in emitter order; ``noise_kind: std``, one N(0, 1) per
    reading with a source in range (:func:`repatt_ros.core.signals.noisy_total`), in
    receiver then type order; ``bound``, a draw per source; the physical model ambient once,
    no cut-off, one draw per reading.  Every pair of every reading is looked at (no grid):
    the worlds call it only when the option is on.  Nothing is allocated.
    """
    physical = p.signal_model != SIGNAL_LINEAR and p.sound_model != SOUND_LITERAL
    per_source = p.noisy and p.noise_kind != NOISE_STD
    for i in range(rx.shape[0]):
        for k in range(2):
            total = 0.0
            sum_sq = 0.0
            for j in range(ex.shape[0]):
                if not e_on[j, k] or (skip_self and j == i) or any_blocked(rows, ex[j], ey[j], rx[i], ry[i]):
                    continue
                dx = ex[j] - rx[i]
                dy = ey[j] - ry[i]
                d = math.sqrt(dx * dx + dy * dy)
                if physical:
                    total += sound_amplitude(d, p.a0, p.alpha, 0.0)
                elif d <= p.c_max:
                    a = source_amplitude(d, p)
                    if per_source:
                        a = noisy_amplitude(a, noise_draw(rng, p.noise_kind), p.noise_std)
                    total += a
                    sum_sq += a * a
            if physical:
                total = p.ambient + total
                if p.noisy:
                    total = noisy_amplitude(total, noise_draw(rng, p.noise_kind), p.noise_std)
            elif p.noisy and not per_source and sum_sq > 0.0:
                total = noisy_total(total, sum_sq, rng.standard_normal(), p.noise_std)
            out[i, k] = total


def nearest_obstacle(rows, x, y):
    """Return ``(clearance m, index)`` of the obstacle row (float [o, 6]) nearest (x, y).

    ``(inf, -1)`` without rows.  Plain Python over :func:`clearance` (the set-up's checks:
    starts and targets clear of the obstacles).
    """
    fn = getattr(clearance, "py_func", clearance)
    best, index = math.inf, -1
    for o, row in enumerate(np.asarray(rows, dtype=float).reshape(-1, 6)):
        d = fn(row[0], row[1], row[2], row[3], row[4], row[5], float(x), float(y))
        if d < best:
            best, index = d, o
    return best, index
