"""``repatt-swarm``: a Rep-Att swarm on the ROS 2 stack (pybullet world + controller nodes).

    repatt-swarm --robots 36 --distribution two_clusters --variant rep_att --comm ideal \\
        --queue 1 --world-size 50 --targets 200 --seed 1 --until-fraction 0.9 \\
        --time-cap 3000 --record run.mcap [--processes] [--json]

Starts the pybullet ``world_node`` (in this process, lockstep) and one lockstep
``controller_node`` per robot, with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and a
fresh ``ROS_DOMAIN_ID`` (unless ``--domain-id`` gives one), so DDS stays on loopback
and parallel runs do not cross-talk.  Where the controllers run:

* default (composed): every controller node composed with the world on one executor
  in this process (``--workers 0``, the fastest on a 2-core machine: 0.77x real time for
  36 robots against 0.65x with one extra process, bench/ros_swarm.py), or ``--workers
  K`` processes of :mod:`repatt_ros.ros.controller_group`, the robots split evenly, each
  group of nodes on one executor;
* ``--processes``: one process per robot (``python -m repatt_ros.ros.controller_node``), as
  on real robots.

It shows progress (delivered / goal, sim time, real-time factor), stops at the goal or
the time cap, shuts every process down cleanly (also on Ctrl-C / SIGTERM, exit 130;
when a child dies it says which, with the tail of its log, and exits 1), and prints a
summary with T90 (``--json``: one object).  ``--record FILE`` writes every topic to
MCAP (:mod:`repatt_ros.tools.mcap_log`, log time = simulated time, metadata ``repatt_run``
with the command and every node's parameters); ``--summary FILE`` writes the summary
JSON, ``--snapshot FILE`` a PNG of the final state; ``--out DIR`` sets all three to
DIR/run.mcap, DIR/summary.json and DIR/snapshot.png.
"""
from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from repatt_ros.tools.cli_parser import OneLineParser


