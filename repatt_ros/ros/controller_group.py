"""A group of lockstep controller nodes composed in one process on one executor.

    python -m repatt_ros.ros.controller_group --robots 0-17 --params params.yaml --seed 1
    python -m repatt_ros.ros.controller_group --robots 0-3 --seed 1 --set controller.variant=rep_att

``repatt-swarm --workers K`` starts one such process per group of robots; every robot
``i`` of the group is a :class:`repatt_ros.ros.controller_node.ControllerNode` in
namespace ``/robot_<i>`` with ``robot_id = i``, ``frame_prefix = robot_<i>/``,
``lockstep = true``, on one Params: config/params.yaml, then ``--params`` (a params file
in that layout: the run's, as repatt-swarm writes it,
:func:`repatt_ros.core.run_params.write_params_file`), then the ``section.key=value`` of
``--set``, read and checked once here (:func:`repatt_ros.core.params.load_params`) and
handed to every node whole (:func:`compose`, which repatt-swarm's composed mode uses
too); a ``--set`` of a node parameter of config/controller_node.yaml
(``watchdog_timeout=2``, ``use_sim_time=true``) and ``--seed`` are the nodes' own
(:func:`repatt_ros.ros.node_params.check_values`).  The nodes share rclpy's C++
``EventsExecutor``.  The process exits 0 on SIGINT / SIGTERM and when its parent
process dies (Linux: PR_SET_PDEATHSIG), and prints one error line and exits 2 on a
bad parameter.
"""
from __future__ import annotations

import signal
import sys

from repatt_ros.common.cli import OneLineParser
from repatt_ros.common.processes import die_with_parent
from repatt_ros.core.params import load_params, ParamError, Params
from repatt_ros.core.run_params import split_sets
from repatt_ros.ros.wire import topics


def parse_robots(text: str) -> list[int]:
    """``"0-3,7"`` -> [0, 1, 2, 3, 7]."""
    out: list[int] = []
    for part in text.split(","):
        a, sep, b = part.partition("-")
        try:
            lo, hi = int(a), int(b) if sep else int(a)
        except ValueError:
            raise ValueError(f"--robots: {text!r} is not a list of indices such as 0-3,7") from None
        if lo < 0 or hi < lo:
            raise ValueError(f"--robots: {part!r} is not an ascending range of indices >= 0")
        out += range(lo, hi + 1)
    return out


def compose(robots, params: Params, values: dict, batch: bool = True) -> list:
    """Return one ControllerNode per robot ``i`` of ``robots``, composed in this process.

    Namespace ``/robot_<i>``, ``robot_id = i``, ``frame_prefix = robot_<i>/``, the run's Params
    ``params`` (checked already: each node takes them whole) and the node parameters ``values``
    (name -> value: seed, lockstep ...).  ``batch``: their cores step in one call
    (:class:`repatt_ros.ros.controller_batch.LockstepBatch`).
    """
    from rclpy.parameter import Parameter  # lazy: rclpy, numba: repatt-swarm imports this module ROS-free
    from repatt_ros.ros.controller_batch import LockstepBatch
    from repatt_ros.ros.controller_node import ControllerNode
    nodes = []
    for i in robots:
        own = {"robot_id": i, "frame_prefix": topics.robot_frame_prefix(i), **values}
        nodes.append(ControllerNode(params=params, namespace=topics.robot_namespace(i), parameter_overrides=[
            Parameter(k, value=v) for k, v in own.items()]))
    if batch:
        LockstepBatch(nodes)                 # their cores step in one call
    return nodes


def build_parser():
    ap = OneLineParser(prog="controller_group",
                       description="Lockstep Rep-Att controller nodes on one executor.")
    ap.add_argument("--robots", required=True, help="indices, e.g. 0-17 or 0,2,4")
    ap.add_argument("--params", help="params file (config/params.yaml layout) over config/params.yaml, "
                    "as repatt-swarm writes it")
    ap.add_argument("--seed", type=int, help="the controllers' seed (default 0)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a key of config/params.yaml over --params, e.g. controller.variant=rep_att, "
                    "or a controller_node parameter, e.g. watchdog_timeout=2")
    ap.add_argument("--executor", choices=("events", "single"), default="events")
    ap.add_argument("--no-batch", action="store_true",
                    help="step each controller's core alone (default: once for the group, "
                    "repatt_ros.ros.controller_batch; the same decisions)")
    return ap


def group_params(args) -> tuple[Params, dict]:
    """Return (the group's Params, the nodes' own parameters) from the command line, each value checked once.

    Params: config/params.yaml, ``--params``, the schema keys of ``--set``; own: seed (``--seed``,
    default 0), ``lockstep`` true and the node parameters of ``--set``.  ParamError names a bad one.
    """
    from repatt_ros.ros.node_params import check_values, TABLES  # lazy: rclpy (node_params), not for --help
    own = [n for n, p in TABLES["controller_node"].params.items() if not p.key] + ["use_sim_time"]
    keys, names = split_sets(args.set, own)
    params = load_params(args.params, overrides=keys)
    seed = names.pop("seed", 0)
    return params, check_values("controller_node", {
        **names, "seed": seed if args.seed is None else args.seed, "lockstep": True})


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    die_with_parent()
    try:          # this process's edge: every value checked once, here
        robots = parse_robots(args.robots)
        params, extra = group_params(args)
    except ValueError as exc:          # ParamError is one
        sys.stderr.write(f"controller_group: error: {exc}\n")
        return 2
    import rclpy  # lazy: rclpy, not for --help nor a bad --robots
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.experimental import EventsExecutor
    from rclpy.signals import SignalHandlerOptions
    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):   # a flag, not an exception inside a callback
        signal.signal(sig, lambda *_: stop.append(True))
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    nodes = []
    code = 0
    try:
        nodes += compose(robots, params, extra, batch=not args.no_batch)
        ex = EventsExecutor() if args.executor == "events" else SingleThreadedExecutor()
        for n in nodes:
            ex.add_node(n)
        while not stop and rclpy.ok():   # (EventsExecutor.spin() busy-looped here; spin_once not)
            ex.spin_once(timeout_sec=0.1)
    except (ParamError, ValueError, TypeError) as exc:
        sys.stderr.write(f"controller_group: error: {exc}\n")
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for n in nodes:
            n.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
