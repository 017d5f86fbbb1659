r"""``repatt-swarm``: a Rep-Att swarm on the ROS 2 stack (pybullet world + controller nodes).

    repatt-swarm --robots 36 --distribution two_clusters --variant rep_att --comm ideal \
        --queue 1 --world-size 50 --targets 200 --seed 1 --until-fraction 0.9 \
        --time-cap 3000 --record run.mcap [--processes] [--json]

Starts the pybullet ``world_node`` (in this process, lockstep) and one lockstep
``controller_node`` per robot, with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and a
fresh ``ROS_DOMAIN_ID`` (unless ``--domain-id`` gives one), so DDS stays on loopback
and parallel runs do not cross-talk.  Where the controllers run:

* default (composed): every controller node composed with the world on one executor
  in this process (``--workers 0``, the fastest on a 2-core machine: bench/ros_swarm.py
  measures the modes), their messages delivered in process
  (:mod:`repatt_ros.ros.wire.local_bus`, as rclcpp's intra-process communication does; on DDS
  too whenever a subscriber outside the process listens; ``--no-local-bus``: over DDS
  only), or ``--workers
  K`` processes of :mod:`repatt_ros.ros.controller_group`, the robots split evenly, each
  group of nodes on one executor;
* ``--processes``: one process per robot (``python -m repatt_ros.ros.controller_node``), as
  on real robots.

``--free-running``: the world steps on the wall clock at ``robot.control_rate`` with the
latest commands (world and controllers with ``lockstep`` false), as real robots do; a robot
that got no ``cmd_vel`` for ``cmd_vel_timeout`` s stands still (the world's watchdog).
``--respawn`` (free-running, controller processes): a controller process that exits is
started again with the same command line, one line on stderr, and listed in the summary's
``respawns``; without it a dead controller stops the swarm (exit 1).

It shows progress on stderr (delivered / goal, sim time, real-time factor; also with
``--json``, whose stdout is the one summary object; none with ``--no-progress`` or
``--quiet``, which prints nothing on stderr but warnings and errors; ``--progress-file FILE``:
the same as one JSON object in FILE, replaced every 0.5 s), stops at the goal or
the time cap, shuts every process down cleanly (also on Ctrl-C / SIGTERM, exit 130, after
writing the run so far to the ``--record`` / ``--summary`` / ``--snapshot`` files, the summary
marked ``"interrupted": true``, and naming them in one line on stderr;
when a child dies it says which, with the tail of its log, and exits 1), and prints a
summary with T90 (``--json``: one object).  ``--record FILE`` writes every topic to
MCAP (:mod:`repatt_ros.tools.mcap.log`, log time = simulated time, metadata ``repatt_run``
with the command and every node's parameters); ``--summary FILE`` writes the summary
JSON, ``--snapshot FILE`` a PNG of the final state; ``--out DIR`` sets all three to
DIR/run.mcap, DIR/summary.json and DIR/snapshot.png.  ``--live [PORT]`` serves the running
swarm to Foxglove on ws://localhost:PORT (default 8765; 0: a free port, printed on stderr):
the markers, each robot's state and the delivered count (:mod:`repatt_ros.tools.live.view`).
"""
from __future__ import annotations

import os
from pathlib import Path
import sys
import time

from repatt_ros.common.cli import OneLineParser
from repatt_ros.core.params import ParamError
from repatt_ros.core.run_params import (add_flags, check_read, layered_params, preload_plugins, READERS,
                                        run_params, scenario_file, split_sets)
from repatt_ros.ros.wire.local_bus import LocalBus
from repatt_ros.tools.live.view import LIVE_PORT, LiveViewError, start_live_view
from repatt_ros.tools.swarm.loop import ControllerDied, flush, Interrupted, Progress, run_loop
from repatt_ros.tools.swarm.processes import (Children, claim_loopback_domain, node_values,
                                              start_controllers, StopFlag)
from repatt_ros.tools.swarm.recording import RecordingFailed, start_recorder
from repatt_ros.tools.swarm.summary import report, summarise, WallTimes, write_files
from sim_world.rules import run_goal


