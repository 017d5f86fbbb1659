#!/usr/bin/env python3
"""Physics time of the pybullet world under other Bullet settings (a benchmark script, not a test).

    python bench/bullet_settings.py                    # 100 robots, table
    python bench/bullet_settings.py --robots 36 --steps 400 --rounds 3 --json

Where the ROS stack's 100-robot step goes (``bench/ros_swarm.py``: physics 7.7 of 17.9 ms,
2026-12-25), and what other settings would save, measured side by side: per setting a
:class:`sim_world.bullet.world.BulletWorld` of the paper scenario's parameters (``--robots``
robots, a 100-m world with 556 targets at 100 robots, else the defaults), every robot
driving at 0.6 m/s and, every 40 steps, 30 % of them turning at a random rate in
[-1, 1] rad/s (seeded); 40 steps of warm-up, then ``--steps`` control steps timed, the
settings interleaved for ``--rounds`` rounds.  Figures: the world's own ``timing``
(``physics``: stepSimulation, ``contacts``: the bumper reading), ms per control step,
median over the rounds, and the ratio of physics time to ``default``'s.

Settings: ``default`` (the world as shipped); ``merged`` (the fixed casters merged into
the base link at load, pybullet's ``URDF_MERGE_FIXED_LINKS``); ``substeps_2`` (physics step
1/80 s: two sub-steps per 40-Hz control step instead of three); ``solver_5`` (5 solver
iterations instead of 10).  Each of the last three changes the simulation, so none is
the world's default; this script only tells their price.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import os
import statistics
import sys
import time

import numpy as np
import pybullet

from repatt_ros.core.params import load_params
from sim_world.bullet import _flush_c_stdio, world as bullet_world

SETTINGS = ("default", "merged", "substeps_2", "solver_5")


class _MergedClient(bullet_world._DirectClient):
    """The world's client, loading every URDF with its fixed links merged into their parents."""

    def loadURDF(self, *args, flags=0, **kwargs):  # noqa: N802 - pybullet's name
        """Load as pybullet does, with ``URDF_MERGE_FIXED_LINKS`` added to ``flags``."""
        return super().__getattr__("loadURDF")(*args, flags=flags | pybullet.URDF_MERGE_FIXED_LINKS, **kwargs)


@contextlib.contextmanager
def _stdout_off():
    """Send fd 1 to /dev/null meanwhile: Bullet prints each merged link on C's stdout (``--json``)."""
    sys.stdout.flush()
    _flush_c_stdio()
    saved = os.dup(1)
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        yield
    finally:
        _flush_c_stdio()
        os.dup2(saved, 1)
        os.close(saved)
        os.close(null)


def make_world(setting: str, params):
    """Return the BulletWorld of ``params`` under ``setting`` (seed 1)."""
    kwargs = {"substeps_2": {"physics_dt": 1.0 / 80.0}, "solver_5": {"solver_iterations": 5}}.get(setting, {})
    client = bullet_world._DirectClient
    if setting == "merged":
        bullet_world._DirectClient = _MergedClient
    try:
        with _stdout_off():
            return bullet_world.BulletWorld(params, seed=1, **kwargs)
    finally:
        bullet_world._DirectClient = client


def time_setting(setting: str, params, steps: int) -> dict:
    """Run one world of ``setting`` for 40 + ``steps`` steps; return ms per step of its timed steps."""
    w = make_world(setting, params)
    n = w.n_robots
    rng = np.random.default_rng(0)

    class Cmd:
        linear = np.full(n, 0.6)
        angular = np.zeros(n)

    try:
        for _ in range(40):
            w.step(Cmd)
        w.timing = {"physics": 0.0, "contacts": 0.0}
        t0 = time.perf_counter()
        for k in range(steps):
            if k % 40 == 0:
                Cmd.angular = rng.uniform(-1.0, 1.0, n) * (rng.random(n) < 0.3)
            w.step(Cmd)
        wall = time.perf_counter() - t0
    finally:
        w.close()
    return {"step": 1e3 * wall / steps, **{k: 1e3 * v / steps for k, v in w.timing.items()}}


def main(argv=None) -> int:
    """Time every setting, interleaved; print a table or one JSON object."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", type=int, default=100)
    ap.add_argument("--steps", type=int, default=400, help="timed control steps per world")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    over = {"world.robots": args.robots}
    if args.robots == 100:
        over.update({"world.size": 100.0, "world.targets": 556})
    params = load_params(overrides=over)
    runs = {s: [] for s in SETTINGS}
    for _ in range(args.rounds):
        for s in SETTINGS:
            runs[s].append(time_setting(s, params, args.steps))
    out = {s: {k: statistics.median(r[k] for r in rs) for k in rs[0]} for s, rs in runs.items()}
    for s in SETTINGS:
        out[s]["physics_ratio"] = out[s]["physics"] / out["default"]["physics"]
    if args.json:
        print(json.dumps({"robots": args.robots, "steps": args.steps, "rounds": args.rounds,
                          "settings": out}))
        return 0
    print(f"{args.robots} robots, {args.steps} steps, median of {args.rounds} rounds, ms per control step")
    print(f"{'setting':<12}{'step':>8}{'physics':>9}{'contacts':>9}{'physics / default':>19}")
    for s, v in out.items():
        print(f"{s:<12}{v['step']:>8.2f}{v['physics']:>9.2f}{v['contacts']:>9.2f}{v['physics_ratio']:>19.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
