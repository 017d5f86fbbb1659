"""``repatt-turtlebot2``: one Turtlebot2 run (SPEC experiment 5) in one command, or its rehearsal.

    repatt-turtlebot2 [--sim] [--duration S] [--out DIR] [--seed N] [--set KEY=VALUE ...]
        [--params FILE] [--no-record] [--no-kobuki] [--network] [--domain-id N] [--dry-run]

On the robot it starts, each with the one parameter file (``--params``, default
config/turtlebot2_real.yaml): the Kobuki driver (``kobuki_node kobuki_ros_node``, when
the ament index has it), ``kobuki_bridge``, ``mic_driver_node``, ``ros2 bag record`` of
the README's topics (when ``ros2`` and rosbag2's MCAP storage are installed; otherwise
the project's recorder writes them to run.mcap), a monitor and, last, ``controller_node``
(:mod:`repatt_ros.tools.turtlebot2.plan`); it says what it skipped and why.  ``--sim``
runs the same parameter file with ``world_node`` (free-running, one robot, the arena of
the virtual walls plus a margin, the speaker of experiment 5) in place of the driver,
the bridge and the microphone, recorded to run.mcap by the project's recorder, so the
whole run can be rehearsed on any machine.

Every process's output comes out line by line behind its name (``[controller] ...``),
and goes to ``OUT/logs/<name>.log``.  The run ends on Ctrl-C (SIGINT) or SIGTERM, after
``--duration`` s of wall time counted from the robot's first command, or when a process
exits; then every process is stopped (controller first, recorders last; SIGINT, SIGTERM
after 5 s, SIGKILL), and ``OUT`` (default runs/turtlebot2-<UTC time>) holds the log
(run.mcap or bag/), the parameter file, sim_world.yaml (``--sim``: the world's params,
config/params.yaml layout, the one file its world_node reads), summary.json and logs/.
Exit status: 0 after Ctrl-C, SIGTERM or ``--duration``; 1 when a process exited by
itself (it is named); 2 for a bad command line or parameter file.

DDS: ``--sim`` sets ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and a ``ROS_DOMAIN_ID``
no other run here holds (``--domain-id`` picks one).  On the robot the environment
decides: ``ROS_DOMAIN_ID`` as exported (``--domain-id`` overrides it), the discovery
range as exported, LOCALHOST when unset (every node runs on the robot), SUBNET with
``--network`` (to watch from a laptop on a network you trust).
"""
from __future__ import annotations

import datetime as dt
import json
import os
from pathlib import Path
import shutil
import signal
import sys
import time

from repatt_ros.common.cli import OneLineParser
from repatt_ros.core import plugins
from repatt_ros.core.params import config_dir, ParamError
from repatt_ros.core.run_params import (check_read, CONTROLLER_KEYS, FLAG_KEYS, preload_plugins, split_sets,
                                        write_params_file)
from repatt_ros.tools.swarm.processes import claim_loopback_domain, StopFlag
from repatt_ros.tools.turtlebot2.plan import (controller_entry, robot_plan, SIM_MARGIN_M, sim_plan,
                                              sim_world_params)
from repatt_ros.tools.turtlebot2.processes import PrefixedChildren

NAME = "turtlebot2"
#: s of wall time a process may take to print its ready line before the next one starts anyway
READY_TIMEOUT_S = 120.0
#: s of wall time between the checks of the run loop
POLL_S = 0.1
#: the line of the recorder / monitor that says the robot runs (turtlebot2_recorder)
RUNNING = "robot_0 running"
#: ``--sim``: the world's params file in the output folder (config/params.yaml layout)
SIM_WORLD = "sim_world.yaml"


def build_parser():
    ap = OneLineParser(prog="repatt-turtlebot2", description="One Turtlebot2 run, or its rehearsal.")
    ap.add_argument("--sim", action="store_true",
                    help="world_node in place of the robot, the bridge and the microphone")
    ap.add_argument("--params", default=None,
                    help="ROS 2 parameter file of every node (default config/turtlebot2_real.yaml)")
    ap.add_argument("--out", help="output folder (default runs/turtlebot2-<UTC time>)")
    ap.add_argument("--duration", type=float, default=None,
                    help="s of wall time from the robot's first command (default: until Ctrl-C)")
    ap.add_argument("--seed", type=int, help="the controller's seed (default: the file's)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a key of config/params.yaml for every part that reads it (the controller; "
                         "with --sim the world too, e.g. world.source_x=-2), or a controller_node "
                         "parameter, e.g. controller.variant=random_walk")
    ap.add_argument("--sim-set", action="append", default=[], metavar="KEY=VALUE",
                    help="deprecated: the same as --set")
    ap.add_argument("--sim-margin", type=float, default=SIM_MARGIN_M,
                    help="--sim: m of floor beyond the virtual walls")
    ap.add_argument("--no-record", action="store_true", help="robot: no log")
    ap.add_argument("--no-kobuki", action="store_true", help="robot: the driver runs elsewhere")
    ap.add_argument("--network", action="store_true",
                    help="robot: ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET (watch from a laptop)")
    ap.add_argument("--domain-id", type=int, help="ROS_DOMAIN_ID")
    ap.add_argument("--dry-run", action="store_true", help="print the plan and exit")
    ap.add_argument("--plugin", action="append", default=[], metavar="PATH",
                    help="a plugin file (variants, layouts, keys of its own: docs/extending.md); "
                    "repeatable; every node of the run loads it")
    return ap


