"""Random streams of the controller: one generator for a whole swarm, or one per robot.

:func:`repatt_ros.core.policy.controller_step` draws robot ``i``'s numbers from
``rng_at(rng, i)``:

* ``rng`` a ``numpy.random.Generator``: every robot draws from it, in robot order (the
  fast engine's draw order);
* ``rng`` a list made by :func:`robot_streams`: robot ``i`` draws from the ``i``-th
  generator, so that N robots stepped in one call draw exactly the numbers each would
  draw stepped alone with its own generator (the ROS controllers composed in one
  process, :class:`repatt_ros.core.robot_controller.ControllerBatch`).

Compiled by numba, ``rng_at`` resolves at compile time (no cost in the loop), and a
:func:`robot_streams` list is a numba typed List: passing it to a compiled function costs
one object, not one generator per robot (unboxing a Generator costs ~25 us).  The
generators are shared, not copied: a draw in compiled code advances the Python object.
Without numba both are plain Python (:mod:`repatt_ros.core.jit`).
"""
from __future__ import annotations

from repatt_ros.core.jit import item_or_self as rng_at, typed_list

__all__ = ["rng_at", "robot_streams"]


def robot_streams(generators) -> list:
    """One generator per robot (index = robot's row), as the ``rng`` of ``controller_step``.

    ``generators``: numpy Generators, shared (their states advance with the draws).
    """
    out = typed_list(generators)
    if not len(out):
        raise ValueError("robot_streams: no generator given")
    return out