def build_parser():
    ap = OneLineParser(prog="repatt-swarm", description="A Rep-Att swarm on ROS 2 + pybullet.")
    ap.add_argument("--robots", type=int, default=36)
    ap.add_argument("--distribution", default="two_clusters")
    ap.add_argument("--variant", default="rep_att")
    ap.add_argument("--comm", default="ideal")
    ap.add_argument("--queue", type=int, default=1)
    ap.add_argument("--world-size", type=float, default=50.0, help="m")
    ap.add_argument("--targets", type=int, default=200)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--until-fraction", type=float, default=0.9)
    ap.add_argument("--time-cap", type=float, default=3000.0, help="s simulated")
    ap.add_argument("--record", help="MCAP file of every topic")
    ap.add_argument("--summary", help="write the summary JSON here")
    ap.add_argument("--snapshot", help="write a PNG of the final state here")
    ap.add_argument("--out", help="folder: run.mcap, summary.json and snapshot.png (unless given)")
    ap.add_argument("--processes", action="store_true", help="one process per robot")
    ap.add_argument("--workers", type=int, default=0,
                    help="extra controller processes in composed mode (default 0: composed with "
                         "the world in this process, the fastest here: bench/ros_swarm.py)")
    ap.add_argument("--domain-id", type=int, help="ROS_DOMAIN_ID (default: a fresh one)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="controller parameter for every robot, e.g. controller.heading_tolerance=0.05")
    ap.add_argument("--world-set", action="append", default=[], metavar="KEY=VALUE",
                    help="world parameter (any key of config/params.yaml), e.g. world.arena_height=3")
    ap.add_argument("--realtime", action="store_true", help="pace the world to the wall clock")
    ap.add_argument("--no-progress", action="store_true")
    ap.add_argument("--json", action="store_true")
    return ap


_DOMAIN_LOCK = None   # the open lock file of the domain id this process holds


def fresh_domain_id(low: int = 1, high: int = 99) -> int:
    """A ROS_DOMAIN_ID in [low, high] that no other repatt-swarm on this machine holds.

    Each id is claimed by an exclusive ``flock`` on ``$TMPDIR/repatt_ros_domain_<id>.lock``
    kept until this process exits, so parallel runs never share a domain (they would
    cross-talk: the same topic names).  The search starts at an offset from the pid.
    """
    import fcntl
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


class Recorder:
    """Raw subscriptions to the given topics, written to MCAP with the world's sim time."""

    def __init__(self, node, path, topics, clock):
        from repatt_ros.tools.mcap_log import McapRecorder
        self.rec = McapRecorder(path)
        self.clock = clock
        for topic, msg_type in topics:
            datatype = f"{msg_type.__module__.split('.')[0]}/msg/{msg_type.__name__}"
            node.create_subscription(msg_type, topic,
                                     lambda raw, t=topic, d=datatype: self._on(t, d, raw), 1000,
                                     raw=True)

    def _on(self, topic, datatype, raw):
        self.rec.write_raw(topic, datatype, raw, int(round(self.clock() * 1e9)))

    def close(self):
        self.rec.close()


def run_metadata(args, world, controllers: list[dict]) -> dict:
    """What a log needs to be re-run: the command, the world's and every controller's parameters.

    ``controllers``: a list of {namespace, every parameter of config/controller_node.yaml
    (robot_id, seed, nest_x, nest_y, lockstep, virtual_walls ...), params: {section.key:
    value}} (the core keys of config/params.yaml).
    """
    from repatt_ros.ros.world_node import WORLD_KEYS, node_defaults as world_defaults
    world_params = {name: world.get_parameter(name).value
                    for name in list(world_defaults()) + list(WORLD_KEYS)}
    return {"command": " ".join(["repatt-swarm"] + list(sys.argv[1:])), "seed": args.seed,
            "world": world_params, "controllers": controllers}


def controller_values(args, extra: dict) -> dict:
    """The controller parameters every robot gets (besides robot_id), validated and typed."""
    from repatt_ros.ros.controller_node import coerce_parameters
    return coerce_parameters({"seed": args.seed, "lockstep": True, "use_sim_time": True,
                              "controller.variant": args.variant, "signal.comm": args.comm,
                              "signal.queue": args.queue, **extra})


def controller_entry(i: int, values: dict) -> dict:
    """The metadata entry of robot i: node parameters at top level, core keys under params."""
    from repatt_ros.ros.controller_node import core_keys, node_defaults
    from repatt_ros.core.params import load_params
    defaults = load_params()
    node = {**node_defaults(), **{k: v for k, v in values.items()
                                  if k not in core_keys() and k != "use_sim_time"},
            "robot_id": i}
    core = {k: values.get(k, defaults.get(k)) for k in core_keys()}
    return {"namespace": f"/robot_{i}", **node, "params": core}


def ros_arg(value) -> str:
    """A parameter value as ``--ros-args -p name:=value`` spells it (YAML)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _die_with_parent():
    from repatt_ros.ros.controller_group import die_with_parent
    die_with_parent()


class Children:
    """Controller processes: started in their own process group (Ctrl-C reaches this one
    only), logs in a temporary folder, stopped with SIGINT then SIGKILL."""

    def __init__(self):
        self.procs: list[tuple[str, subprocess.Popen, Path]] = []
        self.logdir = Path(tempfile.mkdtemp(prefix="repatt-swarm-"))

    def start(self, name: str, argv: list[str]) -> None:
        log = self.logdir / f"{name}.log"
        with open(log, "wb") as f:
            proc = subprocess.Popen(argv, stdout=f, stderr=subprocess.STDOUT, env=os.environ.copy(),
                                    process_group=0, preexec_fn=_die_with_parent)
        self.procs.append((name, proc, log))

    def dead(self):
        """(name, pid, exit code, log tail) of the first child that has exited, or None."""
        for name, proc, log in self.procs:
            code = proc.poll()
            if code is not None:
                tail = log.read_text(errors="replace").strip().splitlines()[-5:]
                return name, proc.pid, code, tail
        return None

    def stop(self, timeout: float = 5.0) -> None:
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


def _groups(n: int, k: int) -> list[list[int]]:
    k = max(1, min(k, n))
    return [list(range(n))[g::k] for g in range(k)]


class _Stop:
    """SIGINT / SIGTERM set a flag the main loop reads (an exception raised by the handler
    could land inside a node's callback)."""

    signal = None

    @classmethod
    def handler(cls, signum, frame):
        cls.signal = signum


def draw_final_snapshot(world_node, path, title: str) -> None:
    from repatt_ros.core.policy import STATE_NAMES
    from sim_world.snapshots import snapshot_png
    w = world_node.world
    poses = w.poses()
    robots = [(float(x), float(y), STATE_NAMES[int(s)])
              for (x, y, _), s in zip(poses, world_node.cmd.state)]
    snapshot_png(path, w.scenario.half_x, w.scenario.half_y, w.scenario.nest_radius,
                 targets=w.target_xy[w.on_ground], robots=robots, radius=w.p.radius, title=title)


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)

    def fail(msg: str, code: int = 2) -> int:
        sys.stderr.write(f"repatt-swarm: error: {msg}\n")
        return code

    if args.robots < 1:
        return fail("--robots must be >= 1")
    if not 0.0 < args.until_fraction <= 1.0:
        return fail("--until-fraction must be in (0, 1]")
    if not args.time_cap > 0:
        return fail("--time-cap must be > 0 s")
    if args.workers < 0:
        return fail("--workers must be >= 0")
    if args.out:
        out = Path(args.out)
        args.record = args.record or str(out / "run.mcap")
        args.summary = args.summary or str(out / "summary.json")
        args.snapshot = args.snapshot or str(out / "snapshot.png")
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ["ROS_DOMAIN_ID"] = str(args.domain_id if args.domain_id is not None
                                      else fresh_domain_id())
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.experimental import EventsExecutor
    from rclpy.parameter import Parameter
    from rclpy.signals import SignalHandlerOptions

    from repatt_ros.ros import protocol as itf
    from repatt_ros.ros.controller_node import ControllerNode
    from repatt_ros.core.params import ParamError, parse_override
    from repatt_ros.ros.world_node import (CLOCK_TOPIC, DELIVERED_TOPIC, INPUT_TYPES, INPUTS,
                                       MARKERS_TOPIC, OUTPUT_TYPES, OUTPUTS, WorldNode)
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Int32
    from visualization_msgs.msg import MarkerArray

    try:
        extra = dict(parse_override(s) for s in args.set)
        values = controller_values(args, extra)
        for item in args.world_set:
            parse_override(item)                       # refused here, with its name, if bad
        world_overrides = " ".join(item.replace(" ", "") for item in args.world_set)
    except (ParamError, ValueError) as exc:
        return fail(str(exc))

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _Stop.handler)
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    nodes, recorder, children, ex = [], None, Children(), None
    t_wall = time.perf_counter()
    try:
        try:
            world = WorldNode(parameter_overrides=[
                Parameter(k, value=v) for k, v in {
                    "robots": args.robots, "targets": args.targets, "world_size": args.world_size,
                    "distribution": args.distribution, "variant": args.variant, "comm": args.comm,
                    "queue": args.queue, "seed": args.seed, "realtime": args.realtime,
                    "overrides": world_overrides}.items()])
        except (ParamError, ValueError) as exc:
            return fail(str(exc))
        nodes.append(world)
        ex = EventsExecutor() if os.environ.get("REPATT_EXECUTOR", "events") == "events" \
            else SingleThreadedExecutor()
        if args.processes:
            mode = "processes"
            for i in range(args.robots):
                argv = [sys.executable, "-m", "repatt_ros.ros.controller_node", "--ros-args",
                        "-r", f"__ns:={itf.robot_namespace(i)}", "-p", f"robot_id:={i}"]
                for k, v in values.items():
                    argv += ["-p", f"{k}:={ros_arg(v)}"]
                children.start(f"robot_{i}", argv)
        elif args.workers > 0:
            mode = "composed"
            sets = [f"{k}={ros_arg(v)}" for k, v in values.items() if k != "seed"]
            for g, robots in enumerate(_groups(args.robots, args.workers)):
                argv = [sys.executable, "-m", "repatt_ros.ros.controller_group",
                        "--robots", ",".join(map(str, robots)), "--seed", str(args.seed)]
                for s in sets:
                    argv += ["--set", s]
                children.start(f"group_{g}", argv)
        else:
            mode = "composed"
            for i in range(args.robots):
                nodes.append(ControllerNode(namespace=itf.robot_namespace(i), parameter_overrides=[
                    Parameter(k, value=v) for k, v in {"robot_id": i, **values}.items()]))
        w = world.world
        total = w.n_targets
        goal = max(1, int(math.ceil(args.until_fraction * total - 1e-9))) if total else None
        if args.record:
            rec_node = rclpy.create_node("repatt_recorder", parameter_overrides=[
                Parameter("use_sim_time", value=True)])
            topics = [(CLOCK_TOPIC, Clock), (DELIVERED_TOPIC, Int32), (MARKERS_TOPIC, MarkerArray)]
            for i in range(args.robots):
                ns = itf.robot_namespace(i)
                topics += [(f"{ns}/{t}", m) for t, m in zip(OUTPUTS, OUTPUT_TYPES)]
                topics += [(f"{ns}/{t}", m) for t, m in zip(INPUTS, INPUT_TYPES)]
            recorder = Recorder(rec_node, args.record, topics, lambda: w.time)
            recorder.rec.metadata("repatt_run", run_metadata(
                args, world, [controller_entry(i, values) for i in range(args.robots)]))
            nodes.append(rec_node)
            world.expected_subscribers = 2
        for n in nodes:
            ex.add_node(n)
        bar = None
        if not args.json and not args.no_progress:
            from tqdm import tqdm
            bar = tqdm(total=goal or 0, desc="delivered", unit="target", file=sys.stderr)
            bar.set_postfix_str("starting the controllers" if children.procs else "starting")
        t90 = None
        last = t_start = 0.0
        while True:
            ex.spin_once(timeout_sec=0.05)
            if _Stop.signal is not None:
                raise KeyboardInterrupt
            now = time.perf_counter()
            if world.started and not t_start:
                t_start = now
            if goal is not None and t90 is None and w.delivered >= goal:
                t90 = round(w.time, 9)
            if t90 is not None or w.time >= args.time_cap - 1e-9 or world.failed:
                break
            if now - last > 0.5:
                last = now
                died = children.dead()
                if died:
                    name, pid, code, tail = died
                    if bar is not None:
                        bar.close()
                    msg = (f"controller process {name} (pid {pid}) exited with code {code} at "
                           f"sim time {w.time:.2f} s; stopping the swarm")
                    if tail:
                        msg += "\n  its last lines:\n    " + "\n    ".join(tail)
                    return fail(msg, 1)
                if bar is not None:
                    bar.n = w.delivered
                    if t_start:
                        bar.set_postfix_str(f"sim {w.time:.1f} s, "
                                            f"{w.time / max(now - t_start, 1e-9):.2f}x real time")
                    bar.refresh()
        world.done = True                      # no more steps; let the last messages land
        flush_end = time.perf_counter() + (0.3 if recorder is not None else 0.0)
        while time.perf_counter() < flush_end:
            ex.spin_once(timeout_sec=0.02)
        t_end = time.perf_counter()
        if bar is not None:
            bar.n = w.delivered
            bar.close()
        run_wall = (t_end - t_start) if t_start else 0.0
        summary = {"t90": t90, "censored": t90 is None, "delivered": int(w.delivered),
                   "total_targets": total, "goal": goal, "sim_time": round(w.time, 9),
                   "wall_time": t_end - t_wall, "startup_s": (t_start - t_wall) if t_start else None,
                   "real_time_factor": (w.time / run_wall) if run_wall > 0 else None,
                   "steps": int(w.steps), "messages": world.sent + world.received,
                   "messages_per_s": ((world.sent + world.received) / run_wall
                                      if run_wall > 0 else None),
                   "delivered_series": [list(x) for x in world.delivered_series],
                   "band_edges": [float(e) for e in w.band_edges] if w.band_fractions() else [],
                   "band_fractions": w.band_fractions(),
                   "seed": args.seed, "robots": args.robots, "variant": args.variant,
                   "distribution": args.distribution, "comm": args.comm, "queue": args.queue,
                   "world_size": args.world_size, "mode": mode,
                   "processes": 1 + len(children.procs),
                   "domain_id": int(os.environ["ROS_DOMAIN_ID"]), "record": args.record,
                   "snapshot": args.snapshot}
        tag = f"T{round(100 * args.until_fraction)}"
        if args.snapshot:
            t = f"{tag} {t90:.1f} s" if t90 is not None else f"censored at {w.time:.0f} s"
            draw_final_snapshot(world, args.snapshot,
                                f"{args.variant} (ROS 2): t = {w.time:.0f} s, "
                                f"{w.delivered}/{total} home, {t}")
        if args.summary:
            Path(args.summary).parent.mkdir(parents=True, exist_ok=True)
            Path(args.summary).write_text(json.dumps(summary, indent=1) + "\n")
        if args.json:
            print(json.dumps(summary))
        else:
            t = f"{t90:.1f} s" if t90 is not None else f"censored at {w.time:.1f} s"
            rtf = summary["real_time_factor"] or 0.0
            print(f"{args.variant} / {args.distribution}, {args.robots} robots (ROS 2 + pybullet, "
                  f"{mode}): {tag} {t}; delivered {w.delivered}/{total}; wall {run_wall:.1f} s "
                  f"+ {summary['startup_s'] or 0:.1f} s start-up ({rtf:.2f}x real time)")
            for what in ("record", "summary", "snapshot"):
                if getattr(args, what):
                    print(f"  {what}: {getattr(args, what)}")
        return 0
    except KeyboardInterrupt:
        sys.stderr.write("\nrepatt-swarm: interrupted; stopping every process\n")
        return 130
    finally:
        children.stop()
        if recorder is not None:
            recorder.close()
        for n in nodes:
            n.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()


if __name__ == "__main__":
    sys.exit(main())
