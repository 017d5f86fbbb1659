"""``repatt-swarm --record``: every topic of the run to MCAP, with the run's metadata.

The log time of each message is the world's simulated time (ns); the ``repatt_run``
metadata holds the command and every node's parameters, so that ``repatt-replay check``
can re-run each robot's controller (:func:`run_metadata`).
"""
from __future__ import annotations

import sys

from repatt_ros.tools.mcap_log import RUN_METADATA, McapRecorder

#: messages each recorder subscription may queue (history depth)
RECORD_QUEUE_DEPTH = 1000


class Recorder:
    """Raw subscriptions to the given topics, written to MCAP with the world's sim time.

    ``topics``: (topic name, message class) pairs; ``clock()``: the simulated time in s.
    """

    def __init__(self, node, path, topics, clock):
        self.rec = McapRecorder(path)
        self.clock = clock
        for topic, msg_type in topics:
            datatype = f"{msg_type.__module__.split('.')[0]}/msg/{msg_type.__name__}"
            node.create_subscription(msg_type, topic,
                                     lambda raw, t=topic, d=datatype: self._on(t, d, raw),
                                     RECORD_QUEUE_DEPTH, raw=True)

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
    from repatt_ros.ros.node_params import declared_defaults
    world_params = {name: world.get_parameter(name).value for name in declared_defaults("world_node")}
    return {"command": " ".join(["repatt-swarm"] + list(sys.argv[1:])), "seed": args.seed,
            "world": world_params, "controllers": controllers}


def controller_entry(i: int, values: dict) -> dict:
    """The metadata entry of robot i: node parameters at top level, core keys under params."""
    from repatt_ros.ros.node_params import CONTROLLER_KEYS, declared_defaults, node_defaults
    defaults = declared_defaults("controller_node")
    own = {k: v for k, v in values.items() if k not in CONTROLLER_KEYS and k != "use_sim_time"}
    node = {**node_defaults("controller_node"), **own, "robot_id": i}
    core = {k: values.get(k, defaults[k]) for k in CONTROLLER_KEYS}
    return {"namespace": f"/robot_{i}", **node, "params": core}


def start_recorder(args, world, values: dict):
    """A recorder node subscribed to every topic (``protocol.record_topics``), writing
    ``args.record`` with the run's metadata; returns (Recorder, its node).

    The world then waits for two subscribers (controller and recorder) on every robot
    output before its first step, so that the log starts at step 0.
    """
    import rclpy
    from rclpy.parameter import Parameter
    from repatt_ros.ros.protocol import record_topics
    rec_node = rclpy.create_node("repatt_recorder", parameter_overrides=[
        Parameter("use_sim_time", value=True)])
    w = world.world
    recorder = Recorder(rec_node, args.record, record_topics(args.robots), lambda: w.time)
    recorder.rec.metadata(RUN_METADATA, run_metadata(
        args, world, [controller_entry(i, values) for i in range(args.robots)]))
    world.expected_subscribers = 2
    return recorder, rec_node
