"""``repatt-swarm``'s processes: the ROS domain, the controllers and the stop signals.

* :func:`claim_loopback_domain`: DDS on loopback and a ``ROS_DOMAIN_ID`` that no other
  ``repatt-swarm`` on this machine holds (:func:`fresh_domain_id`);
* :func:`node_values` and :func:`start_controllers`: the controllers in one of the
  three modes (composed with the world on the run's Params, ``--workers K`` group
  processes, ``--processes`` one per robot: those two read the run's one params file);
* :class:`Children`: the controller processes (own process group, logs, clean stop) and
  the report of the first one that died;
* :class:`StopFlag`: SIGINT / SIGTERM as a flag the run loop reads.

Nothing here imports rclpy at module level: the domain is claimed before rclpy starts.
"""
from __future__ import annotations

import fcntl
import os
from pathlib import Path
import signal
import subprocess
import sys
import tempfile
import time

from repatt_ros.common.processes import die_with_parent
from repatt_ros.core.run_params import write_params_file
from repatt_ros.ros.controller_group import compose
from repatt_ros.ros.wire import topics

#: s a stopped controller process gets to exit after SIGINT before it is killed
STOP_TIMEOUT_S = 5.0
#: lines of a dead controller process's log quoted in the error
LOG_TAIL_LINES = 5
#: the range of ROS_DOMAIN_ID values :func:`fresh_domain_id` picks from
DOMAIN_IDS = (1, 99)

_DOMAIN_LOCK = None   # the open lock file of the domain id this process holds


def fresh_domain_id(low: int = DOMAIN_IDS[0], high: int = DOMAIN_IDS[1]) -> int:
    """Return a ROS_DOMAIN_ID in [low, high] that no other repatt-swarm on this machine holds.

    Each id is claimed by an exclusive ``flock`` on ``$TMPDIR/repatt_ros_domain_<id>.lock``
    kept until this process exits, so parallel runs never share a domain (they would
    cross-talk: the same topic names).  The search starts at an offset from the pid.
    """
    global _DOMAIN_LOCK
    span = high - low + 1
    start = os.getpid() % span
    for k in range(span):
        dom = low + (start + k) % span
        f = open(Path(tempfile.gettempdir()) / f"repatt_ros_domain_{dom}.lock", "w")
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.close()
            continue
        _DOMAIN_LOCK = f
        return dom
    raise RuntimeError(f"every ROS_DOMAIN_ID in {low}..{high} is held by another repatt-swarm")


def claim_loopback_domain(domain_id: int | None) -> int:
    """Set ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and ``ROS_DOMAIN_ID``; return the domain id.

    ``ROS_DOMAIN_ID`` is ``domain_id``, or a fresh one when None, set in this process's
    environment, which the children inherit.
    """
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    dom = domain_id if domain_id is not None else fresh_domain_id()
    os.environ["ROS_DOMAIN_ID"] = str(dom)
    return dom


