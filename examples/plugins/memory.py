"""Variant ``memory``: after a deposit, drive back towards the last pick-up site, then search as Rep-Att.

A plugin file: nothing of the package is edited.  Load it with ``--plugin
examples/plugins/memory.py`` (``repatt-sim``, ``repatt-swarm``, ``repatt-turtlebot2``,
``repatt-replay check``) or ``plugins: [examples/plugins/memory.py]`` in an experiment
definition, then select ``--variant memory``.

The behaviour: Rep-Att's flags (selective repulsion and attraction) and a memory per robot,
the position where its last pick-up finished (world frame, nest at the origin, m).  After a
deposit the robot, searching, drives straight to that site instead of walking at random
(the ``search`` hook; bumps, targets in view and homing take over as usual); within
``memory.arrive_radius`` m of it, or once it acquires a target, it searches as Rep-Att.
Only what a real robot has is used: its odometry pose and its own pick-ups and deposits.
No random draws of its own.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from repatt_ros.core.extension import Extension
from repatt_ros.core.jit import njit
from repatt_ros.core.options import ACQUIRING
from repatt_ros.core.plugins import Plugin
from repatt_ros.core.policy import rotate_towards, wrap_angle
from repatt_ros.core.spec import Spec
from repatt_ros.core.variants import Variant, VariantFlags


class MemoryState(NamedTuple):
    """Per robot (index first): the last pick-up site and whether the robot is going back to it."""

    site_x: np.ndarray     # float [n], m, where the last pick-up finished
    site_y: np.ndarray     # float [n], m
    has_site: np.ndarray   # bool [n], a pick-up has finished since the start
    returning: np.ndarray  # bool [n], driving back to the site


class MemoryOptions(NamedTuple):
    """The variant's parameters (params section ``memory``)."""

    arrive_radius: float   # m, the site is reached within this distance


def make_memory(n: int) -> MemoryState:
    """Return a fresh memory for ``n`` robots: no site yet."""
    return MemoryState(np.zeros(n), np.zeros(n), np.zeros(n, dtype=np.bool_), np.zeros(n, dtype=np.bool_))


@njit(cache=False)
def search(ext, i, x, y, heading, rotating, goal, p):
    """While returning: rotate to the site, drive to it; reached (or not returning): Rep-Att's walk."""
    m = ext.memory
    if not m.returning[i]:
        return False, 0.0, 0.0, rotating, goal
    dx = m.site_x[i] - x
    dy = m.site_y[i] - y
    if math.sqrt(dx * dx + dy * dy) <= ext.options.arrive_radius:
        m.returning[i] = False
        return False, 0.0, 0.0, rotating, goal
    bearing = math.atan2(dy, dx)
    if abs(wrap_angle(bearing - heading)) > p.heading_tolerance:
        return True, 0.0, rotate_towards(bearing, heading, p), False, goal
    return True, p.speed, 0.0, False, goal


@njit(cache=False)
def after(ext, i, x, y, heading, mode, carried, n_seen, pickup, finish, deposit, p):
    """Remember where a pick-up finished; go back there after a deposit; stop once acquiring."""
    m = ext.memory
    if finish:
        m.site_x[i] = x
        m.site_y[i] = y
        m.has_site[i] = True
    if deposit and m.has_site[i]:
        m.returning[i] = True
    elif mode == ACQUIRING:
        m.returning[i] = False


PLUGIN = Plugin(
    variants={"memory": Variant(
        VariantFlags(repel=True, attract=True, repeller=False),
        "Rep-Att that drives back to its last pick-up site after each deposit",
        extension=Extension(MemoryState, make_memory, MemoryOptions, search=search, after=after),
        section="memory")},
    sections={"memory": {"arrive_radius": Spec(float, "m", lo=0.0, hi=100.0, default=0.5)}},
    description="the memory variant (docs/extending.md)",
)
