"""``repatt-swarm --record``: every topic of the run to MCAP, with the run's metadata.

The file is written by a writer process (:class:`WriterProcess`, forked from the run's
process, on the other core): the run only queues the CDR bytes, which a sender thread
hands it in batches through a pipe; the run waits when the queue is full (back-pressure:
nothing is dropped).  A signal (Ctrl-C, a stop) can neither garble the stream nor leave the
file without its summary section.  A failed write (the disk
is full) stops the run: the writer reports it, the world stops stepping (its ``failed``),
and :meth:`Recorder.finish` raises :class:`RecordingFailed`, one line naming the file and
the simulated time reached; the log stays readable up to its last complete chunk.

The log time of each message is the world's simulated time (ns) when it was published (by
a node of this process, through its ``tap``) or received; the ``repatt_run`` metadata
holds the command and every node's parameters, so that ``repatt-replay check`` can re-run
each robot's controller (:func:`run_metadata`).
"""
from __future__ import annotations

import collections
import multiprocessing
import os
import select
import signal
import sys
import threading
import time

from repatt_ros.core import plugins
from repatt_ros.core.run_params import controller_keys
from repatt_ros.ros.wire.topics import latched_qos, LATCHED_TOPICS, record_topics
from repatt_ros.tools.mcap.log import McapRecorder, RecordingFailed, RUN_METADATA

#: messages each recorder subscription may queue (history depth)
RECORD_QUEUE_DEPTH = 1000
#: messages the run collects before it sends them to the writer process in one batch
WRITER_BATCH = 512
#: messages that may wait for the writer before the run waits for it (back-pressure)
WRITER_QUEUE = 8 * WRITER_BATCH
#: s of wall time after which a batch goes to the writer however small (a slow topic, a
#: real robot: what a crash of the run's process can lose)
WRITER_IDLE_S = 0.5


def _serve(conn, status, path: str, time_label: str, parent_ends=()) -> None:
    """Run the writer process: open ``path``, then write what ``conn`` sends until "close".

    Reports on ``status``: ("ready",) or ("error", message) after opening, ("failed",
    message) once when a write fails (the rest is read and dropped, so the run never waits
    on a dead writer), ("closed", messages written) at the end.  The file is closed with its
    summary section whatever ends the input: "close", the run's process gone (end of file:
    killed, say) or input it cannot read.  In a process group of its own, so that a signal
    to the run's group (SIGKILL after a stop timed out) leaves it to finish the file.
    """
    for end in parent_ends:                 # the run's ends of the pipes: EOF once the run is gone
        end.close()
    for sig in (signal.SIGINT, signal.SIGTERM):      # the run's process decides when to stop
        signal.signal(sig, signal.SIG_IGN)
    os.setpgid(0, 0)
    try:
        rec = McapRecorder(path, time_label=time_label)
    except (RecordingFailed, OSError) as exc:
        status.send(("error", str(exc)))
        return
    status.send(("ready",))
    failed = False
    try:
        while True:
            try:
                kind, *body = conn.recv()
            except EOFError:                 # the run's process is gone: finish the file
                break
            except Exception as exc:  # noqa: BLE001 - garbled input: keep what is written
                status.send(("failed", f"{path}: the writer process got unreadable input ({exc}); "
                             "recording stopped, the log holds what came before"))
                failed = True
                break
            if kind == "close":
                break
            if failed:
                continue
            try:
                for item in body[0]:
                    if item[0] is None:      # (None, name, values): a metadata record
                        rec.metadata(item[1], item[2])
                    else:
                        rec.write_raw(*item)
            except RecordingFailed as exc:
                status.send(("failed", str(exc)))
                failed = True
    finally:
        try:
            rec.close()
        except RecordingFailed as exc:
            if not failed:
                status.send(("failed", str(exc)))
        status.send(("closed", rec.count))


