"""Moved: the experiments live in :mod:`repatt_ros.tools.experiments` (the tools floor).

Only :mod:`sim_world.experiments.cli` is left here, to refuse the old command line with
the new one (``repatt-experiments`` itself is unchanged).
"""