def ros_arg(value) -> str:
    """Return a parameter value as ``--ros-args -p name:=value`` spells it (YAML)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


class Children:
    """Controller processes: started in their own process group (Ctrl-C reaches this one only).

    Logs in a temporary folder, stopped with SIGINT then SIGKILL.  ``respawn`` (as a launch
    file's ``respawn=True``): :meth:`respawn_dead` starts a child that exited again, with the
    same command line (its log appended to); :attr:`respawns` lists each restart.
    """

    def __init__(self, respawn: bool = False):
        self.procs: list[tuple[str, subprocess.Popen, Path]] = []
        self.logdir = Path(tempfile.mkdtemp(prefix="repatt-swarm-"))
        self.respawn = respawn
        self.argv: dict[str, list[str]] = {}
        #: one entry per restart: {name, pid, exit_code, sim_time_s, new_pid}
        self.respawns: list[dict] = []

    def _popen(self, name: str, argv: list[str], mode: str) -> tuple[subprocess.Popen, Path]:
        log = self.logdir / f"{name}.log"
        with open(log, mode) as f:
            proc = subprocess.Popen(argv, stdout=f, stderr=subprocess.STDOUT, env=os.environ.copy(),
                                    process_group=0, preexec_fn=die_with_parent)
        return proc, log

    def start(self, name: str, argv: list[str]) -> None:
        proc, log = self._popen(name, argv, "wb")
        self.argv[name] = list(argv)
        self.procs.append((name, proc, log))

    def respawn_dead(self, sim_time: float) -> list[str]:
        """Start every child that has exited again; return one line per restart.

        ``sim_time``: the world's time now (s), recorded in :attr:`respawns`.
        """
        lines = []
        for k, (name, proc, _) in enumerate(self.procs):
            code = proc.poll()
            if code is None:
                continue
            new, log = self._popen(name, self.argv[name], "ab")
            self.procs[k] = (name, new, log)
            self.respawns.append({"name": name, "pid": proc.pid, "exit_code": code,
                                  "sim_time_s": round(sim_time, 3), "new_pid": new.pid})
            lines.append(f"controller process {name} (pid {proc.pid}) exited with code {code} at "
                         f"sim time {sim_time:.2f} s; started again (pid {new.pid})")
        return lines

    def dead(self):
        """(name, pid, exit code, log tail) of the first child that has exited, or None."""
        for name, proc, log in self.procs:
            code = proc.poll()
            if code is not None:
                tail = log.read_text(errors="replace").strip().splitlines()[-LOG_TAIL_LINES:]
                return name, proc.pid, code, tail
        return None

    def death_report(self, sim_time: float) -> str | None:
        """Return the error message for the first child that has exited, or None while all run.

        The message names the child, its pid, exit code and the last lines of its log;
        ``sim_time`` in s.
        """
        died = self.dead()
        if not died:
            return None
        name, pid, code, tail = died
        msg = (f"controller process {name} (pid {pid}) exited with code {code} at "
               f"sim time {sim_time:.2f} s; stopping the swarm")
        if tail:
            msg += "\n  its last lines:\n    " + "\n    ".join(tail)
        return msg

    def stop(self, timeout: float = STOP_TIMEOUT_S) -> None:
        """Send SIGINT to every running child, then SIGKILL to those still running after ``timeout`` s."""
        for _, proc, _ in self.procs:
            if proc.poll() is None:
                try:
                    proc.send_signal(signal.SIGINT)
                except ProcessLookupError:
                    pass
        end = time.monotonic() + timeout
        for _, proc, _ in self.procs:
            try:
                proc.wait(timeout=max(0.0, end - time.monotonic()))
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def groups(n: int, k: int) -> list[list[int]]:
    """Return robots 0..n-1 dealt round-robin into ``k`` groups, 1 <= k <= n."""
    k = max(1, min(k, n))
    return [list(range(n))[g::k] for g in range(k)]


class StopFlag:
    """SIGINT / SIGTERM set a flag the main loop reads.

    An exception raised by the handler could land inside a node's callback.
    """

    signal = None

    @classmethod
    def handler(cls, signum, frame):
        cls.signal = signum

    @classmethod
    def install(cls) -> None:
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, cls.handler)


def node_values(params, extra: dict, lockstep: bool = True) -> dict:
    """Return the controllers' own node parameters (besides robot_id, frame_prefix), checked and typed.

    The seed of the run's Params ``params``, ``lockstep`` (False for a free-running swarm),
    sim time, and the controller_node parameters ``extra`` (``--set watchdog_timeout=2``);
    the Rep-Att keys stay in ``params``, which every controller gets whole (checked already).
    """
    from repatt_ros.ros.node_params import check_values  # lazy: rclpy (node_params): see the module doc
    return check_values("controller_node", {"seed": params.run.seed, "lockstep": lockstep,
                                            "use_sim_time": True, **extra})


def start_controllers(args, params, values: dict, children: Children, nodes: list) -> str:
    """Start one controller per robot on the run's Params ``params`` and own node parameters ``values``.

    Returns the mode.  ``--processes``: one ``controller_node`` process each ("processes");
    ``--workers K``: K ``controller_group`` processes (both read the run's one params file,
    written here once: :func:`repatt_ros.core.run_params.write_params_file`); otherwise nodes
    composed in this process on ``params`` itself, appended to ``nodes`` (both "composed").
    """
    robots = params.world.robots
    if args.processes or args.workers > 0:
        params_file = write_params_file(params, children.logdir / "params.yaml")
    if args.processes:
        for i in range(robots):
            argv = [sys.executable, "-m", "repatt_ros.ros.controller_node", "--ros-args",
                    "-r", f"__ns:={topics.robot_namespace(i)}", "-p", f"robot_id:={i}",
                    "-p", f"frame_prefix:={topics.robot_frame_prefix(i)}",
                    "-p", f"params_file:={params_file}"]
            for k, v in values.items():
                argv += ["-p", f"{k}:={ros_arg(v)}"]
            children.start(f"robot_{i}", argv)
        return "processes"
    if args.workers > 0:
        own = [f"{k}={ros_arg(v)}" for k, v in values.items() if k not in ("seed", "lockstep")]
        for g, group in enumerate(groups(robots, args.workers)):
            argv = [sys.executable, "-m", "repatt_ros.ros.controller_group",
                    "--robots", ",".join(map(str, group)), "--params", str(params_file),
                    "--seed", str(values["seed"])]
            argv += [a for item in own for a in ("--set", item)]
            argv += ["--no-batch"] if getattr(args, "no_batch", False) else []
            children.start(f"group_{g}", argv)
        return "composed"
    # free-running controllers step on their own (a lockstep batch waits for every node's step)
    nodes += compose(range(robots), params, values, batch=not getattr(args, "no_batch", False)
                     and not getattr(args, "free_running", False))
    return "composed"
