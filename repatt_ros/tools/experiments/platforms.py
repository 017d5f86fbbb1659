"""Where an experiment's runs run: the fast engine or the ROS 2 + pybullet stack.

An experiment definition names ``platform: engine | ros`` (default ``engine``) or has an
axis ``platform: [engine, ros]``; ``repatt-experiments run NAME --platform ros`` runs a
definition's cells on the ROS stack.  Both platforms take the same arguments (the cell's
overrides and the run's seed, from :func:`repatt_ros.tools.experiments.definitions.run_seed`) and
give the same fields of a results row (:func:`run_on`), so the orchestrator, its table,
its resumption, Dask and the reports do not care which one ran.

A ROS run (:func:`run_ros`) is one ``repatt-swarm`` process: the world node and every
controller node composed in it, lockstep, DDS on loopback
(``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``) and a ``ROS_DOMAIN_ID`` that it claims on its
machine (:func:`repatt_ros.tools.swarm.processes.fresh_domain_id`), ``--json``.  The run's
parameters go over as one params file (every key of config/params.yaml with the cell's
overrides: :func:`write_run_params`, :func:`repatt_ros.core.run_params.write_params_file`),
not as a flag list; repatt-swarm, the run's edge, reads and checks it (``--config``).  The
process runs in its own process group, dies with the process that started it
(``PR_SET_PDEATHSIG``: a killed worker leaves no swarm holding a domain id) and is killed
after a time limit (:func:`ros_time_limit`).
"""
from __future__ import annotations

import ctypes
import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import tempfile
import time

import repatt_ros
from repatt_ros import __version__
from repatt_ros.core.params import load_params
from repatt_ros.core.run_params import write_params_file
from repatt_ros.tools.experiments.definitions import band_names, config_hash

#: the platforms a run may run on
#: wall seconds a ROS run may take at least, and per simulated second of its time cap
ROS_LIMIT_MIN_S, ROS_LIMIT_PER_SIM_S = 600.0, 2.0


class RunFailed(RuntimeError):
    """A run that did not produce its row (a ROS run that failed or ran out of time)."""


def ros_time_limit(time_cap: float) -> float:
    """Wall seconds a ROS run of ``time_cap`` simulated seconds may take before it is killed."""
    return max(ROS_LIMIT_MIN_S, ROS_LIMIT_PER_SIM_S * float(time_cap))


def write_run_params(params, folder: Path) -> Path:
    """Write every key of ``params`` (a Params) to ``folder``/params.yaml; return the path."""
    return write_params_file(params, Path(folder) / "params.yaml")


def swarm_command(params_file: Path, seed: int, progress_file=None) -> list[str]:
    """Return the ``repatt-swarm`` command line of one run: its params file, its seed, composed, JSON.

    ``progress_file``: where the swarm keeps its progress (``--progress-file``: sim time ...).
    """
    return [sys.executable, "-m", "repatt_ros.tools.swarm", "--config", str(params_file),
            "--seed", str(seed), "--workers", "0", "--json", "--no-progress",
            *(["--progress-file", str(progress_file)] if progress_file else [])]


def same_code(cmd: list[str], env: dict) -> tuple[list[str], dict]:
    """Return ``cmd`` and ``env`` so that the child imports the repatt_ros this process imported.

    ``python -m`` puts the working directory first on ``sys.path``; from another checkout
    the swarm would run other code than the row's ``commit`` names.  ``-P`` takes the
    working directory off, and ``PYTHONPATH`` starts with the folder holding this
    process's ``repatt_ros`` (a checkout, or site-packages of an install).
    """
    root = str(Path(repatt_ros.__file__).resolve().parents[1])
    path = env.get("PYTHONPATH")
    return [cmd[0], "-P", *cmd[1:]], {**env, "PYTHONPATH": root + (os.pathsep + path if path else "")}


def _child_setup() -> None:
    """In the child: its own process group, and SIGKILL when the parent dies (Linux)."""
    os.setsid()
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)   # PR_SET_PDEATHSIG
    except OSError:
        pass