#: the scenario a run starts from unless ``--scenario`` names another (config/scenarios/)
DEFAULT_SCENARIO = "paper"
#: the flags of config/params.yaml keys (repatt_ros.core.run_params.FLAG_KEYS), in --help's order
FLAGS = ("robots", "distribution", "variant", "comm", "queue", "world_size", "targets", "seed",
         "until_fraction", "time_cap")
#: controller_node parameters that --set may not give (each robot's own, or a run key's)
NOT_SETTABLE = ("robot_id", "seed", "lockstep", "frame_prefix", "params_file")


def build_parser():
    defaults = layered_params([scenario_file(DEFAULT_SCENARIO)])
    ap = OneLineParser(prog="repatt-swarm", description="A Rep-Att swarm on ROS 2 + pybullet.")
    add_flags(ap, FLAGS, defaults, f"scenario {DEFAULT_SCENARIO}")
    ap.add_argument("--scenario", default=DEFAULT_SCENARIO,
                    help="NAME of config/scenarios/NAME.yaml, or a file: a partial params file over "
                         f"config/params.yaml (default {DEFAULT_SCENARIO}: make run's seed 1, cap 3000 s)")
    ap.add_argument("--config", help="a partial params file over the scenario's values")
    ap.add_argument("--record", help="MCAP file of every topic")
    ap.add_argument("--summary", help="write the summary JSON here")
    ap.add_argument("--snapshot", help="write a PNG of the final state here")
    ap.add_argument("--out", help="folder: run.mcap, summary.json and snapshot.png (unless given)")
    ap.add_argument("--processes", action="store_true", help="one process per robot")
    ap.add_argument("--free-running", action="store_true",
                    help="the world steps on the wall clock (robot.control_rate) with the latest "
                         "commands instead of waiting for every controller (lockstep); a robot "
                         "whose controller is silent is stopped by the world's cmd_vel watchdog")
    ap.add_argument("--respawn", action="store_true",
                    help="start a controller process that exits again (as a launch file's "
                         "respawn=True); needs --free-running and --processes or --workers K")
    ap.add_argument("--workers", type=int, default=0,
                    help="extra controller processes in composed mode (default 0: composed with "
                         "the world in this process, the fastest here: bench/ros_swarm.py)")
    ap.add_argument("--no-local-bus", action="store_true",
                    help="composed controllers talk to the world over DDS too (default: in process, "
                         "by repatt_ros.ros.wire.local_bus, and on DDS only to outside subscribers)")
    ap.add_argument("--no-batch", action="store_true",
                    help="composed controllers step their cores one by one (default: in one call "
                         "per process, repatt_ros.ros.controller_batch; the same decisions)")
    ap.add_argument("--domain-id", type=int, help="ROS_DOMAIN_ID (default: a fresh one)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a key of config/params.yaml, given to every part that reads it (the world, "
                         "every controller, the run loop), e.g. signal.c_max=5; or a controller_node "
                         "parameter, e.g. watchdog_timeout=2")
    ap.add_argument("--world-set", action="append", default=[], metavar="KEY=VALUE",
                    help="deprecated: the same as --set")
    ap.add_argument("--realtime", action="store_true", help="pace the world to the wall clock")
    ap.add_argument("--live", type=int, nargs="?", const=LIVE_PORT, metavar="PORT",
                    help=f"serve the run to Foxglove on ws://localhost:PORT (default {LIVE_PORT}; "
                         "0: a free port)")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar (on stderr)")
    ap.add_argument("--progress-file", metavar="FILE",
                    help="replace FILE every 0.5 s of wall time with the run's progress, one JSON "
                         "object: started, sim_time, delivered, goal, time_cap, wall_s")
    ap.add_argument("--quiet", action="store_true",
                    help="nothing on stderr but warnings and errors (no progress bar)")
    ap.add_argument("--json", action="store_true",
                    help="the summary as one JSON object on stdout (the progress stays on stderr)")
    return ap


def _fail(msg: str, code: int = 2) -> int:
    sys.stderr.write(f"repatt-swarm: error: {msg}\n")
    return code