class WriterProcess:
    """A forked process that owns the MCAP file ``path`` (:class:`McapRecorder`).

    :meth:`put` queues one (topic, datatype, cdr, log_time_ns), or (None, name, values) for
    a metadata record; a sender thread of this process hands the queue to the writer in
    batches of :data:`WRITER_BATCH` through a pipe (and what is queued after
    :data:`WRITER_IDLE_S` s without a full batch).  The thread, not the caller, writes the
    pipe, and the caller takes no lock: a signal's exception (KeyboardInterrupt) is raised
    only in the main thread, between two of its bytecodes, so it can neither cut a batch in
    half (which garbles the stream) nor leave a lock held.  :meth:`put` is one atomic
    ``deque.append`` and, each batch, a byte on a wake-up pipe; it waits while
    :data:`WRITER_QUEUE` messages are queued (nothing is dropped).  ``reports`` collects the
    writer's reports (("failed", message), ("closed", written)).  Raises
    :class:`RecordingFailed` when the file cannot be opened.  Forked, so that it shares this
    process's modules as they are (a test's fake disk included) and starts at once; it never
    touches rclpy.
    """

    def __init__(self, path, time_label: str = "sim time"):
        ctx = multiprocessing.get_context("fork")
        self.conn, child = ctx.Pipe()
        self.status, status_child = ctx.Pipe(duplex=False)
        self.proc = ctx.Process(target=_serve, name="mcap-writer", daemon=True,
                                args=(child, status_child, str(path), time_label, (self.conn, self.status)))
        self.proc.start()
        child.close()                         # so that a dead writer is an EOF here
        status_child.close()
        kind, *body = self._recv()
        if kind != "ready":
            self.proc.join()
            raise RecordingFailed(body[0] if body else f"{path}: the writer process did not start")
        self.queue: collections.deque = collections.deque()
        self.reports: collections.deque = collections.deque()
        self.closed: int | None = None        # messages written, once the writer closed the file
        self.sent = 0                         # items through the pipe so far (the sender thread's)
        self.waits = 0                        # times put() waited for the writer (queue full)
        self.waited_s = 0.0                   # s of wall time put() waited in all
        self.longest_wait_s = 0.0             # s of wall time of the longest wait
        self._closing = False
        self._done = False                    # the sender thread has finished
        self._wake_r, self._wake_w = os.pipe()
        os.set_blocking(self._wake_w, False)
        self._thread = threading.Thread(target=self._pump, name="mcap-sender", daemon=True)
        self._thread.start()

    def _recv(self) -> tuple:
        try:
            return self.status.recv()
        except (EOFError, OSError):
            return ("gone",)

    def _poke(self) -> None:
        if self._wake_w is None:
            return
        try:
            os.write(self._wake_w, b"!")
        except BlockingIOError:               # wake-ups already pending
            pass

    def put(self, item: tuple) -> None:
        """Queue ``item`` for the writer (waits while the queue is full and the sender runs)."""
        self.queue.append(item)
        n = len(self.queue)
        if n == WRITER_BATCH:
            self._poke()
        elif n > WRITER_QUEUE:
            self._poke()
            t0 = time.perf_counter()
            while len(self.queue) > WRITER_QUEUE and not self._done:
                time.sleep(0.001)
            waited = time.perf_counter() - t0
            self.waits += 1
            self.waited_s += waited
            self.longest_wait_s = max(self.longest_wait_s, waited)

    def _pump(self) -> None:
        """Run the sender thread: batches to the writer, "close" when asked, the writer's reports."""
        q, alive, idle = self.queue, True, False
        while True:
            closing = self._closing
            while q and (closing or idle or len(q) >= WRITER_BATCH):
                batch = [q.popleft() for _ in range(min(len(q), WRITER_BATCH))]
                if alive:
                    try:
                        self.conn.send(("batch", batch))
                        self.sent += len(batch)
                    except OSError:           # the writer is gone: drop the rest
                        alive = False
                while alive and self.status.poll():
                    event = self._recv()
                    alive = event[0] != "gone"
                    self.reports.append(event)
                if not alive and not self.reports:
                    self.reports.append(("gone",))
            if closing:
                break
            idle = not select.select([self._wake_r], [], [], WRITER_IDLE_S)[0]
            if not idle:
                os.read(self._wake_r, 4096)
        if alive:
            try:
                self.conn.send(("close",))
            except OSError:
                pass
        while True:                           # until "closed" or the writer is gone
            event = self._recv()
            self.reports.append(event)
            if event[0] in ("closed", "gone"):
                self.closed = event[1] if event[0] == "closed" else None
                break
        self._done = True

    def close(self, timeout: float = 60.0) -> None:
        """Send what is queued, let the writer write the summary section, wait for it to exit.

        Polls a flag rather than joining the thread: no lock a signal could leave held.
        """
        self._closing = True
        self._poke()
        while not self._done:
            time.sleep(0.005)
        self.proc.join(timeout=timeout)
        if self._wake_w is not None:
            os.close(self._wake_r)
            os.close(self._wake_w)
            self._wake_w = None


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
        self.count = 0                            # messages handed to the writer
        self.tap_seconds = 0.0                    # of timing["recording"]: in the publishers' taps
        self.timing = {"recording": 0.0}         # s of wall time handing messages over so far
        self.datatypes = {}
        self.tapped = frozenset(tapped)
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
        self.writer.put((topic, datatype, raw, int(round(self.clock() * 1e9))))
        self.count += 1
        if self.writer.reports:
            self._handle()
        self.timing["recording"] += time.perf_counter() - t0

    def _handle(self) -> None:
        reports = self.writer.reports
        while reports:
            kind, *body = reports.popleft()
            if kind == "gone" and self.failed is None:
                kind, body = "failed", [f"{self.path}: the MCAP writer process exited"]
            if kind == "failed" and self.failed is None:
                self.failed = body[0]
                if self.on_failure is not None:
                    self.on_failure(body[0])

    def stats(self) -> dict:
        """Return ``{messages, waits, waited_s, longest_wait_s}``: messages handed to the writer.

        And how often / how long (s of wall time) the run waited for it (its queue of
        :data:`WRITER_QUEUE` messages full: back-pressure, nothing dropped).
        """
        w = self.writer
        return {"messages": self.count, "waits": w.waits, "waited_s": round(w.waited_s, 3),
                "longest_wait_s": round(w.longest_wait_s, 3)}

    def metadata(self, name: str, values: dict) -> None:
        """Write a metadata record."""
        self.writer.put((None, name, values))

    def finish(self):
        """Hand over the last messages, let the writer write the summary section and close.

        ``count`` is then the number of messages written.  Raises :class:`RecordingFailed`
        when a write failed, now or during the run.
        """
        if not self._closed:
            self._closed = True
            self.writer.close()
            self._handle()
            if self.writer.closed is not None:
                self.count = self.writer.closed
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


