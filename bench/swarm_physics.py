#!/usr/bin/env python3
"""The whole ROS 2 swarm (``repatt-swarm``) with cheaper pybullet settings, to see how fast it could get.

    python bench/swarm_physics.py --settings all -- --robots 100 --world-size 100 --targets 556
        --time-cap 20 --seed 1 --json      (one line)
    python bench/swarm_physics.py --settings default -- --robots 36 --time-cap 30 --seed 1 --json

Runs ``repatt-swarm`` in this process with the settings ``bench/bullet_settings.py`` measures on
the physics alone, applied to every :class:`sim_world.bullet.world.BulletWorld` the swarm makes:
``merged`` (the casters merged into the base at load, ``URDF_MERGE_FIXED_LINKS``), ``substeps_2``
(two physics steps per control step instead of three), ``solver_5`` (5 solver iterations instead
of 10), ``all`` (the three) or ``default`` (none).  Each changes the physics, so every ROS run's
bits: a measurement of the floor of issue 30 item 3 (100 robots at 4x), not a setting of the
package.  ``repatt-swarm`` keeps DDS on loopback in a ROS domain of its own, as always.
Prints what ``repatt-swarm`` prints (``--json``: its real-time factor and ``step_budget_ms``).
"""
from __future__ import annotations

import argparse
import importlib.util
from pathlib import Path
import runpy
import sys

from sim_world.bullet import world as bullet_world

_SPEC = importlib.util.spec_from_file_location("bullet_settings",
                                               Path(__file__).with_name("bullet_settings.py"))
bullet_settings = importlib.util.module_from_spec(_SPEC)    # bench/bullet_settings.py beside this file
_SPEC.loader.exec_module(bullet_settings)

CHOICES = ("default", "merged", "substeps_2", "solver_5", "all")


def patch(settings: set) -> None:
    """Make every BulletWorld from now on with ``settings`` (names of :data:`CHOICES`)."""
    init = bullet_world.BulletWorld.__init__
    every = "all" in settings

    def cheaper(self, params, seed=None, physics_dt=bullet_world.PHYSICS_DT, urdf_path=None,
                max_wheel_torque=None, solver_iterations=bullet_world.SOLVER_ITERATIONS, **kw):
        if every or "substeps_2" in settings:
            physics_dt = params.core().dt / 2
        if every or "solver_5" in settings:
            solver_iterations = 5
        args = (self, params, seed, physics_dt, urdf_path, max_wheel_torque, solver_iterations)
        if not (every or "merged" in settings):
            return init(*args, **kw)
        plain = bullet_world._DirectClient
        bullet_world._DirectClient = bullet_settings._MergedClient
        try:
            with bullet_settings._stdout_off():    # Bullet prints each merged link on C's stdout
                return init(*args, **kw)
        finally:
            bullet_world._DirectClient = plain

    bullet_world.BulletWorld.__init__ = cheaper


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    swarm_args = argv[argv.index("--") + 1:] if "--" in argv else []
    own = argv[:argv.index("--")] if "--" in argv else argv
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                 epilog="After --: repatt-swarm's own arguments, for example --robots 100 "
                                        "--world-size 100 --targets 556 --time-cap 20 --workers 0 "
                                        "--seed 1 --json")
    ap.add_argument("--settings", default="all",
                    help="comma-separated, of " + ", ".join(CHOICES) + " (default: all)")
    args = ap.parse_args(own)
    settings = set(args.settings.split(","))
    if not settings <= set(CHOICES):
        ap.error(f"--settings: unknown {sorted(settings - set(CHOICES))}; choose from {', '.join(CHOICES)}")
    if settings != {"default"}:
        patch(settings)
    sys.argv = ["repatt-swarm"] + swarm_args
    try:
        runpy.run_module("repatt_ros.tools.swarm", run_name="__main__")
    except SystemExit as stop:
        return int(stop.code or 0)
    return 0


if __name__ == "__main__":
    sys.exit(main())