def _check_args(args) -> str | None:
    """Return the first problem with the command line, or None; fills in the ``--out`` files."""
    if args.workers < 0:
        return "--workers must be >= 0"
    if args.live is not None and not 0 <= args.live <= 65535:
        return "--live PORT must be in 0..65535"
    if args.respawn and not args.free_running:
        return "--respawn needs --free-running (a lockstep world waits for the dead controller)"
    if args.respawn and not (args.processes or args.workers > 0):
        return "--respawn needs controller processes: --processes or --workers K"
    if args.out:
        out = Path(args.out)
        args.record = args.record or str(out / "run.mcap")
        args.summary = args.summary or str(out / "summary.json")
        args.snapshot = args.snapshot or str(out / "snapshot.png")
    return None


def _settings(args):
    """Return (the run's one Params, the controllers' own node parameters) from the command line.

    config/params.yaml, ``--scenario``, ``--config``, the flags, ``--set`` (and its deprecated
    alias ``--world-set``), each value checked here once; the run reads its settings (robots,
    seed, cap, goal) from the Params, not from ``args``.  A bad value, or a key that no part of
    the run reads, raises ParamError naming it.
    """
    from repatt_ros.ros.node_params import TABLES  # lazy: rclpy (node_params: 50 ms), not for --help
    if args.world_set:
        sys.stderr.write("repatt-swarm: warning: --world-set is deprecated; it is --set now "
                         "(the world and every controller get the same value)\n")
    own = [n for n, p in TABLES["controller_node"].params.items() if not p.key and n not in NOT_SETTABLE]
    sets, node_extra = split_sets(args.set + args.world_set, own)
    check_read(sets, READERS, "repatt-swarm")
    params = run_params(args, sets, [scenario_file(args.scenario), args.config])
    return params, node_values(params, node_extra, lockstep=not args.free_running)


def _world_node(args, params):
    """Return the world node of this process on the run's Params (handed over whole)."""
    from rclpy.parameter import Parameter  # lazy: rclpy, pybullet (the world node), not for --help
    from repatt_ros.ros.world_node import WorldNode
    return WorldNode(params=params, parameter_overrides=[
        Parameter("realtime", value=args.realtime), Parameter("lockstep", value=not args.free_running)])


def _executor():
    """Return rclpy's C++ EventsExecutor (``REPATT_EXECUTOR=events``, default) or SingleThreadedExecutor."""
    from rclpy.executors import SingleThreadedExecutor  # lazy: rclpy, not for --help
    from rclpy.experimental import EventsExecutor
    return EventsExecutor() if os.environ.get("REPATT_EXECUTOR", "events") == "events" \
        else SingleThreadedExecutor()


class _Run:
    """What a run holds until it ends: nodes of this process, controllers, recorder, live view."""

    def __init__(self, respawn: bool = False):
        self.nodes, self.recorder, self.children = [], None, Children(respawn)
        self.live = None

    def close(self) -> None:
        self.children.stop()
        if self.live is not None:
            self.live.close()
        if self.recorder is not None:
            self.recorder.close()
        for n in self.nodes:
            n.destroy_node()


def _swarm(args, params, values: dict, run: _Run) -> int:
    """Build the world, start the controllers (and the recorder), run to the goal or the cap and report.

    ``values``: the controllers' own node parameters.  The exit status.
    """
    t_begin = time.perf_counter()
    try:
        world = _world_node(args, params)
    except (ParamError, ValueError) as exc:
        return _fail(str(exc))
    run.nodes.append(world)
    ex = _executor()
    mode = start_controllers(args, params, values, run.children, run.nodes)
    if len(run.nodes) > 1 and not args.no_local_bus:   # composed here: messages by the LocalBus
        bus = LocalBus()
        for node in run.nodes[1:]:
            world.attach_local(int(node.get_parameter("robot_id").value), node, bus)
    total = world.world.n_targets
    goal = run_goal(total, params.run.goal_fraction)     # None without targets: to the cap
    if args.record:
        try:
            run.recorder, rec_node = start_recorder(args, params, world, values, run.nodes[1:])
        except RecordingFailed as exc:
            return _fail(str(exc), 1)
        run.nodes.append(rec_node)
    if args.live is not None:
        try:
            run.live = start_live_view(world, args.live)
        except LiveViewError as exc:
            return _fail(str(exc))
        run.nodes.append(run.live.node)
    for n in run.nodes:
        ex.add_node(n)
    progress = Progress(not (args.no_progress or args.quiet), goal,
                        "starting the controllers" if run.children.procs else "starting",
                        status_file=args.progress_file, time_cap=params.run.time_cap)
    try:
        t90, t_start = run_loop(ex, world, run.children, goal, params.run.time_cap, progress)
        flush(ex, world, run.recorder is not None)
        if run.recorder is not None:
            run.recorder.finish()           # the summary section: a full disk shows here too
    except Interrupted as stop:
        times = WallTimes(t_begin, stop.t_start, time.perf_counter())
        progress.close(world.world.delivered, world.world.time, times.run)
        return _interrupted(args, params, world, run, ex, mode, goal, times)
    except (ControllerDied, RecordingFailed) as exc:
        progress.close()
        return _fail(str(exc), 1)
    times = WallTimes(t_begin, t_start, time.perf_counter())
    if run.live is not None:
        run.live.tick()                                   # the final state, to the viewers
    progress.close(world.world.delivered, world.world.time, times.run)
    summary = _summary(args, params, world, run, t90, goal, mode, times)
    report(args, params, world, summary, times)
    return 0


