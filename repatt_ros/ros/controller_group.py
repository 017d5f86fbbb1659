"""A group of lockstep controller nodes composed in one process on one executor.

    python -m repatt_ros.ros.controller_group --robots 0-17 --seed 1 --set controller.variant=rep_att

``repatt-swarm`` starts one such process per group of robots (its composed mode);
every robot ``i`` of the group is a :class:`repatt_ros.ros.controller_node.ControllerNode`
in namespace ``/robot_<i>`` with ``robot_id = i``, ``frame_prefix = robot_<i>/``, ``seed``,
``lockstep = true`` and
the ``--set`` parameters (``section.key=value`` of config/params.yaml or a node
parameter of config/controller_node.yaml).  The nodes share rclpy's C++
``EventsExecutor``.  The process exits 0 on SIGINT / SIGTERM and when its parent
process dies (Linux: PR_SET_PDEATHSIG), and prints one error line and exits 2 on a
bad parameter.
"""
from __future__ import annotations

import signal
import sys

from repatt_ros.common.cli import OneLineParser
from repatt_ros.common.processes import die_with_parent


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


def typed(value: str):
    """Return a ``--set`` value as the YAML scalar it spells (0.05 -> float, true -> bool)."""
    import yaml
    return yaml.safe_load(value)


def build_parser():
    ap = OneLineParser(prog="controller_group",
                       description="Lockstep Rep-Att controller nodes on one executor.")
    ap.add_argument("--robots", required=True, help="indices, e.g. 0-17 or 0,2,4")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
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
        extra = {}
        for item in args.set:
            key, sep, value = item.partition("=")
            if not sep:
                raise ValueError(f"--set {item!r}: expected KEY=VALUE")
            extra[key.strip()] = typed(value.strip())
    except ValueError as exc:
        sys.stderr.write(f"controller_group: error: {exc}\n")
        return 2
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.experimental import EventsExecutor
    from rclpy.parameter import Parameter

    from repatt_ros.ros import protocol as itf
    from repatt_ros.ros.controller_node import ControllerNode
    from repatt_ros.ros.node_params import check_values
    from repatt_ros.core.params import ParamError

    try:
        extra = check_values("controller_node", extra)
    except ParamError as exc:
        sys.stderr.write(f"controller_group: error: --set {exc}\n")
        return 2
    from rclpy.signals import SignalHandlerOptions
    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):   # a flag, not an exception inside a callback
        signal.signal(sig, lambda *_: stop.append(True))
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    nodes = []
    code = 0
    try:
        for i in robots:
            values = {"robot_id": i, "seed": args.seed, "lockstep": True,
                      "frame_prefix": itf.robot_frame_prefix(i), **extra}
            nodes.append(ControllerNode(namespace=itf.robot_namespace(i), parameter_overrides=[
                Parameter(k, value=v) for k, v in values.items()]))
        if not args.no_batch:
            from repatt_ros.ros.controller_batch import LockstepBatch
            LockstepBatch(nodes)                 # their cores step in one call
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
