"""``repatt-swarm --record``: every topic of the run to MCAP, with the run's metadata.

The file is written by a writer process (:class:`WriterProcess`, forked from the run's
process, on the other core): the run only hands it the CDR bytes, in batches through a
pipe, which blocks when full (back-pressure: nothing is dropped).  A failed write (the disk
is full) stops the run: the writer reports it, the world stops stepping (its ``failed``),
and :meth:`Recorder.finish` raises :class:`RecordingFailed`, one line naming the file and
the simulated time reached; the log stays readable up to its last complete chunk.

The log time of each message is the world's simulated time (ns) when it was published (by
a node of this process, through its ``tap``) or received; the ``repatt_run`` metadata
holds the command and every node's parameters, so that ``repatt-replay check`` can re-run
each robot's controller (:func:`run_metadata`).
"""
from __future__ import annotations

import sys
import time

from repatt_ros.tools.mcap_log import McapRecorder, RecordingFailed, RUN_METADATA

#: messages each recorder subscription may queue (history depth)
RECORD_QUEUE_DEPTH = 1000
#: messages the run collects before it sends them to the writer process in one batch
WRITER_BATCH = 512


def _serve(conn, status, path: str, time_label: str) -> None:
    """Run the writer process: open ``path``, then write what ``conn`` sends until "close".

    Reports on ``status``: ("ready",) or ("error", message) after opening, ("failed",
    message) once when a write fails (the rest is read and dropped, so the run never waits
    on a dead writer), ("closed", messages written) at the end.
    """
    import signal
    for sig in (signal.SIGINT, signal.SIGTERM):      # the run's process decides when to stop
        signal.signal(sig, signal.SIG_IGN)
    try:
        rec = McapRecorder(path, time_label=time_label)
    except (RecordingFailed, OSError) as exc:
        status.send(("error", str(exc)))
        return
    status.send(("ready",))
    failed = False
    while True:
        kind, *body = conn.recv()
        try:
            if kind == "batch" and not failed:
                for item in body[0]:
                    rec.write_raw(*item)
            elif kind == "meta":
                rec.metadata(*body)
            elif kind == "close":
                rec.close()
                status.send(("closed", rec.count))
                return
        except RecordingFailed as exc:
            if not failed:
                status.send(("failed", str(exc)))
            failed = True
            if kind == "close":
                status.send(("closed", rec.count))
                return


class WriterProcess:
    """A forked process that owns the MCAP file ``path`` (:class:`McapRecorder`).

    :meth:`send` hands it a batch of (topic, datatype, cdr, log_time_ns); :meth:`events`
    returns its reports so far.  Raises :class:`RecordingFailed` when the file cannot be
    opened.  Forked, so that it shares this process's modules as they are (a test's fake
    disk included) and starts at once; it never touches rclpy.
    """

    def __init__(self, path, time_label: str = "sim time"):
        import multiprocessing
        ctx = multiprocessing.get_context("fork")
        self.conn, child = ctx.Pipe()
        self.status, status_child = ctx.Pipe(duplex=False)
        self.proc = ctx.Process(target=_serve, args=(child, status_child, str(path), time_label),
                                name="mcap-writer", daemon=True)
        self.proc.start()
        kind, *body = self.status.recv()
        if kind == "error":
            self.proc.join()
            raise RecordingFailed(body[0])

    def send(self, *message) -> None:
        self.conn.send(message)

    def events(self, wait: bool = False) -> list[tuple]:
        """Return the writer's reports so far (``wait``: until it has closed the file)."""
        out = []
        while wait or self.status.poll():
            try:
                event = self.status.recv()
            except EOFError:                  # the writer is gone
                break
            out.append(event)
            if event[0] == "closed":
                break
        return out


