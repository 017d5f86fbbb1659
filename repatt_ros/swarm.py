"""``repatt-swarm``: a Rep-Att swarm on the ROS 2 stack (first version: composed, one process).

    repatt-swarm --robots 4 --distribution uniform --world-size 10 --targets 8 --seed 1 \\
        --until-fraction 0.9 --time-cap 300 --record runs/swarm/run.mcap --json

Starts the pybullet ``world_node`` and one lockstep ``controller_node`` per robot,
all composed on one single-threaded executor in this process, with
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and a fresh ``ROS_DOMAIN_ID`` (unless
``--domain-id`` gives one), so DDS stays on loopback and parallel runs do not
cross-talk.  It shows progress (delivered / goal, sim time, real-time factor),
stops at the goal or the time cap, and prints a summary with T90 (``--json``: one
object).  ``--record FILE`` writes every topic of the run to an MCAP file
(:mod:`repatt_ros.mcap_log`), log time = simulated time.

Not yet: one process per robot (``--processes``), a snapshot PNG, /world/markers.
"""
from __future__ import annotations

import json
import math
import os
import sys
import time

from repatt_ros.cli_parser import OneLineParser


def build_parser():
    ap = OneLineParser(prog="repatt-swarm", description="A Rep-Att swarm on ROS 2 + pybullet.")
    ap.add_argument("--robots", type=int, default=36)
    ap.add_argument("--distribution", default="two_clusters")
    ap.add_argument("--variant", default="rep_att")
    ap.add_argument("--comm", default="ideal")
    ap.add_argument("--queue", type=int, default=1)
    ap.add_argument("--world-size", type=float, default=50.0)
    ap.add_argument("--targets", type=int, default=200)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--until-fraction", type=float, default=0.9)
    ap.add_argument("--time-cap", type=float, default=3000.0, help="s simulated")
    ap.add_argument("--record", help="MCAP file of every topic")
    ap.add_argument("--domain-id", type=int, help="ROS_DOMAIN_ID (default: a fresh one)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="controller parameter for every robot, e.g. controller.heading_tolerance=0.05")
    ap.add_argument("--json", action="store_true")
    return ap


def fresh_domain_id() -> int:
    """A domain id from 1..100 derived from the process id (parallel runs differ)."""
    return 1 + os.getpid() % 100


class Recorder:
    """Raw subscriptions to the given topics, written to MCAP with the world's sim time."""

    def __init__(self, node, path, topics, clock):
        from repatt_ros.mcap_log import McapRecorder
        self.rec = McapRecorder(path)
        self.clock = clock
        for topic, msg_type in topics:
            datatype = f"{msg_type.__module__.split('.')[0]}/msg/{msg_type.__name__}"
            node.create_subscription(msg_type, topic,
                                     lambda raw, t=topic, d=datatype: self._on(t, d, raw), 100,
                                     raw=True)

    def _on(self, topic, datatype, raw):
        self.rec.write_raw(topic, datatype, raw, int(round(self.clock() * 1e9)))

    def close(self):
        self.rec.close()


def run_metadata(args, world, controllers) -> dict:
    """What a log needs to be re-run: the command, the world's and every controller's parameters.

    ``controllers``: a list of {namespace, every parameter of config/controller_node.yaml
    (robot_id, seed, nest_x, nest_y, lockstep, virtual_walls ...), params: {section.key:
    value}} (the core keys of config/params.yaml).
    """
    from repatt_ros.controller_node import core_keys, node_defaults
    ctrl = []
    for n in controllers:
        ctrl.append({"namespace": n.get_namespace(),
                     **{k: n.get_parameter(k).value for k in node_defaults()},
                     "params": {k: n.get_parameter(k).value for k in core_keys()}})
    world_params = {name: p.value for name, p in world._parameters.items()
                    if name != "use_sim_time"}
    return {"command": " ".join(["repatt-swarm"] + list(sys.argv[1:])), "seed": args.seed,
            "world": world_params, "controllers": ctrl}


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ["ROS_DOMAIN_ID"] = str(args.domain_id if args.domain_id is not None
                                      else fresh_domain_id())
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.experimental import EventsExecutor
    from rclpy.parameter import Parameter

    from repatt_ros import interfaces as itf
    from repatt_ros.controller_node import ControllerNode
    from repatt_ros.params import ParamError, parse_override
    from repatt_ros.world_node import (CLOCK_TOPIC, DELIVERED_TOPIC, INPUT_TYPES, INPUTS,
                                       MARKERS_TOPIC, OUTPUT_TYPES, OUTPUTS, WorldNode)
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Int32
    from visualization_msgs.msg import MarkerArray

    if not 0.0 < args.until_fraction <= 1.0:
        sys.stderr.write("repatt-swarm: error: --until-fraction must be in (0, 1]\n")
        return 2
    rclpy.init()
    nodes, recorder = [], None
    t_wall = time.perf_counter()
    try:
        try:
            world = WorldNode(parameter_overrides=[
                Parameter(k, value=v) for k, v in {
                    "robots": args.robots, "targets": args.targets, "world_size": args.world_size,
                    "distribution": args.distribution, "variant": args.variant, "comm": args.comm,
                    "queue": args.queue, "seed": args.seed}.items()])
            extra = dict(parse_override(s) for s in args.set)
            nodes.append(world)
            for i in range(args.robots):
                nodes.append(ControllerNode(namespace=itf.robot_namespace(i), parameter_overrides=[
                    Parameter(k, value=v) for k, v in {
                        "robot_id": i, "seed": args.seed, "lockstep": True,
                        "controller.variant": args.variant, "signal.comm": args.comm,
                        "signal.queue": args.queue, **extra}.items()]))
        except (ParamError, ValueError) as exc:
            sys.stderr.write(f"repatt-swarm: error: {exc}\n")
            return 2
        w = world.world
        total = w.n_targets
        goal = max(1, int(math.ceil(args.until_fraction * total - 1e-9))) if total else None
        ex = (EventsExecutor() if os.environ.get("REPATT_EXECUTOR", "events") == "events"
              else SingleThreadedExecutor())
        if args.record:
            rec_node = rclpy.create_node("repatt_recorder")
            topics = [(CLOCK_TOPIC, Clock), (DELIVERED_TOPIC, Int32), (MARKERS_TOPIC, MarkerArray)]
            for i in range(args.robots):
                ns = itf.robot_namespace(i)
                topics += [(f"{ns}/{t}", m) for t, m in zip(OUTPUTS, OUTPUT_TYPES)]
                topics += [(f"{ns}/{t}", m) for t, m in zip(INPUTS, INPUT_TYPES)]
            recorder = Recorder(rec_node, args.record, topics, lambda: w.time)
            recorder.rec.metadata("repatt_run", run_metadata(args, world, nodes[1:]))
            nodes.append(rec_node)
        for n in nodes:
            ex.add_node(n)
        bar = None
        if not args.json:
            from tqdm import tqdm
            bar = tqdm(total=goal or 0, desc="delivered", unit="target", file=sys.stderr)
        t90 = None
        last = 0.0
        while True:
            ex.spin_once(timeout_sec=0.05)
            if goal is not None and t90 is None and w.delivered >= goal:
                t90 = round(w.time, 9)
            if t90 is not None or w.time >= args.time_cap or world.failed:
                break
            now = time.perf_counter()
            if bar is not None and now - last > 0.5:
                last = now
                bar.n = w.delivered
                bar.set_postfix_str(f"sim {w.time:.1f} s, {w.time / (now - t_wall):.2f}x real time")
                bar.refresh()
        world.done = True                      # no more steps; let the last messages land
        flush_end = time.perf_counter() + (0.3 if recorder is not None else 0.0)
        while time.perf_counter() < flush_end:
            ex.spin_once(timeout_sec=0.02)
        if bar is not None:
            bar.close()
        wall = time.perf_counter() - t_wall
        summary = {"t90": t90, "censored": t90 is None, "delivered": int(w.delivered),
                   "total_targets": total, "sim_time": round(w.time, 9), "wall_time": wall,
                   "steps": int(w.steps), "seed": args.seed, "robots": args.robots,
                   "variant": args.variant, "distribution": args.distribution, "comm": args.comm,
                   "queue": args.queue, "world_size": args.world_size,
                   "domain_id": int(os.environ["ROS_DOMAIN_ID"]), "record": args.record}
        if args.json:
            print(json.dumps(summary))
        else:
            t = f"{t90:.1f} s" if t90 is not None else f"censored at {w.time:.1f} s"
            print(f"{args.variant} / {args.distribution}, {args.robots} robots (ROS 2 + pybullet): "
                  f"T{round(100 * args.until_fraction)} {t}; delivered {w.delivered}/{total}; "
                  f"wall {wall:.1f} s ({w.time / wall:.2f}x real time)")
        return 0
    except KeyboardInterrupt:
        sys.stderr.write("repatt-swarm: interrupted\n")
        return 130
    finally:
        if recorder is not None:
            recorder.close()
        for n in nodes:
            n.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()


if __name__ == "__main__":
    sys.exit(main())
