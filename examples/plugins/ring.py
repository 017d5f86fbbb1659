"""Distribution ``ring``: targets on a ring of radius ``ring.radius`` around the nest.

A plugin file: ``--plugin examples/plugins/ring.py --distribution ring --set ring.radius=8``
(``repatt-sim``, ``repatt-swarm``), or ``plugins: [...]`` and ``world.distribution: ring`` in
an experiment definition.  Targets are uniform in angle and uniform across a band
``ring.width`` m wide centred on the radius (world frame, nest at the origin, m).  The ring
must fit in the arena, clear of its walls by ``world.uniform_margin`` and of the nest's edge:
otherwise the layout says so in one line.
"""
from __future__ import annotations

import math

import numpy as np

from repatt_ros.core.plugins import Plugin
from repatt_ros.core.spec import Spec
from sim_world.layouts import Layout


def generate_ring(rng, n_targets, world, options):
    """Return float [n_targets, 2] target positions (m): per target U(0,1) for the angle, then the radius."""
    radius, width = options["radius"], options["width"]
    inner, outer = radius - width / 2.0, radius + width / 2.0
    room = world.size / 2.0 - world.uniform_margin
    if outer > room or inner < world.nest_radius + world.uniform_margin:
        raise ValueError(f"ring.radius {radius:g} m (width {width:g} m) does not fit between the nest "
                         f"({world.nest_radius:g} m) and the walls of a {world.size:g} m arena "
                         f"(margin {world.uniform_margin:g} m)")
    angle = 2.0 * math.pi * rng.random(n_targets)
    r = inner + width * rng.random(n_targets)
    return np.column_stack([r * np.cos(angle), r * np.sin(angle)])


PLUGIN = Plugin(
    layouts={"ring": Layout(generate_ring, "targets on a ring around the nest", section="ring")},
    sections={"ring": {"radius": Spec(float, "m", lo=0.0, lo_open=True, hi=10000.0, default=10.0),
                       "width": Spec(float, "m", lo=0.0, hi=1000.0, default=1.0)}},
    description="the ring layout (docs/extending.md)",
)