class Recorder:
    """Every message of the given topics to MCAP with the world's sim time, through a writer process.

    Two ways in, both batched to the :class:`WriterProcess`:

    * :meth:`tap` -- the CDR bytes a node of this process publishes (the world node's and
      composed controllers' per-step topics: ``tapped``), handed over at publish time,
      without a DDS subscription (each would be a second delivery of every message);
    * raw subscriptions to every other topic of ``topics`` (markers, diagnostics, the
      commands of controllers in other processes).

    ``topics``: (topic name, message class) pairs; ``clock()``: the simulated time in s (the
    log time); ``on_failure(message)``: called once when a write failed (the disk is full),
    so that the run stops; the error is raised by :meth:`finish`.  ``time_label``: what the
    clock's time is called in that error ("sim time"; "log time" for a wall clock).
    """

    def __init__(self, node, path, topics, clock, on_failure=None, time_label: str = "sim time",
                 tapped=()):
        self.path = path
        self.writer = WriterProcess(path, time_label)
        self.clock = clock
        self.on_failure = on_failure
        self.failed: str | None = None
        self._closed = False
        self._reported = False
        self._batch: list = []
        self.count = 0                            # messages handed to the writer
        self.tap_seconds = 0.0                    # of timing["recording"]: in the publishers' taps
        self.timing = {"recording": 0.0}         # s of wall time handing messages over so far
        self.datatypes = {}
        self.tapped = frozenset(tapped)
        from repatt_ros.ros.protocol import LATCHED_TOPICS, latched_qos
        for topic, msg_type in topics:
            datatype = f"{msg_type.__module__.split('.')[0]}/msg/{msg_type.__name__}"
            self.datatypes[topic] = datatype
            if topic in self.tapped:
                continue
            qos = latched_qos() if topic in LATCHED_TOPICS else RECORD_QUEUE_DEPTH
            node.create_subscription(msg_type, topic,
                                     lambda raw, t=topic, d=datatype: self._put(t, d, raw),
                                     qos, raw=True)

    def tap(self, topic: str, raw: bytes) -> None:
        """Record ``raw`` (CDR bytes) just published on ``topic`` (one of ``tapped``) by this process."""
        t0 = time.perf_counter()
        self._put(topic, self.datatypes[topic], raw)
        self.tap_seconds += time.perf_counter() - t0

    def _put(self, topic, datatype, raw):
        t0 = time.perf_counter()
        self._batch.append((topic, datatype, raw, int(round(self.clock() * 1e9))))
        self.count += 1
        if len(self._batch) >= WRITER_BATCH:
            self._flush()
        self.timing["recording"] += time.perf_counter() - t0

    def _flush(self) -> None:
        if self._batch and self.failed is None:
            self.writer.send("batch", self._batch)
        self._batch = []
        self._handle(self.writer.events())

    def _handle(self, events) -> None:
        for kind, *body in events:
            if kind == "failed" and self.failed is None:
                self.failed = body[0]
                if self.on_failure is not None:
                    self.on_failure(body[0])

    def metadata(self, name: str, values: dict) -> None:
        """Write a metadata record."""
        self.writer.send("meta", name, values)

    def finish(self):
        """Hand over the last messages, let the writer write the summary section and close.

        Raises :class:`RecordingFailed` when a write failed, now or during the run.
        """
        if not self._closed:
            self._closed = True
            self._flush()
            self.writer.send("close")
            self._handle(self.writer.events(wait=True))
            self.writer.proc.join(timeout=60)
        if self.failed is not None:
            self._reported = True
            raise RecordingFailed(self.failed)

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


def start_recorder(args, world, values: dict, composed_nodes=()):
    """Start a recorder of every topic (``protocol.record_topics``) and its node.

    It writes ``args.record`` with the run's metadata; returns (Recorder, its node).  Raises
    :class:`RecordingFailed` when the file cannot be written.  The world node's and the
    ``composed_nodes``' (controller nodes in this process) per-step messages reach it through
    their ``tap``; it subscribes to the rest, and the world waits for those subscriptions
    (its markers, and every robot output not tapped) before its first step, so that the log
    starts at step 0.
    """
    import rclpy
    from rclpy.parameter import Parameter
    from repatt_ros.ros.protocol import record_topics
    rec_node = rclpy.create_node("repatt_recorder", parameter_overrides=[
        Parameter("use_sim_time", value=True)])
    w = world.world

    def stop_the_world(message: str) -> None:       # a full disk: the run loop stops at once
        world.failed = message

    composed = [n for n in composed_nodes if hasattr(n, "tap")]
    tapped = set(world.tapped_topics()) | {t for n in composed for t in n.tapped_topics()}
    try:
        recorder = Recorder(rec_node, args.record, record_topics(args.robots), lambda: w.time,
                            on_failure=stop_the_world, tapped=tapped)
        recorder.metadata(RUN_METADATA, run_metadata(
            args, world, [controller_entry(i, values) for i in range(args.robots)]))
    except RecordingFailed:
        rec_node.destroy_node()
        raise
    for n in [world, *composed]:
        n.tap = recorder.tap
    world.expected_subscribers = 2
    return recorder, rec_node
