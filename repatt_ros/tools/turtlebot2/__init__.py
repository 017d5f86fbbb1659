"""``repatt-turtlebot2``: one Turtlebot2 experiment or its rehearsal (:mod:`repatt_ros.tools.turtlebot2.cli`).

:mod:`.cli` the command, :mod:`.plan` the processes of a run, :mod:`.processes` starting
and stopping them, :mod:`.recorder` the run's MCAP recorder
(``python -m repatt_ros.tools.turtlebot2.recorder``).
``python -m repatt_ros.tools.turtlebot2`` runs the command.
"""
import importlib


def __getattr__(name):
    """Return ``main`` or ``build_parser`` of :mod:`.cli` (the console script's entry point)."""
    if name in ("main", "build_parser"):
        return getattr(importlib.import_module(__name__ + ".cli"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
