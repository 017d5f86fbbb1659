"""``repatt-swarm --record``: every topic of the run to MCAP, with the run's metadata.

A failed write (the disk is full) stops the run: the world stops stepping (its
``failed``), and :meth:`Recorder.finish` raises :class:`RecordingFailed`, one line naming
the file and the simulated time reached; the log stays readable up to its last complete chunk.

The log time of each message is the world's simulated time (ns); the ``repatt_run``
metadata holds the command and every node's parameters, so that ``repatt-replay check``
can re-run each robot's controller (:func:`run_metadata`).
"""
from __future__ import annotations

import sys
import time

from repatt_ros.tools.mcap_log import McapRecorder, RecordingFailed, RUN_METADATA

#: messages each recorder subscription may queue (history depth)
RECORD_QUEUE_DEPTH = 1000


class Recorder:
    """Raw subscriptions to the given topics, written to MCAP with the world's sim time.

    ``topics``: (topic name, message class) pairs; ``clock()``: the simulated time in s;
    ``on_failure(message)``: called once when a write fails (the disk is full), so that the
    run stops; the error is raised by :meth:`finish`.  ``time_label``: what the clock's time
    is called in that error ("sim time"; "log time" for a wall clock).
    """

    def __init__(self, node, path, topics, clock, on_failure=None, time_label: str = "sim time"):
        self.rec = McapRecorder(path, time_label=time_label)
        self.clock = clock
        self.on_failure = on_failure
        self._reported = False
        self.timing = {"recording": 0.0}         # s of wall time writing messages so far
        from repatt_ros.ros.protocol import LATCHED_TOPICS, latched_qos
        for topic, msg_type in topics:
            datatype = f"{msg_type.__module__.split('.')[0]}/msg/{msg_type.__name__}"
            qos = latched_qos() if topic in LATCHED_TOPICS else RECORD_QUEUE_DEPTH
            node.create_subscription(msg_type, topic,
                                     lambda raw, t=topic, d=datatype: self._on(t, d, raw),
                                     qos, raw=True)

    def _on(self, topic, datatype, raw):
        """Write one message; after a failed write nothing more (``on_failure`` was told)."""
        t0 = time.perf_counter()
        try:
            self.rec.write_raw(topic, datatype, raw, int(round(self.clock() * 1e9)))
        except RecordingFailed as exc:
            if self.on_failure is not None:
                self.on_failure(str(exc))
        self.timing["recording"] += time.perf_counter() - t0

    def finish(self):
        """Write the last chunk and the summary section.

        Raises :class:`RecordingFailed` when a write failed, now or during the run.
        """
        try:
            if self.rec.failed is not None:
                raise self.rec.failed
            self.rec.close()
        except RecordingFailed:
            self._reported = True
            raise

    def close(self):
        """Finish the log if not done yet; a failure not reported yet goes to stderr, never raised."""
        reported = self._reported
        try:
            self.finish()
        except RecordingFailed as exc:
            if not reported:
                sys.stderr.write(f"repatt-swarm: error: {exc}\n")


def run_metadata(args, world, controllers: list[dict]) -> dict:
    """Return what a log needs to be re-run: the command, the world's and every controller's parameters.

    ``controllers``: a list of {namespace, every parameter of config/controller_node.yaml
    (robot_id, seed, nest_x, nest_y, lockstep, virtual_walls ...), params: {section.key:
    value}} (the core keys of config/params.yaml).
    """
    from repatt_ros.ros.node_params import declared_defaults
    world_params = {name: world.get_parameter(name).value for name in declared_defaults("world_node")}
    return {"command": " ".join(["repatt-swarm"] + list(sys.argv[1:])), "seed": args.seed,
            "world": world_params, "controllers": controllers}


def controller_entry(i: int, values: dict) -> dict:
    """Return the metadata entry of robot i: node parameters at top level, core keys under params."""
    from repatt_ros.ros.node_params import CONTROLLER_KEYS, declared_defaults, node_defaults
    defaults = declared_defaults("controller_node")
    own = {k: v for k, v in values.items() if k not in CONTROLLER_KEYS and k != "use_sim_time"}
    node = {**node_defaults("controller_node"), **own, "robot_id": i}
    core = {k: values.get(k, defaults[k]) for k in CONTROLLER_KEYS}
    return {"namespace": f"/robot_{i}", **node, "params": core}


def start_recorder(args, world, values: dict):
    """Start a recorder node subscribed to every topic (``protocol.record_topics``).

    It writes ``args.record`` with the run's metadata; returns (Recorder, its node).  Raises
    :class:`RecordingFailed` when the file cannot be written.

    The world then waits for two subscribers (controller and recorder) on every robot
    output before its first step, so that the log starts at step 0.
    """
    import rclpy
    from rclpy.parameter import Parameter
    from repatt_ros.ros.protocol import record_topics
    rec_node = rclpy.create_node("repatt_recorder", parameter_overrides=[
        Parameter("use_sim_time", value=True)])
    w = world.world

    def stop_the_world(message: str) -> None:       # a full disk: the run loop stops at once
        world.failed = message

    try:
        recorder = Recorder(rec_node, args.record, record_topics(args.robots), lambda: w.time,
                            on_failure=stop_the_world)
        recorder.rec.metadata(RUN_METADATA, run_metadata(
            args, world, [controller_entry(i, values) for i in range(args.robots)]))
    except RecordingFailed:
        rec_node.destroy_node()
        raise
    world.expected_subscribers = 2
    return recorder, rec_node