def _fail(msg: str, code: int = 2) -> int:
    sys.stderr.write(f"repatt-turtlebot2: error: {msg}\n")
    return code


def _controller(args, params_file: Path) -> tuple[dict, dict, object]:
    """Return the controller's extra -p parameters, its metadata entry and (``--sim``) the world's Params.

    From the parameter file, ``--seed`` and ``--set`` (``--sim-set``: its deprecated alias):
    a key of config/params.yaml goes to every part that reads it (the controller, with
    ``--sim`` the world), a key no part reads is refused; ParamError names a bad one.  The
    world's Params (None without ``--sim``) are checked here, once, and go to the world node
    as one params file.
    """
    from repatt_ros.ros.node_params import check_values, TABLES  # lazy: rclpy (node_params), not for --help
    if args.sim_set:
        sys.stderr.write("repatt-turtlebot2: warning: --sim-set is deprecated; it is --set now\n")
    own = [n for n, p in TABLES["controller_node"].params.items() if not p.key and n != "seed"]
    keys, extra = split_sets([*args.set, *args.sim_set], own)
    check_read(keys, ("controllers", "world") if args.sim else ("controllers",), "repatt-turtlebot2")
    for key in keys:
        if key.split(".")[0] in plugins.SECTIONS:
            raise ParamError(f"--set {key}: a plugin's key cannot reach the robot's controller node "
                             "(ROS parameters are its config/params.yaml keys); change its default in "
                             "the plugin file, or run it with repatt-swarm")
    extra.update({k: v for k, v in keys.items() if k in CONTROLLER_KEYS})
    if args.seed is not None:
        extra["seed"] = args.seed
    extra = check_values("controller_node", extra)
    entry = controller_entry(params_file)
    for key, value in extra.items():
        if key in CONTROLLER_KEYS:
            entry["params"][key] = value
        else:
            entry[key] = value
    world = {k: v for k, v in keys.items() if k not in CONTROLLER_KEYS}
    return extra, entry, (sim_world_params(entry, entry["seed"], args.sim_margin, world)
                          if args.sim else None)


def _environment(args) -> str:
    """Set the DDS environment (see the module doc); returns it as one line."""
    if args.sim:
        claim_loopback_domain(args.domain_id)
    else:
        if args.network:
            os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SUBNET"
        os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        if args.domain_id is not None:
            os.environ["ROS_DOMAIN_ID"] = str(args.domain_id)
    return (f"ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID', '(unset: 0)')} "
            f"ROS_AUTOMATIC_DISCOVERY_RANGE={os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE']}")


def _prepare(args):
    """(plan, output folder, parameter file copy) or an exit status; writes the folder."""
    params_file = Path(args.params) if args.params else config_dir() / "turtlebot2_real.yaml"
    if not params_file.is_file():
        return _fail(f"--params {params_file}: no such file")
    out = Path(args.out or f"runs/turtlebot2-{dt.datetime.now(dt.timezone.utc):%Y%m%d-%H%M%S}")
    try:
        extra, entry, world = _controller(args, params_file)
    except (ParamError, ValueError) as exc:
        return _fail(str(exc))
    if not args.dry_run:
        if (out / "summary.json").exists():
            return _fail(f"--out {out}: holds a run already (summary.json)")
        (out / "logs").mkdir(parents=True, exist_ok=True)
        shutil.copy(params_file, out / params_file.name)
    meta = out / "logs" / "run_metadata.json"
    meta_value = {"command": " ".join(["repatt-turtlebot2", *sys.argv[1:]]), "seed": entry["seed"],
                  "controllers": [entry]}
    copy = out / params_file.name
    if args.sim:               # the world node on one params file: the world's Params
        from repatt_ros.ros.node_params import WORLD_FLAGS  # lazy: rclpy (node_params), not for --help
        node = {"params_file": str(out / SIM_WORLD), "lockstep": False}
        plan = sim_plan(copy, out, extra, node, meta)
        meta_value["world"] = {**{name: world.get(FLAG_KEYS[name]) for name in WORLD_FLAGS},
                               **plan.world}
        if not args.dry_run:
            write_params_file(world, out / SIM_WORLD)
    else:
        plan = robot_plan(copy, out, extra, not args.no_record, not args.no_kobuki, meta)
    if not args.dry_run:
        meta.write_text(json.dumps(meta_value))
    return plan, out, copy


