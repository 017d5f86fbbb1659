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
  (:mod:`repatt_ros.ros.local_bus`, as rclcpp's intra-process communication does; on DDS
  too whenever a subscriber outside the process listens; ``--no-local-bus``: over DDS
  only), or ``--workers
  K`` processes of :mod:`repatt_ros.ros.controller_group`, the robots split evenly, each
  group of nodes on one executor;
* ``--processes``: one process per robot (``python -m repatt_ros.ros.controller_node``), as
  on real robots.

It shows progress (delivered / goal, sim time, real-time factor), stops at the goal or
the time cap, shuts every process down cleanly (also on Ctrl-C / SIGTERM, exit 130;
when a child dies it says which, with the tail of its log, and exits 1), and prints a
summary with T90 (``--json``: one object).  ``--record FILE`` writes every topic to
MCAP (:mod:`repatt_ros.tools.mcap.log`, log time = simulated time, metadata ``repatt_run``
with the command and every node's parameters); ``--summary FILE`` writes the summary
JSON, ``--snapshot FILE`` a PNG of the final state; ``--out DIR`` sets all three to
DIR/run.mcap, DIR/summary.json and DIR/snapshot.png.  ``--live [PORT]`` serves the running
swarm to Foxglove on ws://localhost:PORT (default 8765; 0: a free port, printed on stderr):
the markers, each robot's state and the delivered count (:mod:`repatt_ros.tools.live_view`).
"""
from __future__ import annotations

from pathlib import Path
import sys
import time

from repatt_ros.common.cli import OneLineParser
from repatt_ros.core.params import load_params, ParamError, parse_override
from repatt_ros.tools.live_view import LIVE_PORT, LiveViewError, start_live_view
from repatt_ros.tools.swarm.loop import ControllerDied, flush, Progress, run_loop
from repatt_ros.tools.swarm.processes import (Children, claim_loopback_domain, controller_values,
                                              start_controllers, StopFlag)
from repatt_ros.tools.swarm.recording import RecordingFailed, start_recorder
from repatt_ros.tools.swarm.summary import report, summarise, WallTimes


def build_parser():
    defaults = load_params().swarm        # repatt-swarm's own defaults (config/params.yaml)
    ap = OneLineParser(prog="repatt-swarm", description="A Rep-Att swarm on ROS 2 + pybullet.")
    ap.add_argument("--robots", type=int, default=36)
    ap.add_argument("--distribution", default="two_clusters")
    ap.add_argument("--variant", default="rep_att")
    ap.add_argument("--comm", default="ideal")
    ap.add_argument("--queue", type=int, default=1)
    ap.add_argument("--world-size", type=float, default=50.0, help="m")
    ap.add_argument("--targets", type=int, default=200)
    ap.add_argument("--seed", type=int, default=defaults.seed)
    ap.add_argument("--until-fraction", type=float, default=0.9)
    ap.add_argument("--time-cap", type=float, default=defaults.time_cap, help="s simulated")
    ap.add_argument("--record", help="MCAP file of every topic")
    ap.add_argument("--summary", help="write the summary JSON here")
    ap.add_argument("--snapshot", help="write a PNG of the final state here")
    ap.add_argument("--out", help="folder: run.mcap, summary.json and snapshot.png (unless given)")
    ap.add_argument("--processes", action="store_true", help="one process per robot")
    ap.add_argument("--workers", type=int, default=0,
                    help="extra controller processes in composed mode (default 0: composed with "
                         "the world in this process, the fastest here: bench/ros_swarm.py)")
    ap.add_argument("--no-local-bus", action="store_true",
                    help="composed controllers talk to the world over DDS too (default: in process, "
                         "by repatt_ros.ros.local_bus, and on DDS only to outside subscribers)")
    ap.add_argument("--no-batch", action="store_true",
                    help="composed controllers step their cores one by one (default: in one call "
                         "per process, repatt_ros.ros.controller_batch; the same decisions)")
    ap.add_argument("--domain-id", type=int, help="ROS_DOMAIN_ID (default: a fresh one)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="controller parameter for every robot, e.g. controller.heading_tolerance=0.05")
    ap.add_argument("--world-set", action="append", default=[], metavar="KEY=VALUE",
                    help="world parameter (any key of config/params.yaml), e.g. world.arena_height=3")
    ap.add_argument("--realtime", action="store_true", help="pace the world to the wall clock")
    ap.add_argument("--live", type=int, nargs="?", const=LIVE_PORT, metavar="PORT",
                    help=f"serve the run to Foxglove on ws://localhost:PORT (default {LIVE_PORT}; "
                         "0: a free port)")
    ap.add_argument("--no-progress", action="store_true")
    ap.add_argument("--json", action="store_true")
    return ap


def _fail(msg: str, code: int = 2) -> int:
    sys.stderr.write(f"repatt-swarm: error: {msg}\n")
    return code


def _check_args(args) -> str | None:
    """Return the first problem with the command line, or None; fills in the ``--out`` files."""
    if args.robots < 1:
        return "--robots must be >= 1"
    if not 0.0 < args.until_fraction <= 1.0:
        return "--until-fraction must be in (0, 1]"
    if not args.time_cap > 0:
        return "--time-cap must be > 0 s"
    if args.workers < 0:
        return "--workers must be >= 0"
    if args.live is not None and not 0 <= args.live <= 65535:
        return "--live PORT must be in 0..65535"
    if args.out:
        out = Path(args.out)
        args.record = args.record or str(out / "run.mcap")
        args.summary = args.summary or str(out / "summary.json")
        args.snapshot = args.snapshot or str(out / "snapshot.png")
    return None


def _settings(args) -> tuple[dict, str]:
    """Return (the controllers' parameters, the world's ``overrides`` string) from the options.

    The options: ``--set`` and ``--world-set``.

    A bad one raises ParamError / ValueError naming it.
    """
    values = controller_values(args, dict(parse_override(s) for s in args.set))
    for item in args.world_set:
        parse_override(item)                       # refused here, with its name, if bad
    return values, " ".join(item.replace(" ", "") for item in args.world_set)


def _world_node(args, world_overrides: str):
    from rclpy.parameter import Parameter
    from repatt_ros.ros.world_node import WorldNode
    return WorldNode(parameter_overrides=[Parameter(k, value=v) for k, v in {
        "robots": args.robots, "targets": args.targets, "world_size": args.world_size,
        "distribution": args.distribution, "variant": args.variant, "comm": args.comm,
        "queue": args.queue, "seed": args.seed, "realtime": args.realtime,
        "overrides": world_overrides}.items()])


def _executor():
    """Return rclpy's C++ EventsExecutor (``REPATT_EXECUTOR=events``, default) or SingleThreadedExecutor."""
    import os
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.experimental import EventsExecutor
    return EventsExecutor() if os.environ.get("REPATT_EXECUTOR", "events") == "events" \
        else SingleThreadedExecutor()


class _Run:
    """What a run holds until it ends: nodes of this process, controllers, recorder, live view."""

    def __init__(self):
        self.nodes, self.recorder, self.children = [], None, Children()
        self.live = None

    def close(self) -> None:
        self.children.stop()
        if self.live is not None:
            self.live.close()
        if self.recorder is not None:
            self.recorder.close()
        for n in self.nodes:
            n.destroy_node()


def _swarm(args, values: dict, world_overrides: str, run: _Run) -> int:
    """Build the world, start the controllers (and the recorder), run to the goal or the cap and report.

    The exit status.
    """
    from sim_world.rules import run_goal
    t_begin = time.perf_counter()
    try:
        world = _world_node(args, world_overrides)
    except (ParamError, ValueError) as exc:
        return _fail(str(exc))
    run.nodes.append(world)
    ex = _executor()
    mode = start_controllers(args, values, run.children, run.nodes)
    if len(run.nodes) > 1 and not args.no_local_bus:   # composed here: messages by the LocalBus
        from repatt_ros.ros.local_bus import LocalBus
        bus = LocalBus()
        for node in run.nodes[1:]:
            world.attach_local(int(node.get_parameter("robot_id").value), node, bus)
    total = world.world.n_targets
    goal = run_goal(total, args.until_fraction)          # None without targets: to the cap
    if args.record:
        try:
            run.recorder, rec_node = start_recorder(args, world, values, run.nodes[1:])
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
    progress = Progress(not args.json and not args.no_progress, goal,
                        "starting the controllers" if run.children.procs else "starting")
    try:
        t90, t_start = run_loop(ex, world, run.children, goal, args.time_cap, progress)
        flush(ex, world, run.recorder is not None)
        if run.recorder is not None:
            run.recorder.finish()           # the summary section: a full disk shows here too
    except (ControllerDied, RecordingFailed) as exc:
        progress.close()
        return _fail(str(exc), 1)
    times = WallTimes(t_begin, t_start, time.perf_counter())
    if run.live is not None:
        run.live.tick()                                   # the final state, to the viewers
    progress.close(world.world.delivered)
    timings = [world.world.timing, world.timing] + [n.timing for n in run.nodes[1:] if hasattr(n, "timing")]
    if run.recorder is not None:       # the taps ran inside the publishers' messages_out
        timings += [run.recorder.timing, {"messages_out": -run.recorder.tap_seconds}]
    summary = summarise(args, world, t90, goal, mode, 1 + len(run.children.procs), times, timings)
    report(args, world, summary, times)
    return 0


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    problem = _check_args(args)
    if problem:
        return _fail(problem)
    claim_loopback_domain(args.domain_id)
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    try:
        values, world_overrides = _settings(args)
    except (ParamError, ValueError) as exc:
        return _fail(str(exc))
    StopFlag.install()
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    run = _Run()
    try:
        return _swarm(args, values, world_overrides, run)
    except KeyboardInterrupt:
        sys.stderr.write("\nrepatt-swarm: interrupted; stopping every process\n")
        return 130
    finally:
        run.close()
        if rclpy.ok():
            rclpy.shutdown()


if __name__ == "__main__":
    sys.exit(main())
