"""World rules shared by every world: the fast engine, the reference world, the pybullet world.

What a world does with a robot's requests and how a run is scored is written here once;
the numba engine may keep a compiled twin of a rule, tested against the function here.
Units: metres, seconds.
"""
from __future__ import annotations

import math


def goal_count(total: int, fraction: float) -> int:
    """Targets that must be delivered to end a run: ``ceil(fraction * total)``.

    ``total``: targets in the world (>= 0); ``fraction``: ``run.goal_fraction`` in (0, 1].
    """
    return int(math.ceil(fraction * total - 1e-9))
