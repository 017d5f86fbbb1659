"""The initial world of a run: arena, nest, robots' start poses, targets, static sources.

Shared by the fast engine (:mod:`sim_world.engine.kernels`) and the reference world
(:mod:`sim_world.engine.reference`), so both start from the very same state.

World frame: x right, y up, metres, nest at the origin; the arena is the
rectangle ``[-half_x, half_x] x [-half_y, half_y]`` (a square of side
``world.size`` for the swarm experiments).  Robots start (``world.start_mode``):

========== ===================================================================
rings      on rings around the nest, ``world.start_spacing`` apart (default)
annulus    uniform over the annulus ``start_inner_radius`` .. ``start_outer_radius``
           around the nest (robot centres), no two robots overlapping
uniform    uniform over the arena (the disc inside the walls, clear of the nest
           and the obstacles), no two robots overlapping
pose       one robot at (``start_x``, ``start_y``), heading ``start_heading_deg``
========== ===================================================================

Obstacles (``world.obstacles``, rows of :func:`repatt_ros.core.shapes.obstacle_rows`, and a
static source's disc) keep the robots out: a ring place on one is skipped (the next place
takes the robot), a random candidate on one is redrawn, a pose on one is refused; the
targets keep a pick-up reach clear of them (:func:`sim_world.layouts.clear_of_obstacles`).

Draws from the run's generator, before any step: the positions (annulus, uniform:
robot by robot, a candidate as U(0,1) for the radius or x then U(0,1) for the bearing
or y, redrawn while it overlaps), then the headings U(-pi, pi) (rings, annulus,
uniform); rings draw their headings first.  The targets come from
:func:`sim_world.layouts.layout_for` with the run's seed (a redrawn layout uses its
own stream, see there).
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math

import numpy as np

from repatt_ros.core.options import SIGNAL_TYPE_CODES
from repatt_ros.core.shapes import obstacle_rows, SHAPE_DISC
from sim_world.layouts import clear_of_obstacles, layout_for, layout_options
from sim_world.rules import nearest_obstacle, pickup_reach


@dataclass
class Scenario:
    """Everything a world needs at t = 0 (arrays in the world frame, metres / radians)."""

    half_x: float
    half_y: float
    nest_radius: float
    robot_x: np.ndarray        # float [n]
    robot_y: np.ndarray        # float [n]
    robot_heading: np.ndarray  # float [n]
    targets: np.ndarray        # float [m, 2]
    layout_source: str
    band_edges: tuple          # m, bands of distance from the first static source (run.band_edges)
    obstacle_xyr: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # [o, 3]: source discs x, y, r
    sources: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))       # [s, 3]: x, y, type k
    shapes: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))        # [k, 6]: world.obstacles rows

    @property
    def n_robots(self) -> int:
        return len(self.robot_x)

    @property
    def obstacles(self) -> np.ndarray:
        """Every obstacle as a row, float [o + k, 6]: the sources' discs, then ``world.obstacles``."""
        return discs_and_shapes(self.obstacle_xyr, self.shapes)


def discs_and_shapes(xyr, shapes) -> np.ndarray:
    """Return obstacle rows, float [o + k, 6]: the discs ``xyr`` (x, y, r) first, then the rows ``shapes``."""
    xyr = np.asarray(xyr, dtype=float).reshape(-1, 3)
    discs = np.zeros((len(xyr), 6))
    discs[:, 0] = SHAPE_DISC
    discs[:, 1:] = xyr[:, [0, 1, 0, 1, 2]]
    return np.ascontiguousarray(np.concatenate([discs, np.asarray(shapes, dtype=float).reshape(-1, 6)]))


def start_positions(n, nest_radius, robot_radius, spacing, rows=(), half=math.inf):
    """``n`` start positions on rings around the nest, float [n, 2], no two closer than ``spacing``.

    A place where a robot would overlap one of the obstacle ``rows`` (float [o, 6]) is
    skipped; ``half``: the arena's larger half side (m), beyond which no ring is tried.
    """
    if spacing < 2.0 * robot_radius:
        raise ValueError(f"start_spacing {spacing} m is less than a robot's diameter")
    rows = np.asarray(rows, dtype=float).reshape(-1, 6)
    out = []
    ring = 0
    while len(out) < n:
        if len(rows) and nest_radius + robot_radius + ring * spacing > math.sqrt(2.0) * half:
            raise ValueError(f"{n} robots find no start places on rings clear of world.obstacles")
        r = nest_radius + robot_radius + 0.5 * spacing + ring * spacing
        count = max(1, int(2.0 * math.pi * r / spacing))
        offset = 0.5 * ring  # stagger the rings
        for c in range(count):
            if len(out) == n:
                break
            a = 2.0 * math.pi * (c + offset) / count
            x, y = r * math.cos(a), r * math.sin(a)
            if len(rows) and nearest_obstacle(rows, x, y)[0] < robot_radius:
                continue
            out.append((x, y))
        ring += 1
    return np.asarray(out, dtype=float).reshape(n, 2)


#: candidates drawn per robot before a random start gives up (the robots do not fit)
MAX_START_TRIES = 10000