def swarm_summary(params, seed: int, time_limit: float | None = None,
                  progress_file=None) -> tuple[dict, float]:
    """Run ``repatt-swarm`` on ``params`` (a Params) with ``seed``: (its ``--json`` summary, wall s).

    Raises :class:`RunFailed` with the swarm's last line of stderr when it exits non-zero
    or runs longer than ``time_limit`` wall seconds (default :func:`ros_time_limit`).
    ``progress_file``: the swarm's ``--progress-file`` (its sim time while it runs).
    """
    limit = time_limit or ros_time_limit(params.run.time_cap)
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.pop("ROS_DOMAIN_ID", None)          # repatt-swarm claims a free one on this machine
    with tempfile.TemporaryDirectory(prefix="repatt-ros-run-") as tmp:
        cmd, env = same_code(swarm_command(write_run_params(params, Path(tmp)), seed, progress_file), env)
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                                preexec_fn=_child_setup)
        try:
            out, err = proc.communicate(timeout=limit)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
            raise RunFailed(f"ROS run seed {seed}: repatt-swarm ran longer than {limit:.0f} s "
                            "(wall) and was killed") from None
        finally:
            if proc.poll() is None:          # interrupted while waiting: take the swarm with us
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        wall = time.perf_counter() - t0
    if proc.returncode != 0:
        last = (err.strip().splitlines() or ["(no stderr)"])[-1]
        raise RunFailed(f"ROS run seed {seed}: repatt-swarm exited {proc.returncode}: {last}")
    return json.loads(out), wall              # one JSON document: nothing else on stdout


def run_ros(overrides: dict, seed: int, time_limit: float | None = None, progress_file=None) -> dict:
    """One run on the ROS 2 + pybullet stack (``repatt-swarm``); the fields of a results row.

    ``overrides``: {section.key: value} over config/params.yaml; ``seed``: the run seed;
    ``time_limit``: wall seconds before the swarm is killed (default
    :func:`ros_time_limit` of the run's time cap); ``progress_file``: where the swarm keeps
    its progress while it runs (:func:`swarm_command`).  Raises :class:`RunFailed` when the swarm
    fails.  ``wall_time`` is the whole process's (start-up included); ``real_time_factor``
    is the summary's (the run loop's simulated / wall time).
    """
    params = load_params(overrides={**overrides, "run.seed": int(seed)})
    s, wall = swarm_summary(params, seed, time_limit, progress_file)
    bands = {}
    if s.get("band_fractions"):
        bands = dict(zip(band_names(s["band_edges"]), (repr(float(f)) for f in s["band_fractions"])))
    w = params.world
    rtf = s.get("real_time_factor")
    return {**bands, "seed": int(seed), "distribution": w.distribution, "variant": params.controller.variant,
            "comm": params.signal.comm, "queue": params.signal.queue, "world_size": w.size,
            "robots": w.robots, "targets": int(s["total_targets"]),
            "t90": "" if s["t90"] is None else repr(float(s["t90"])), "censored": bool(s["censored"]),
            "delivered": int(s["delivered"]), "total_targets": int(s["total_targets"]),
            "sim_time": repr(float(s["sim_time"])), "wall_time": f"{wall:.4f}",
            "real_time_factor": "" if rtf is None else f"{float(rtf):.3f}",
            "config_hash": config_hash(params), "version": __version__, "platform": "ros"}


def run_engine(overrides: dict, seed: int) -> dict:
    """One fast-engine run of the given parameter overrides; the fields of a row."""
    from sim_world.engine.simulation import Simulation  # lazy: start-up, the numba engine (0.17 s)
    params = load_params(overrides=overrides)
    res = Simulation(params, seed).run()
    bands = dict(zip(band_names(res.band_edges), (repr(f) for f in res.band_fractions))) \
        if res.band_fractions else {}
    return {**bands, "seed": seed, "distribution": res.distribution, "variant": res.variant,
            "comm": res.comm, "queue": res.queue, "world_size": res.world_size,
            "robots": res.robots, "targets": res.total_targets,
            "t90": "" if res.t90 is None else repr(res.t90), "censored": res.censored,
            "delivered": res.delivered, "total_targets": res.total_targets,
            "sim_time": repr(res.sim_time), "wall_time": f"{res.wall_time:.4f}",
            "real_time_factor": f"{res.sim_time / res.wall_time:.1f}" if res.wall_time > 0 else "",
            "config_hash": config_hash(params), "version": __version__, "platform": "engine"}


def run_on(platform: str, overrides: dict, seed: int, time_limit: float | None = None,
           progress_file=None) -> dict:
    """One run of ``overrides`` with ``seed`` on ``platform``; the fields of a results row.

    ``progress_file``: a ROS run keeps its progress there while it runs (the engine's: unused).
    """
    if platform == "ros":
        return run_ros(overrides, seed, time_limit, progress_file)
    return run_engine(overrides, seed)
