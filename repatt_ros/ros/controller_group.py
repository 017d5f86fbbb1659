"""A group of lockstep controller nodes composed in one process on one executor.

    python -m repatt_ros.ros.controller_group --robots 0-17 --params controllers.json
    python -m repatt_ros.ros.controller_group --robots 0-3 --seed 1 --set controller.variant=rep_att

``repatt-swarm --workers K`` starts one such process per group of robots; every robot
``i`` of the group is a :class:`repatt_ros.ros.controller_node.ControllerNode` in
namespace ``/robot_<i>`` with ``robot_id = i``, ``frame_prefix = robot_<i>/``,
``lockstep = true`` and the parameters of ``--params`` (a JSON file name -> value, typed:
:func:`write_group_params`, what the parent validated), then ``--set`` (``section.key=value``
of config/params.yaml or a node parameter of config/controller_node.yaml, read by
:func:`repatt_ros.core.params.parse_override`), then ``--seed``; all checked once at
start-up (:func:`repatt_ros.ros.node_params.check_values`), and again by each node as it
declares them (:func:`compose`, which repatt-swarm's composed mode uses too).  The nodes share rclpy's C++
``EventsExecutor``.  The process exits 0 on SIGINT / SIGTERM and when its parent
process dies (Linux: PR_SET_PDEATHSIG), and prints one error line and exits 2 on a
bad parameter.
"""
from __future__ import annotations

import json
from pathlib import Path
import signal
import sys

from repatt_ros.common.cli import OneLineParser
from repatt_ros.common.processes import die_with_parent
from repatt_ros.core.params import ParamError, parse_override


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


def write_group_params(values: dict, path) -> Path:
    """Write controller parameters (name -> typed value) as JSON to ``path``, for ``--params``; return it.

    JSON keeps each value's type (a float stays a float, ``Infinity`` included), so the group
    gets exactly the values its parent validated.
    """
    path = Path(path)
    path.write_text(json.dumps(values, indent=1, sort_keys=True))
    return path


def read_group_params(path) -> dict:
    """Return the {name: value} mapping of a ``--params`` JSON file; ValueError naming it when unreadable."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError) as exc:
        raise ValueError(f"--params {path}: not a readable JSON file ({exc})") from None
    if not isinstance(data, dict):
        raise ValueError(f"--params {path}: expected a mapping of parameter names to values")
    return data


def compose(robots, values: dict, batch: bool = True) -> list:
    """Return one ControllerNode per robot ``i`` of ``robots``, composed in this process.

    Namespace ``/robot_<i>``, ``robot_id = i``, ``frame_prefix = robot_<i>/`` and the
    parameters ``values`` (name -> value; each node checks them as it declares them).
    ``batch``: their cores step in one call (:class:`repatt_ros.ros.controller_batch.LockstepBatch`).
    """
    from rclpy.parameter import Parameter
    from repatt_ros.ros.wire import topics
    from repatt_ros.ros.controller_node import ControllerNode
    nodes = []
    for i in robots:
        own = {"robot_id": i, "frame_prefix": topics.robot_frame_prefix(i), **values}
        nodes.append(ControllerNode(namespace=topics.robot_namespace(i), parameter_overrides=[
            Parameter(k, value=v) for k, v in own.items()]))
    if batch:
        from repatt_ros.ros.controller_batch import LockstepBatch
        LockstepBatch(nodes)                 # their cores step in one call
    return nodes


def build_parser():
    ap = OneLineParser(prog="controller_group",
                       description="Lockstep Rep-Att controller nodes on one executor.")
    ap.add_argument("--robots", required=True, help="indices, e.g. 0-17 or 0,2,4")
    ap.add_argument("--params", help="JSON file of controller parameters (name -> value), as "
                    "repatt-swarm writes it")
    ap.add_argument("--seed", type=int, help="the controllers' seed (default: --params', else 0)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a controller parameter over --params, e.g. controller.variant=rep_att")
    ap.add_argument("--executor", choices=("events", "single"), default="events")
    ap.add_argument("--no-batch", action="store_true",
                    help="step each controller's core alone (default: once for the group, "
                    "repatt_ros.ros.controller_batch; the same decisions)")
    return ap


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    die_with_parent()
    try:
        robots = parse_robots(args.robots)
        extra = read_group_params(args.params) if args.params else {}
        extra.update(parse_override(item) for item in args.set)
        if args.seed is not None:
            extra["seed"] = args.seed
    except ValueError as exc:
        sys.stderr.write(f"controller_group: error: {exc}\n")
        return 2
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.experimental import EventsExecutor

    from repatt_ros.ros.node_params import check_values

    try:          # this process's edge: every value checked once, here
        extra = check_values("controller_node", {"seed": 0, **extra, "lockstep": True})
    except ParamError as exc:
        sys.stderr.write(f"controller_group: error: {exc}\n")
        return 2
    from rclpy.signals import SignalHandlerOptions
    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):   # a flag, not an exception inside a callback
        signal.signal(sig, lambda *_: stop.append(True))
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    nodes = []
    code = 0
    try:
        nodes += compose(robots, extra, batch=not args.no_batch)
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