def random_start_positions(n, rng, robot_radius, lo_radius, hi_radius, half_x, half_y, discs=(), rows=()):
    """``n`` random positions, float [n, 2] (m), robot by robot, no two closer than 2 radii.

    A candidate is uniform over the annulus ``lo_radius <= |c| <= hi_radius`` around the
    origin when ``hi_radius`` is finite (radius ``sqrt(U(lo^2, hi^2))``, then bearing
    U(-pi, pi)), else uniform over the rectangle ``|x| <= half_x - radius``,
    ``|y| <= half_y - radius``; it is redrawn while it lies outside the arena (the disc
    through a wall), within ``lo_radius`` of the origin, or overlaps a robot placed
    before, one of ``discs`` (x, y, radius) or one of the obstacle ``rows`` (float [o, 6]).
    Raises ValueError when a robot finds no place in :data:`MAX_START_TRIES` candidates.
    """
    rows = np.asarray(rows, dtype=float).reshape(-1, 6)
    placed = np.zeros((n, 2))
    lim_x, lim_y = half_x - robot_radius, half_y - robot_radius
    contact2 = (2.0 * robot_radius) ** 2
    for i in range(n):
        for _ in range(MAX_START_TRIES):
            if math.isfinite(hi_radius):
                rad = math.sqrt(lo_radius * lo_radius + rng.random() * (hi_radius * hi_radius
                                                                        - lo_radius * lo_radius))
                bearing = math.pi * (2.0 * rng.random() - 1.0)
                x, y = rad * math.cos(bearing), rad * math.sin(bearing)
            else:
                x = lim_x * (2.0 * rng.random() - 1.0)
                y = lim_y * (2.0 * rng.random() - 1.0)
            if abs(x) > lim_x or abs(y) > lim_y or x * x + y * y < lo_radius * lo_radius:
                continue
            if any((x - ox) ** 2 + (y - oy) ** 2 < (orad + robot_radius) ** 2 for ox, oy, orad in discs):
                continue
            if len(rows) and nearest_obstacle(rows, x, y)[0] < robot_radius:
                continue
            d2 = (placed[:i, 0] - x) ** 2 + (placed[:i, 1] - y) ** 2
            if i and d2.min() < contact2:
                continue
            placed[i] = x, y
            break
        else:
            raise ValueError(f"robot {i} of {n} finds no free start place in {MAX_START_TRIES} tries")
    return placed


def build_scenario(params, rng, seed=None):
    """Build the t = 0 world for ``params``, drawing the robots' start from ``rng`` (a Generator).

    ``seed``: the run's seed (default ``params.run.seed``), which a redrawn layout
    (``world.redraw_layout``) derives from.  ``world.start_mode: pose`` puts the (single)
    robot at the configured pose and draws nothing; ``world.source_signal`` other than
    ``none`` adds one static speaker that is also an obstacle disc of ``world.source_radius``.
    """
    w, r = params.world, params.robot
    half_x = w.size / 2.0
    half_y = (w.arena_height or w.size) / 2.0
    seed = params.run.seed if seed is None else seed
    targets, source = layout_for(w, seed=seed, options=layout_options(params))
    shapes = obstacle_rows(w.obstacles)
    if len(shapes):
        reach = pickup_reach(r.radius, params.controller.pickup_margin)
        targets, source = clear_of_obstacles(targets, source, shapes, reach, w, seed, layout_options(params))
    obstacles = np.zeros((0, 3))
    sources = np.zeros((0, 3))
    if w.source_signal != "none":
        kind = SIGNAL_TYPE_CODES[w.source_signal]
        sources = np.array([[w.source_x, w.source_y, kind]], dtype=float)
        if w.source_radius > 0:
            obstacles = np.array([[w.source_x, w.source_y, w.source_radius]])
    if w.start_mode == "pose":
        if w.robots != 1:
            raise ValueError(f"start_mode: pose places one robot, not {w.robots}")
        pos = np.array([[w.start_x, w.start_y]])
        heading = np.array([math.radians(w.start_heading_deg)])
        gap, k = nearest_obstacle(shapes, w.start_x, w.start_y)
        if gap < r.radius:
            raise ValueError(f"start pose ({w.start_x:g}, {w.start_y:g}) m: the robot overlaps "
                             f"world.obstacles[{k}]; start it at least {r.radius:g} m clear of it")
    elif w.start_mode == "rings":
        pos = start_positions(w.robots, w.nest_radius, r.radius, w.start_spacing, shapes,
                              max(half_x, half_y))
    else:
        clear = w.nest_radius + r.radius if w.nest_radius > 0 else 0.0   # touching the nest is no overlap
        annulus = w.start_mode == "annulus"
        if annulus and w.start_outer_radius <= w.start_inner_radius:
            raise ValueError(f"start_outer_radius {w.start_outer_radius} m is not beyond "
                             f"start_inner_radius {w.start_inner_radius} m")
        pos = random_start_positions(
            w.robots, rng, r.radius, max(clear, w.start_inner_radius) if annulus else clear,
            w.start_outer_radius if annulus else math.inf, half_x, half_y,
            [tuple(o) for o in obstacles], shapes)
    if np.any(np.abs(pos[:, 0]) > half_x - r.radius) or np.any(np.abs(pos[:, 1]) > half_y - r.radius):
        raise ValueError(f"{w.robots} robots do not fit around the nest in a {w.size:g} m world")
    outside = (np.abs(targets[:, 0]) > half_x) | (np.abs(targets[:, 1]) > half_y) if len(targets) \
        else np.zeros(0, bool)
    if np.any(outside):
        raise ValueError(f"{int(outside.sum())} targets lie outside the {w.size:g} m world")
    if w.start_mode != "pose":
        heading = rng.uniform(-math.pi, math.pi, size=w.robots)
    return Scenario(half_x=half_x, half_y=half_y, nest_radius=w.nest_radius,
                    robot_x=pos[:, 0].copy(), robot_y=pos[:, 1].copy(), robot_heading=heading,
                    targets=np.asarray(targets, dtype=float).reshape(-1, 2), layout_source=source,
                    obstacle_xyr=obstacles, sources=sources, shapes=shapes,
                    band_edges=tuple(params.run.band_edges))
