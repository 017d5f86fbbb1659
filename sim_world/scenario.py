"""The initial world of a run: arena, nest, robots' start poses, targets, static sources.

Shared by the fast engine (:mod:`sim_world.engine.kernels`) and the reference world
(:mod:`sim_world.engine.reference`), so both start from the very same state.

World frame: x right, y up, metres, nest at the origin; the arena is the
rectangle ``[-half_x, half_x] x [-half_y, half_y]`` (a square of side
``world.size`` for the swarm experiments).  Robots start on rings around the
nest, ``world.start_spacing`` apart, with headings U(-pi, pi) drawn first from the
run's generator.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from repatt_ros.core.options import SIGNAL_TYPE_CODES
from sim_world.layouts import layout_for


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
    obstacle_xyr: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # [o, 3]: x, y, radius
    sources: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))       # [s, 3]: x, y, type k

    @property
    def n_robots(self) -> int:
        return len(self.robot_x)


def start_positions(n, nest_radius, robot_radius, spacing):
    """``n`` start positions on rings around the nest, float [n, 2], no two closer than ``spacing``."""
    if spacing < 2.0 * robot_radius:
        raise ValueError(f"start_spacing {spacing} m is less than a robot's diameter")
    out = []
    ring = 0
    while len(out) < n:
        r = nest_radius + robot_radius + 0.5 * spacing + ring * spacing
        count = max(1, int(2.0 * math.pi * r / spacing))
        offset = 0.5 * ring  # stagger the rings
        for c in range(count):
            if len(out) == n:
                break
            a = 2.0 * math.pi * (c + offset) / count
            out.append((r * math.cos(a), r * math.sin(a)))
        ring += 1
    return np.asarray(out, dtype=float).reshape(n, 2)


def build_scenario(params, rng):
    """The t = 0 world for ``params``; draws the robots' headings from ``rng`` (a numpy Generator).

    ``world.start_mode: pose`` puts the (single) robot at the configured pose and draws
    nothing; ``world.source_signal`` other than ``none`` adds one static speaker that is
    also an obstacle disc of ``world.source_radius``.
    """
    w, r = params.world, params.robot
    half_x = w.size / 2.0
    half_y = (w.arena_height or w.size) / 2.0
    targets, source = layout_for(w, seed=params.run.seed)
    if w.start_mode == "pose":
        if w.robots != 1:
            raise ValueError(f"start_mode: pose places one robot, not {w.robots}")
        pos = np.array([[w.start_x, w.start_y]])
        heading = np.array([math.radians(w.start_heading_deg)])
    else:
        pos = start_positions(w.robots, w.nest_radius, r.radius, w.start_spacing)
    if np.any(np.abs(pos[:, 0]) > half_x - r.radius) or np.any(np.abs(pos[:, 1]) > half_y - r.radius):
        raise ValueError(f"{w.robots} robots do not fit around the nest in a {w.size:g} m world")
    outside = (np.abs(targets[:, 0]) > half_x) | (np.abs(targets[:, 1]) > half_y) if len(targets) \
        else np.zeros(0, bool)
    if np.any(outside):
        raise ValueError(f"{int(outside.sum())} targets lie outside the {w.size:g} m world")
    if w.start_mode != "pose":
        heading = rng.uniform(-math.pi, math.pi, size=w.robots)
    obstacles = np.zeros((0, 3))
    sources = np.zeros((0, 3))
    if w.source_signal != "none":
        kind = SIGNAL_TYPE_CODES[w.source_signal]
        sources = np.array([[w.source_x, w.source_y, kind]], dtype=float)
        if w.source_radius > 0:
            obstacles = np.array([[w.source_x, w.source_y, w.source_radius]])
    return Scenario(half_x=half_x, half_y=half_y, nest_radius=w.nest_radius,
                    robot_x=pos[:, 0].copy(), robot_y=pos[:, 1].copy(), robot_heading=heading,
                    targets=np.asarray(targets, dtype=float).reshape(-1, 2), layout_source=source,
                    obstacle_xyr=obstacles, sources=sources,
                    band_edges=tuple(params.run.band_edges))
