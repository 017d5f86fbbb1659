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
"""
from __future__ import annotations

import math

import numpy as np

from repatt_ros.core.jit import njit
from repatt_ros.core.options import HOMING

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
    ``reach`` may be infinite (every ground target counts).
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
        if d2 <= r2:
            count += 1
            if d2 < best_d2:
                best_d2 = d2
                best = t
    return count, best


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
