"""``python -m sim_world.warm_kernels``: compile the kernels the default runs use into numba's cache.

``make setup`` runs it once, so that the first ``repatt-sim``, ``repatt-experiments`` or
``repatt-swarm`` after it loads its kernels from the cache (about a second) instead of
compiling them (tens of seconds).  One line per kernel on stderr, with its compile time::

    warm: engine step (repatt-sim, repatt-experiments) ... 24.8 s
    warm: controller, one robot (controller node) ... 6.1 s

The engine's step is compiled once for every configuration: the option codes are values
(:class:`repatt_ros.core.params.CoreParams`), not part of its type.  A kernel already in
the cache takes well under a second.  ``--json`` prints ``{kernel name: seconds}``.
Without numba (``REPATT_NO_JIT=1``) there is nothing to compile.
"""
from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from repatt_ros.core import compile_notice
from repatt_ros.core.jit import cache_dir, HAVE_NUMBA
from repatt_ros.core.params import load_params
from repatt_ros.core.policy import controller_step, make_command, make_controller_state, make_observation
from repatt_ros.core.robot_controller import RobotController
from repatt_ros.core.signals import sense_intensities
from repatt_ros.core.streams import robot_streams
from sim_world.engine.simulation import Simulation


def _engine():
    Simulation(load_params(overrides=["world.robots=2", "world.targets=2"]), seed=0)


def _controller_one():
    RobotController(load_params()).step(0.0, 0.0, 0.0)


def _controller_batch():
    p = load_params()
    core = p.core()
    rngs = robot_streams([np.random.default_rng(i) for i in range(2)])
    controller_step(make_controller_state(2, core.queue), make_observation(2), make_command(2), core, rngs)


def _microphones():
    core = load_params().core()
    x = np.zeros(2)
    sense_intensities(x, x.copy(), np.zeros(2), np.zeros(2), np.zeros((2, 2), dtype=np.bool_), True, core,
                      np.random.default_rng(0), np.zeros((2, 2)))


#: (name, what compiles it): the kernels of repatt-sim / repatt-experiments, the controller node,
#: the composed controllers of repatt-swarm and the pybullet world's microphones
KERNELS = (
    ("engine step (repatt-sim, repatt-experiments)", _engine),
    ("controller, one robot (controller node)", _controller_one),
    ("controller batch (composed controller nodes)", _controller_batch),
    ("microphones (pybullet world)", _microphones),
)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m sim_world.warm_kernels", description=__doc__.split("\n")[0])
    ap.add_argument("--json", action="store_true", help="print {kernel: seconds} as one JSON object")
    args = ap.parse_args(argv)
    if not HAVE_NUMBA:
        print("warm: numba is off (REPATT_NO_JIT or not installed): nothing to compile", file=sys.stderr)
        if args.json:
            print(json.dumps({}))
        return 0
    times = {}
    compile_notice.quiet()       # each "warm: KERNEL ... N s" line says it (a notice would split it)
    print(f"warm: numba cache {cache_dir()}", file=sys.stderr)
    for name, make in KERNELS:
        print(f"warm: {name} ...", end=" ", file=sys.stderr, flush=True)
        t0 = time.perf_counter()
        make()
        times[name] = time.perf_counter() - t0
        print(f"{times[name]:.1f} s", file=sys.stderr, flush=True)
    if args.json:
        print(json.dumps(times))
    return 0


if __name__ == "__main__":
    sys.exit(main())