def _start(plan, children: PrefixedChildren) -> bool:
    """Start the plan's processes in order, each after the previous one's ready line.

    Returns False when stopped (a signal) or when a process exited meanwhile.
    """
    for step in plan.steps:
        if StopFlag.signal is not None or children.dead():
            return False
        children.say(NAME, f"starting {step.name}: {' '.join(step.argv)}")
        watch = tuple(w for w in (step.ready, RUNNING if step.stage == 2 else "") if w)
        children.start(step.name, step.argv, watch)
        if step.ready and not children.wait_seen(step.name, step.ready, READY_TIMEOUT_S,
                                                 lambda: StopFlag.signal is not None):
            if StopFlag.signal is not None or children.dead():
                return False
            children.say(NAME, f"{step.name}: no '{step.ready}' line after {READY_TIMEOUT_S:g} s; "
                         "going on")
    return True


def _run(args, plan, children: PrefixedChildren) -> tuple[str, int]:
    """Run until a signal, the duration or a process's exit; (why it stopped, exit status)."""
    monitor = next((s.name for s in plan.steps if s.stage == 2 and s.ready == "listening"), None)
    started = time.monotonic() if _start(plan, children) else None
    t_running = None
    while True:
        if StopFlag.signal is not None:
            return signal.Signals(StopFlag.signal).name, 0
        died = children.dead()
        if died:
            name, pid, code, _ = died
            return f"{name} (pid {pid}) exited with code {code}", 1
        if started is None:
            return "start-up failed", 1
        if t_running is None and monitor and children.seen(monitor, RUNNING):
            t_running = time.monotonic()
            children.say(NAME, "the robot runs" + (f"; stopping in {args.duration:g} s"
                                                   if args.duration else "; Ctrl-C stops it"))
        if args.duration is not None and t_running is not None and \
                time.monotonic() - t_running >= args.duration:
            return f"--duration {args.duration:g} s", 0
        time.sleep(POLL_S)


def _stop(plan, children: PrefixedChildren) -> None:
    """Stop the processes stage by stage: the controller, the other nodes, the recorders."""
    for stage in (0, 1, 2):
        names = [s.name for s in plan.steps if s.stage == stage and s.name in children.argv]
        if names:
            children.say(NAME, f"stopping {', '.join(names)}")
            children.stop_some(names)
    children.close()


def _log_counts(path: Path) -> dict | None:
    """{topic: messages} from the MCAP summary of the project's recorder's log, or None."""
    try:
        from mcap.reader import make_reader  # lazy: optional dependency (mcap)
        with open(path, "rb") as f:
            summary = make_reader(f).get_summary()
        if summary is None or summary.statistics is None:
            return None
        return {ch.topic: summary.statistics.channel_message_counts.get(cid, 0)
                for cid, ch in summary.channels.items()}
    except Exception:  # noqa: BLE001 - a cut log: the counts are left out, the log stays
        return None


def _summary(args, plan, out: Path, copy: Path, env: str, why: str, code: int,
             children: PrefixedChildren, wall: float) -> dict:
    log = out / plan.log if plan.log else None
    s = {"mode": "sim" if args.sim else "robot", "command": " ".join(["repatt-turtlebot2", *sys.argv[1:]]),
         "stopped": why, "exit_code": code, "wall_s": round(wall, 3), "environment": env,
         "params_file": copy.name, "log": plan.log or None,
         "processes": [{"name": s.name, "argv": s.argv, "pid": children.pids().get(s.name),
                        "exit_code": children.exit_codes().get(s.name), "log": f"logs/{s.name}.log"}
                       for s in plan.steps if s.name in children.argv],
         "skipped": [{"what": w, "why": y} for w, y in plan.skipped]}
    if args.sim:
        s["world"] = SIM_WORLD
    if log is not None and log.suffix == ".mcap" and log.exists():
        s["messages"] = _log_counts(log)
    (out / "summary.json").write_text(json.dumps(s, indent=1) + "\n")
    return s


def main(argv=None) -> int:
    preload_plugins(argv, "repatt-turtlebot2")
    args = build_parser().parse_args(argv)
    if args.duration is not None and not args.duration > 0:
        return _fail("--duration must be > 0 s")
    prepared = _prepare(args)
    if isinstance(prepared, int):
        return prepared
    plan, out, copy = prepared
    env = _environment(args)
    if args.dry_run:
        for step in plan.steps:
            print(f"[{NAME}] would start {step.name}: {' '.join(step.argv)}")
        for what, why in plan.skipped:
            print(f"[{NAME}] skipped {what}: {why}")
        return 0
    StopFlag.install()
    children = PrefixedChildren(out / "logs")
    children.say(NAME, f"{'rehearsal (--sim)' if args.sim else 'robot run'} into {out}; {env}")
    for what, why in plan.skipped:
        children.say(NAME, f"skipped {what}: {why}")
    t0 = time.monotonic()
    try:
        why, code = _run(args, plan, children)
    finally:
        children.say(NAME, "stopping every process")
        _stop(plan, children)
    s = _summary(args, plan, out, copy, env, why, code, children, time.monotonic() - t0)
    print(f"[{NAME}] stopped: {why}; {out}: {s['log'] or 'no log'}, {copy.name}, summary.json, logs/",
          flush=True)
    if code:
        sys.stderr.write(f"repatt-turtlebot2: error: {why}\n")
    return code


if __name__ == "__main__":
    sys.exit(main())