def run_metadata(params, world, controllers: list[dict]) -> dict:
    """Return what a log needs to be re-run: the command, the world's and every controller's parameters.

    ``params``: the run's one parameter set (a Params), every key of config/params.yaml,
    recorded under ``params``; logs written before it was added lack it.

    ``controllers``: a list of {namespace, every parameter of config/controller_node.yaml
    (robot_id, seed, nest_x, nest_y, lockstep, virtual_walls ...), params: {section.key:
    value}} (the core keys of config/params.yaml).
    """
    from repatt_ros.ros.node_params import declared_defaults  # lazy: rclpy (node_params), not for --help
    world_params = {name: world.get_parameter(name).value for name in declared_defaults("world_node")}
    return {"command": " ".join(["repatt-swarm"] + list(sys.argv[1:])), "seed": params.run.seed,
            "world": world_params, "controllers": controllers, "params": world.params.as_dict(),
            "plugins": plugins.records()}


def controller_entry(i: int, params, values: dict) -> dict:
    """Return the metadata entry of robot i: node parameters at top level, core keys under params.

    ``params``: the run's Params; ``values``: the controllers' own node parameters.
    """
    from repatt_ros.ros.node_params import node_defaults  # lazy: rclpy (node_params)
    own = {k: v for k, v in values.items() if k != "use_sim_time"}
    node = {**node_defaults("controller_node"), **own, "robot_id": i}
    return {"namespace": f"/robot_{i}", **node, "params": {k: params.get(k) for k in controller_keys()}}


def start_recorder(args, params, world, values: dict, composed_nodes=()):
    """Start a recorder of every topic (``topics.record_topics``) and its node.

    It writes ``args.record`` with the run's metadata (``params``: the run's Params, ``values``:
    the controllers' own node parameters); returns (Recorder, its node).  Raises
    :class:`RecordingFailed` when the file cannot be written.  The world node's and the
    ``composed_nodes``' (controller nodes in this process) per-step messages reach it through
    their ``tap``; it subscribes to the rest, and the world waits for those subscriptions
    (its markers, and every robot output not tapped) before its first step, so that the log
    starts at step 0.
    """
    import rclpy  # lazy: rclpy, not for --help
    from rclpy.parameter import Parameter
    rec_node = rclpy.create_node("repatt_recorder", parameter_overrides=[
        Parameter("use_sim_time", value=True)])
    w = world.world

    def stop_the_world(message: str) -> None:       # a full disk: the run loop stops at once
        world.failed = message

    composed = [n for n in composed_nodes if hasattr(n, "tap")]
    tapped = set(world.tapped_topics()) | {t for n in composed for t in n.tapped_topics()}
    try:
        robots = params.world.robots
        recorder = Recorder(rec_node, args.record, record_topics(robots), lambda: w.time,
                            on_failure=stop_the_world, tapped=tapped)
        recorder.metadata(RUN_METADATA, run_metadata(
            params, world, [controller_entry(i, params, values) for i in range(robots)]))
    except RecordingFailed:
        rec_node.destroy_node()
        raise
    for n in [world, *composed]:
        n.tap = recorder.tap
    world.expected_subscribers = 2
    return recorder, rec_node