def _summary(args, params, world, run: _Run, t90, goal, mode: str, times: WallTimes,
             interrupted: bool = False) -> dict:
    """Return the run's summary (:func:`repatt_ros.tools.swarm.summary.summarise`), respawns and recording."""
    timings = [world.world.timing, world.timing] + [n.timing for n in run.nodes[1:] if hasattr(n, "timing")]
    if run.recorder is not None:       # the taps ran inside the publishers' messages_out
        timings += [run.recorder.timing, {"messages_out": -run.recorder.tap_seconds}]
    summary = summarise(args, params, world, t90, goal, mode, 1 + len(run.children.procs), times,
                        timings, interrupted=interrupted)
    summary["respawns"] = run.children.respawns
    if run.recorder is not None:
        summary["recording"] = run.recorder.stats()
    return summary


def _interrupted(args, params, world, run: _Run, ex, mode: str, goal, times: WallTimes) -> int:
    """SIGINT / SIGTERM: the run so far to ``--record`` / ``--summary`` / ``--snapshot``; exit 130.

    The log gets the last messages and its summary section; the summary (``"interrupted":
    true``, no T90) and the snapshot show the world when the signal came; one line on
    stderr names the files (stdout stays empty).  The processes are stopped afterwards (``main``).
    """
    w = world.world
    at = f"sim time {w.time:.1f} s, {w.delivered}/{w.n_targets} delivered"
    written = []
    try:
        flush(ex, world, run.recorder is not None)
        if run.recorder is not None:
            run.recorder.finish()
            written.append(args.record)
    except RecordingFailed as exc:
        sys.stderr.write(f"repatt-swarm: error: {exc}\n")
    summary = _summary(args, params, world, run, None, goal, mode, times, interrupted=True)
    written += write_files(args, params, world, summary)
    sys.stderr.write(f"\nrepatt-swarm: interrupted at {at}; " + (
        f"the run so far (\"interrupted\": true) in {', '.join(written)}; " if written else "")
        + "stopping every process\n")
    return 130


def main(argv=None) -> int:
    preload_plugins(argv, "repatt-swarm")
    args = build_parser().parse_args(argv)
    problem = _check_args(args)
    if problem:
        return _fail(problem)
    claim_loopback_domain(args.domain_id)
    import rclpy  # lazy: rclpy, not for --help nor a bad command line
    from rclpy.signals import SignalHandlerOptions
    try:
        params, values = _settings(args)
    except (ParamError, ValueError) as exc:
        return _fail(str(exc))
    StopFlag.install()
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    run = _Run(args.respawn)
    try:
        return _swarm(args, params, values, run)
    except KeyboardInterrupt:             # before the run loop (the loop's: _interrupted)
        sys.stderr.write("\nrepatt-swarm: interrupted; stopping every process\n")
        return 130
    finally:
        run.close()
        if rclpy.ok():
            rclpy.shutdown()


if __name__ == "__main__":
    sys.exit(main())
