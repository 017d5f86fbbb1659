"""``repatt-swarm``: a Rep-Att swarm on the ROS 2 stack (:mod:`repatt_ros.tools.swarm.cli`).

:mod:`.cli` the command, :mod:`.processes` the domain id, controller processes and stop
signals, :mod:`.loop` the run loop, :mod:`.recording` the MCAP recording and run
metadata, :mod:`.summary` T90, the summary and the final snapshot.
``python -m repatt_ros.tools.swarm`` runs the command.
"""
import importlib


def __getattr__(name):
    """Return ``main`` or ``build_parser`` of :mod:`.cli` (the console script's entry point)."""
    if name in ("main", "build_parser"):
        return getattr(importlib.import_module(__name__ + ".cli"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
