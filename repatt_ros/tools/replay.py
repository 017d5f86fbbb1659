"""Replay of a recorded run (an MCAP log of ``repatt-swarm --record``): the logic of ``repatt-replay``.

* :func:`summarize` -- topics, message counts, duration, delivered over time.
* :func:`check` -- re-executes one robot's recorded sensor streams through the
  controller core (:class:`repatt_ros.core.robot_controller.RobotController`, the code
  ``controller_node`` runs) and compares its decisions with the recorded
  ``cmd_vel`` / ``speaker`` / ``state`` / ``requests``, message by message.
* :func:`render` -- draws the run frame by frame as the paper's snapshots do
  (:func:`draw_arena`, colours of :mod:`sim_world.snapshots`), into PNGs, a GIF or an MP4.
* :func:`play` -- republishes the log onto ROS topics (raw CDR bytes, the recorded
  types), in log-time order, paced by the log time, with ``/clock``.

Pairing in :func:`check`: a lockstep controller steps once it has one message on
each of the seven per-step inputs, so step k uses the k-th message of each input
topic (in the order the world publishes them: mic/repulsion, mic/attraction,
bumper, targets, carried, processing, then odom) and its decisions are the k-th
recorded message of each output topic; the recorded values are fed as they are on
the wire (float32 intensities as float32), so a lockstep log matches exactly.  A
free-running controller (``lockstep`` false) steps on each ``odom`` with the
latest inputs in log-time order.  The sim time of a step is the log time of its
``odom`` message.

A truncated log (the writer was killed) is read up to its last complete record
(:func:`repatt_ros.tools.mcap_log.read_messages`, which warns with
:class:`repatt_ros.tools.mcap_log.TruncatedLog` how much was lost); everything here works
on the recovered part.  Bad input raises :class:`ReplayError` (one clear line).
"""
from __future__ import annotations

import importlib
import json
import math
import os
import re
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable, Iterator

import numpy as np

from repatt_ros.ros import protocol as itf
from sim_world.snapshots import draw_arena

MCAP_MAGIC = b"\x89MCAP0\r\n"
RUN_METADATA = "repatt_run"
CLOCK_TOPIC = "/clock"
DELIVERED_TOPIC = "/world/delivered"
MARKERS_TOPIC = "/world/markers"
#: per-step inputs of a controller, in the order the world node publishes them (odom last)
INPUT_TOPICS = (itf.MIC_REPULSION, itf.MIC_ATTRACTION, itf.BUMPER, itf.TARGETS, itf.CARRIED,
                itf.PROCESSING, itf.ODOM)
#: decisions of a controller, one message each per step
OUTPUT_TOPICS = (itf.CMD_VEL, itf.SPEAKER, itf.STATE, itf.REQUESTS)
_ROBOT_RE = re.compile(r"^/robot_(\d+)/odom$")


class ReplayError(ValueError):
    """Bad input (missing file, not an MCAP log, unknown robot or topic); one clear line."""


# ---------------------------------------------------------------------------- the log
def open_log(path) -> Path:
    """``path`` as a Path after checking it is a readable MCAP file (else :class:`ReplayError`)."""
    p = Path(path)
    if not p.exists():
        raise ReplayError(f"{p}: no such file")
    if not p.is_file():
        raise ReplayError(f"{p}: not a file")
    try:
        with open(p, "rb") as f:
            head = f.read(len(MCAP_MAGIC))
    except OSError as exc:
        raise ReplayError(f"{p}: cannot read: {exc.strerror or exc}") from None
    if head != MCAP_MAGIC:
        raise ReplayError(f"{p}: not an MCAP file")
    return p


def _summary(path):
    """The MCAP summary section, or None (a truncated or unfinished log)."""
    from mcap.reader import make_reader
    try:
        with open(path, "rb") as f:
            return make_reader(f).get_summary()
    except Exception:  # noqa: BLE001 - any damage: no usable summary
        return None


def _stream_records(path):
    """Records of the file up to the last complete one (any damage ends the stream)."""
    from mcap.stream_reader import StreamReader
    with open(path, "rb") as f:
        try:
            yield from StreamReader(f, skip_magic=False).records
        except Exception:  # noqa: BLE001 - the cut of a truncated log
            return


def is_truncated(path) -> bool:
    """True when the log has no summary (its writer did not finish: killed, cut short)."""
    return _summary(open_log(path)) is None


@dataclass(frozen=True)
class ChannelInfo:
    topic: str
    datatype: str            # pkg/msg/Name
    qos_yaml: str = ""       # offered_qos_profiles, as recorded


def channels(path) -> dict[str, ChannelInfo]:
    """Topic -> :class:`ChannelInfo` of every channel of the log (from the summary, else streamed)."""
    from mcap.records import Channel, Schema
    path = open_log(path)
    summ = _summary(path)
    if summ is not None:
        schemas, chans = summ.schemas, summ.channels.values()
    else:
        schemas, chans = {}, []
        for record in _stream_records(path):
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                chans.append(record)
    out = {}
    for ch in chans:
        schema = schemas.get(ch.schema_id)
        out[ch.topic] = ChannelInfo(ch.topic, schema.name if schema is not None else "",
                                    ch.metadata.get("offered_qos_profiles", ""))
    return out


def metadata(path) -> dict[str, dict[str, str]]:
    """Metadata records ``{name: {key: value}}`` (through the summary's index, else streamed:
    a truncated log keeps the records written before its last complete one)."""
    from mcap.reader import make_reader
    from mcap.records import Metadata
    path = open_log(path)
    out = {}
    summ = _summary(path)
    if summ is not None and summ.metadata_indexes is not None:
        try:
            with open(path, "rb") as f:
                for record in make_reader(f).iter_metadata():
                    out[record.name] = dict(record.metadata)
            return out
        except Exception:  # noqa: BLE001 - a damaged index: stream instead
            out = {}
    for record in _stream_records(path):
        if isinstance(record, Metadata):
            out[record.name] = dict(record.metadata)
    return out


def run_metadata(path) -> dict | None:
    """The ``repatt_run`` record of ``repatt-swarm --record`` with JSON values decoded, or None."""
    raw = metadata(path).get(RUN_METADATA)
    if raw is None:
        return None
    out = {}
    for key, value in raw.items():
        try:
            out[key] = json.loads(value) if key != "command" else value
        except (TypeError, ValueError):
            out[key] = value
    return out


def messages(path, topics=None, decode=True) -> Iterator[tuple[str, int, object]]:
    """(topic, log_time_ns, message or CDR bytes) in log-time order (see mcap_log.read_messages)."""
    from repatt_ros.tools.mcap_log import read_messages
    yield from read_messages(str(open_log(path)), topics=list(topics) if topics else None,
                             decode=decode)


def robots_in(topics: Iterable[str]) -> list[int]:
    """Indices i of the robots with a ``/robot_<i>/odom`` topic, sorted."""
    return sorted(int(m.group(1)) for m in map(_ROBOT_RE.match, topics) if m)


def _int32(cdr: bytes) -> int:
    """The value of a std_msgs/Int32 from its CDR bytes (encapsulation header + int32)."""
    order = "little" if cdr[1] & 1 else "big"
    return int.from_bytes(cdr[4:8], order, signed=True)


# ---------------------------------------------------------------------------- summary
def summarize(path, rows: int = 8) -> dict:
    """Topics ``{name: {type, count}}``, ``messages``, ``duration_s``, ``delivered`` [[t_s, n], ...]
    (``rows`` evenly spaced times from the first to the last message, the latest count at
    each), ``truncated`` (no summary: read up to the last complete record), ``start_s``, ``end_s``."""
    path = open_log(path)
    info = channels(path)
    counts = dict.fromkeys(info, 0)
    series: list[tuple[int, int]] = []
    t0 = t1 = None
    for topic, t, data in messages(path, decode=False):
        counts[topic] = counts.get(topic, 0) + 1
        t0 = t if t0 is None else min(t0, t)
        t1 = t if t1 is None else max(t1, t)
        if topic == DELIVERED_TOPIC and len(data) >= 8:
            series.append((t, _int32(data)))
    delivered = []
    if series and t0 is not None:
        series.sort(key=lambda s: s[0])
        n = max(1, int(rows))
        times = [t0 + (t1 - t0) * k / (n - 1) for k in range(n)] if n > 1 else [t1]
        j, value = 0, None
        for tk in times:
            while j < len(series) and series[j][0] <= tk + 0.5:
                value = series[j][1]
                j += 1
            if value is not None:
                delivered.append([round(tk * 1e-9, 9), value])
    return {
        "topics": {name: {"type": info[name].datatype if name in info else "", "count": counts[name]}
                   for name in sorted(counts)},
        "messages": sum(counts.values()),
        "duration_s": round((t1 - t0) * 1e-9, 9) if t0 is not None else 0.0,
        "start_s": round(t0 * 1e-9, 9) if t0 is not None else None,
        "end_s": round(t1 * 1e-9, 9) if t1 is not None else None,
        "delivered": delivered,
        "truncated": _summary(path) is None,
    }


# ---------------------------------------------------------------------------- check
def controller_for(meta: dict | None, robot: int, overrides=(), seed: int | None = None,
                   lockstep: bool | None = None):
    """(RobotController, lockstep) of robot ``robot`` as the run had it.

    Parameters from the log's ``repatt_run`` metadata (``meta``, as :func:`run_metadata`
    gives it), then ``overrides`` (``key=value`` strings or a mapping); ``seed`` and
    ``lockstep`` replace the recorded ones.  Without metadata for the robot the
    defaults of config/params.yaml are used, but only when the caller gives overrides
    or a seed; otherwise :class:`ReplayError`.
    """
    from repatt_ros.core.params import apply_overrides, load_params
    from repatt_ros.core.robot_controller import RobotController

    entry = None
    if meta and isinstance(meta.get("controllers"), list):
        ns = itf.robot_namespace(robot)
        entry = next((c for c in meta["controllers"] if isinstance(c, dict)
                      and c.get("namespace") == ns), None)
    if entry is None and not overrides and seed is None:
        what = "no repatt_run metadata" if not meta else \
            f"no controller entry for robot_{robot} in its repatt_run metadata"
        raise ReplayError(f"the log has {what} (not recorded by repatt-swarm --record?); give "
                          "the controller parameters with --set KEY=VALUE and/or --seed N")
    entry = entry or {}
    params = load_params()
    if entry.get("params"):
        params = apply_overrides(params, entry["params"])
    if overrides:
        params = apply_overrides(params, overrides)
    kwargs = {}
    walls = _virtual_walls(entry, params.robot.radius)
    if walls is not None:
        kwargs["virtual_walls"] = walls
    ctrl = RobotController(params, seed=int(seed if seed is not None else entry.get("seed", 0)),
                           robot_id=int(entry.get("robot_id", robot)),
                           nest_x=float(entry.get("nest_x", 0.0)),
                           nest_y=float(entry.get("nest_y", 0.0)), **kwargs)
    return ctrl, bool(entry.get("lockstep", True) if lockstep is None else lockstep)


def _virtual_walls(entry: dict, radius: float):
    """The controller's virtual walls when its metadata entry holds the controller_node
    ``virtual_walls*`` parameters (:mod:`repatt_ros.core.virtual_walls`), else None."""
    try:
        from repatt_ros.core.virtual_walls import PARAMETERS, walls_from_settings
    except ImportError:
        return None
    if not all(k in entry for k in PARAMETERS):
        return None
    try:
        return walls_from_settings({k: entry[k] for k in PARAMETERS}, radius)
    except ValueError as exc:
        raise ReplayError(f"recorded controller parameters: {exc}") from None


def _expected_values(d) -> dict:
    return {itf.CMD_VEL: {"linear": [d.linear, 0.0, 0.0], "angular": [0.0, 0.0, d.angular]},
            itf.SPEAKER: list(d.speaker), itf.STATE: d.state, itf.REQUESTS: list(d.requests)}


def _recorded_value(topic: str, msg):
    if topic == itf.CMD_VEL:
        return {"linear": [msg.linear.x, msg.linear.y, msg.linear.z],
                "angular": [msg.angular.x, msg.angular.y, msg.angular.z]}
    if topic == itf.STATE:
        return msg.data
    return [int(v) for v in msg.data]


class RobotCheck:
    """Re-executes one robot's recorded inputs and compares with its recorded outputs (streaming)."""

    def __init__(self, robot: int, controller, lockstep: bool = True):
        self.robot, self.ctrl, self.lockstep = robot, controller, lockstep
        self.ns = itf.robot_namespace(robot)
        self.inputs = {t: deque() for t in INPUT_TOPICS}
        self.expected = {t: deque() for t in OUTPUT_TOPICS}    # (step, time_s, value)
        self.recorded = {t: deque() for t in OUTPUT_TOPICS}    # (log_time_s, value)
        self.compared = dict.fromkeys(OUTPUT_TOPICS, 0)
        self.logged: set[str] = set()     # output topics the log holds (a real robot's may lack some)
        self.steps_run = 0
        self.first: dict | None = None
        self.divergent: set[int] = set()
        self.step_times: list[float] = []

    def topics(self) -> list[str]:
        return [f"{self.ns}/{t}" for t in INPUT_TOPICS + OUTPUT_TOPICS]

    # --- feeding -----------------------------------------------------------
    def feed(self, topic: str, log_time_ns: int, msg) -> None:
        """One message of this robot (``topic`` relative to its namespace)."""
        if topic in self.recorded:
            self.logged.add(topic)
            self.recorded[topic].append((log_time_ns * 1e-9, _recorded_value(topic, msg)))
            self._compare(topic)
        elif topic in self.inputs:
            if self.lockstep:
                self.inputs[topic].append((log_time_ns, msg))
                while all(self.inputs.values()):
                    got = {t: q.popleft() for t, q in self.inputs.items()}
                    for t in INPUT_TOPICS[:-1]:
                        self._apply(t, got[t][1])
                    self._step(*got[itf.ODOM])
            elif topic == itf.ODOM:
                self._step(log_time_ns, msg)
            else:
                self._apply(topic, msg)

    def _apply(self, topic: str, msg) -> None:
        """The setter controller_node calls for a message of ``topic``."""
        c = self.ctrl
        if topic == itf.MIC_REPULSION:
            c.set_mic(msg.data, None)
        elif topic == itf.MIC_ATTRACTION:
            c.set_mic(None, msg.data)
        elif topic == itf.BUMPER:
            data = list(msg.data)
            if len(data) >= 2:
                try:
                    c.bumper_event(int(data[0]), int(data[1]))
                except ValueError:
                    pass        # the node logs and ignores a bad bumper code
        elif topic == itf.TARGETS:
            c.set_targets((p.position.x, p.position.y) for p in msg.poses)
        elif topic == itf.CARRIED:
            c.set_carried(msg.data)
        elif topic == itf.PROCESSING:
            c.set_processing(msg.data)

    def _step(self, log_time_ns: int, odom) -> None:
        p = odom.pose.pose
        d = self.ctrl.step(p.position.x, p.position.y,
                           itf.yaw_from_quaternion(p.orientation.z, p.orientation.w))
        k, t = self.steps_run, log_time_ns * 1e-9
        self.steps_run += 1
        self.step_times.append(t)
        for topic, value in _expected_values(d).items():
            self.expected[topic].append((k, t, value))
            self._compare(topic)

    # --- comparing ---------------------------------------------------------
    def _diverge(self, step, time_s, topic, expected, recorded) -> None:
        self.divergent.add(step)
        cand = {"step": step, "time_s": round(time_s, 9) if time_s is not None else None,
                "topic": f"{self.ns}/{topic}", "expected": expected, "recorded": recorded}
        key = (step, OUTPUT_TOPICS.index(topic))
        if self.first is None or key < self._first_key:
            self.first, self._first_key = cand, key

    def _compare(self, topic: str) -> None:
        exp, rec = self.expected[topic], self.recorded[topic]
        while exp and rec:
            (k, t, want), (_, got) = exp.popleft(), rec.popleft()
            self.compared[topic] += 1
            if want != got:
                self._diverge(k, t, topic, want, got)

    def result(self) -> dict:
        """``{"steps", "match", "first_divergence", ...}`` once the log is read."""
        for topic, rec in self.recorded.items():     # recorded decisions of no recorded step
            k = self.compared[topic]
            for t, got in rec:
                self._diverge(k, t, topic, None, got)
                k += 1
        steps = min((self.compared[t] for t in self.logged), default=0)
        return {"namespace": self.ns, "steps": steps, "match": self.first is None,
                "first_divergence": self.first, "divergent_steps": len(self.divergent),
                "unverified_steps": self.steps_run - steps, "lockstep": self.lockstep}


def _flatten(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def controllers_from_params_file(params_file, robots: Iterable[int]) -> dict:
    """``repatt_run``-like metadata for ``robots`` from a ROS 2 parameter file (e.g.
    config/turtlebot2_real.yaml): the ``ros__parameters`` of its ``controller_node`` key
    (``controller_node``, ``/**/controller_node`` or ``/robot_<i>/controller_node``);
    ``section.key`` entries are core parameters, the others node parameters (seed,
    virtual_walls ...).  For logs of a real robot, which carry no metadata."""
    import yaml
    from repatt_ros.ros.controller_node import core_keys, node_defaults
    try:
        data = yaml.safe_load(Path(params_file).read_text()) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise ReplayError(f"--params-file {params_file}: {exc}") from None
    entries = []
    for r in robots:
        ns = itf.robot_namespace(r)
        section = None
        for key in (f"{ns}/controller_node", "/**/controller_node", "controller_node"):
            if isinstance(data.get(key), dict):
                section = data[key].get("ros__parameters", {})
                break
        if section is None:
            raise ReplayError(f"--params-file {params_file}: no controller_node section")
        section = _flatten(section)       # nested keys are ROS's dotted names (robot: speed:)
        core = {k: v for k, v in section.items() if k in core_keys()}
        node = {**node_defaults(), **{k: v for k, v in section.items() if k not in core_keys()}}
        entries.append({"namespace": ns, **node, "robot_id": r, "params": core})
    return {"controllers": entries}


def check(path, robots: Iterable[int] | None = None, overrides=(), seed: int | None = None,
          lockstep: bool | None = None, params_file=None) -> dict:
    """Re-execute and compare every robot in ``robots`` (default: all robots of the log).

    ``params_file``: take the controllers' parameters from this ROS 2 parameter file
    instead of the log's metadata (:func:`controllers_from_params_file`).

    Returns ``{"robots": {"<i>": {steps, match, first_divergence, ...}}, "match": bool,
    "truncated": bool}``; ``first_divergence`` is None or ``{step, time_s, topic, expected,
    recorded}`` (``expected`` None: a recorded decision of a step whose inputs are not in the log).
    """
    path = open_log(path)
    present = robots_in(channels(path))
    if not present:
        raise ReplayError(f"{path}: no robot in the log (no /robot_<i>/odom topic)")
    wanted = present if robots is None else [int(r) for r in robots]
    for r in wanted:
        if r not in present:
            raise ReplayError(f"{path}: no robot {r} in the log (robots: "
                              f"{', '.join(map(str, present))})")
    meta = (controllers_from_params_file(params_file, wanted) if params_file
            else run_metadata(path))
    checks = {}
    for r in wanted:
        ctrl, ls = controller_for(meta, r, overrides, seed, lockstep)
        checks[r] = RobotCheck(r, ctrl, ls)
    route = {}
    for r, c in checks.items():
        for t in INPUT_TOPICS + OUTPUT_TOPICS:
            route[f"{c.ns}/{t}"] = (c, t)
    for topic, t, msg in messages(path, topics=list(route)):
        c, rel = route[topic]
        c.feed(rel, t, msg)
    results = {str(r): c.result() for r, c in checks.items()}
    return {"robots": results, "match": all(v["match"] for v in results.values()),
            "truncated": _summary(path) is None}


# ---------------------------------------------------------------------------- render
@dataclass
class Frame:
    """The run at one frame time: what the log says had happened up to ``time_s``."""

    time_s: float
    robots: list = field(default_factory=list)      # (x, y, state) per robot seen so far
    targets: np.ndarray | None = None               # N x 2 ground targets (markers), or None
    delivered: int | None = None
    total: int | None = None


@dataclass
class Geometry:
    half_x: float
    half_y: float
    nest_radius: float = 0.0
    nest: tuple = (0.0, 0.0)
    radius: float = 0.177
    total: int | None = None


def geometry(path, meta: dict | None = None) -> Geometry:
    """Arena, nest and robot size from the run metadata (world_size, world.nest_radius,
    robot.radius, targets), falling back to defaults of config/params.yaml; a
    ``/world/markers`` arena / nest marker, when present, is preferred by :func:`frames`."""
    from repatt_ros.core.params import load_params
    meta = run_metadata(path) if meta is None else meta
    p = load_params()
    size = p.world.size
    nest_r, radius = p.world.nest_radius, p.robot.radius
    nest, total = (0.0, 0.0), None
    if meta:
        world = meta.get("world") or {}
        size = float(world.get("world_size", size))
        if world.get("targets") is not None:
            total = int(world["targets"])
        ctrl = meta.get("controllers") or []
        if ctrl and isinstance(ctrl[0], dict):
            cp = ctrl[0].get("params") or {}
            nest_r = float(cp.get("world.nest_radius", nest_r))
            radius = float(cp.get("robot.radius", radius))
            nest = (float(ctrl[0].get("nest_x", 0.0)), float(ctrl[0].get("nest_y", 0.0)))
    return Geometry(size / 2.0, size / 2.0, nest_r, nest, radius, total)


def time_range(path) -> tuple[int, int] | None:
    """(first, last) log time in ns of the messages (None: no message)."""
    summ = _summary(path)
    if summ is not None and summ.statistics is not None and summ.statistics.message_count:
        return summ.statistics.message_start_time, summ.statistics.message_end_time
    t0 = t1 = None
    for _, t, _ in messages(path, decode=False):
        t0 = t if t0 is None else min(t0, t)
        t1 = t if t1 is None else max(t1, t)
    return None if t0 is None else (t0, t1)


def frame_times(path, every: float) -> list[int]:
    """Frame times (ns): the first message's log time, then every ``every`` s up to the last."""
    if not every > 0 or math.isinf(every):
        raise ReplayError(f"--every: {every!r} is not allowed; expected seconds > 0")
    span = time_range(path)
    if span is None:
        return []
    t0, t1 = span
    step = every * 1e9
    n = int(math.floor((t1 - t0) / step + 1e-9)) + 1
    return [t0 + int(round(k * step)) for k in range(n)]


def _apply_markers(markers: dict, msg) -> None:
    """Keep the latest marker per (ns, id): ADD/MODIFY=0, DELETE=2, DELETEALL=3."""
    for m in msg.markers:
        if m.action == 3:
            for key in [k for k in markers if not m.ns or k[0] == m.ns]:
                del markers[key]
        elif m.action == 2:
            markers.pop((m.ns, m.id), None)
        else:
            markers[(m.ns, m.id)] = m


def frames(path, every: float = 1.0, geo: Geometry | None = None) -> Iterator[Frame]:
    """The run at each of :func:`frame_times`: robots from ``odom``, colours from ``state``,
    delivered from ``/world/delivered``, ground targets from the latest ``/world/markers``
    "targets" marker (none drawn when the log has no markers); ``geo`` (a
    :class:`Geometry`, default :func:`geometry` of the log) is updated from the "arena" /
    "nest" markers when present."""
    path = open_log(path)
    times = frame_times(path, every)
    geo = geometry(path) if geo is None else geo
    info = channels(path)
    robots = robots_in(info)
    wanted = [f"{itf.robot_namespace(i)}/{t}" for i in robots for t in (itf.ODOM, itf.STATE)]
    wanted += [t for t in (DELIVERED_TOPIC, MARKERS_TOPIC) if t in info]
    pose: dict[int, tuple[float, float]] = {}
    state: dict[int, str] = {}
    delivered = None
    markers: dict = {}
    index = {f"{itf.robot_namespace(i)}/": i for i in robots}

    def snapshot(t_ns):
        targets = None
        m = markers.get(("targets", 0))
        if m is not None:
            targets = np.array([(p.x, p.y) for p in m.points], dtype=float).reshape(-1, 2)
        _geometry_from_markers(geo, markers)
        return Frame(t_ns * 1e-9, [(pose[i][0], pose[i][1], state.get(i, ""))
                                   for i in sorted(pose)], targets, delivered, geo.total)

    k = 0
    if not times:
        return
    for topic, t, msg in messages(path, topics=wanted):
        while k < len(times) and times[k] < t:
            yield snapshot(times[k])
            k += 1
        if topic == DELIVERED_TOPIC:
            delivered = int(msg.data)
        elif topic == MARKERS_TOPIC:
            _apply_markers(markers, msg)
        else:
            ns, _, rel = topic.rpartition("/")
            i = index.get(ns + "/")
            if i is None:
                continue
            if rel == itf.ODOM:
                pose[i] = (msg.pose.pose.position.x, msg.pose.pose.position.y)
            else:
                state[i] = msg.data
    while k < len(times):
        yield snapshot(times[k])
        k += 1


def _geometry_from_markers(geo: Geometry, markers: dict) -> None:
    arena = next((m for (ns, _), m in markers.items() if ns == "arena" and len(m.points)), None)
    if arena is not None:
        xs = [p.x + arena.pose.position.x for p in arena.points]
        ys = [p.y + arena.pose.position.y for p in arena.points]
        geo.half_x = max(abs(min(xs)), abs(max(xs)))
        geo.half_y = max(abs(min(ys)), abs(max(ys)))
    nest = next((m for (ns, _), m in markers.items() if ns == "nest"), None)
    if nest is not None and nest.scale.x > 0:
        geo.nest_radius = 0.5 * nest.scale.x
        geo.nest = (nest.pose.position.x, nest.pose.position.y)


def output_kind(out) -> str:
    """``mp4``, ``gif`` or ``dir`` (PNG per frame) from the --out name."""
    suffix = Path(out).suffix.lower()
    if suffix in (".mp4", ".gif"):
        return suffix[1:]
    if suffix and not Path(out).is_dir():
        raise ReplayError(f"--out {out}: expected NAME.mp4, NAME.gif or a folder (PNG per frame)")
    return "dir"


def render(path, out, fps: float = 10.0, every: float = 1.0, dpi: int = 110,
           progress: bool = True) -> dict:
    """Draw the run frame by frame into ``out`` (a .mp4, a .gif or a folder of PNGs).

    Returns ``{"out", "kind", "frames", "files"}`` (files: the PNGs of a folder).
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from tqdm import tqdm

    path = open_log(path)
    if not fps > 0 or math.isinf(fps):
        raise ReplayError(f"--fps: {fps!r} is not allowed; expected frames per second > 0")
    kind = output_kind(out)
    out = Path(out)
    times = frame_times(path, every)
    geo = geometry(path)
    fig, ax = plt.subplots(figsize=(6, 6), dpi=dpi)
    files, images, writer, size = [], [], None, None
    if kind == "dir":
        out.mkdir(parents=True, exist_ok=True)
    else:
        out.parent.mkdir(parents=True, exist_ok=True)
    digits = max(4, len(str(len(times))))
    bar = tqdm(total=len(times), desc="render", unit="frame", disable=not progress)
    n = 0
    try:
        for frame in frames(path, every, geo):
            ax.clear()
            total = f"/{frame.total}" if frame.total is not None else ""
            done = f", delivered {frame.delivered}{total}" if frame.delivered is not None else ""
            draw_arena(ax, geo.half_x, geo.half_y, geo.nest_radius, geo.nest, frame.targets,
                       frame.robots, geo.radius, title=f"t = {frame.time_s:.1f} s{done}")
            if n == 0:
                fig.tight_layout()
            if kind == "dir":
                name = out / f"frame_{n:0{digits}d}.png"
                fig.savefig(name)
                files.append(str(name))
            else:
                fig.canvas.draw()
                rgb = np.ascontiguousarray(np.asarray(fig.canvas.buffer_rgba())[..., :3])
                h, w = rgb.shape[:2]
                rgb = rgb[: h - h % 2, : w - w % 2]          # yuv420p wants even sizes
                if kind == "gif":
                    from PIL import Image
                    images.append(Image.fromarray(rgb))
                else:
                    if writer is None:
                        import imageio_ffmpeg
                        size = (rgb.shape[1], rgb.shape[0])
                        writer = imageio_ffmpeg.write_frames(str(out), size, fps=fps,
                                                             macro_block_size=1,
                                                             ffmpeg_log_level="error")
                        writer.send(None)
                    writer.send(rgb.tobytes())
            n += 1
            bar.update(1)
    finally:
        bar.close()
        plt.close(fig)
        if writer is not None:
            writer.close()
    if kind == "gif" and images:
        images[0].save(out, save_all=True, append_images=images[1:],
                       duration=max(1, int(round(1000.0 / fps))), loop=0)
    return {"out": str(out), "kind": kind, "frames": n, "files": files}


# ---------------------------------------------------------------------------- play
def message_class(datatype: str):
    """The rclpy message class of ``pkg/msg/Name`` (or ``pkg/Name``), imported with importlib."""
    parts = datatype.split("/")
    if len(parts) == 3 and parts[1] == "msg":
        pkg, name = parts[0], parts[2]
    elif len(parts) == 2:
        pkg, name = parts
    else:
        raise ReplayError(f"schema {datatype!r}: expected pkg/msg/Name")
    try:
        return getattr(importlib.import_module(f"{pkg}.msg"), name)
    except (ImportError, AttributeError):
        raise ReplayError(f"message type {datatype} is not installed (no {pkg}.msg.{name})") from None


def qos_profile(qos_yaml: str = "", depth: int = 1000):
    """Reliable keep-last ``depth`` QoS, transient-local when the recording offered it."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    durability = DurabilityPolicy.VOLATILE
    m = re.search(r"durability:\s*(\d+)", qos_yaml or "")
    if m and int(m.group(1)) == 1:
        durability = DurabilityPolicy.TRANSIENT_LOCAL
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=max(1, int(depth)),
                      reliability=ReliabilityPolicy.RELIABLE, durability=durability)


def paced(items: Iterable[tuple[str, int, bytes]], rate: float,
          now: Callable[[], float] = time.monotonic,
          sleep: Callable[[float], None] = time.sleep) -> Iterator[tuple[str, int, bytes]]:
    """``items`` (topic, log_time_ns, data) released at wall time start + (t - t_first) / rate;
    ``rate`` 0: as fast as possible."""
    if rate < 0 or math.isnan(rate) or math.isinf(rate):
        raise ReplayError(f"--rate: {rate!r} is not allowed; expected a number >= 0 (0: as fast "
                          "as possible)")
    start = first = None
    for item in items:
        t = item[1]
        if rate > 0:
            if first is None:
                start, first = now(), t
            delay = start + (t - first) * 1e-9 / rate - now()
            if delay > 0:
                sleep(delay)
        yield item


def play(path, rate: float = 1.0, topics: Iterable[str] | None = None, clock: bool = True,
         wait_for_subscribers: float = 1.0, depth: int = 1000, domain_id: int | None = None,
         ack_timeout: float = 5.0) -> dict:
    """Republish the log onto ROS topics (raw CDR through publishers of the recorded types).

    ``topics``: only these (default all); ``/clock`` is republished from the log when
    played, else (``clock``) generated from the log time, one message per new log
    time.  Before the first message it waits up to ``wait_for_subscribers`` s for every
    publisher to have a subscriber, and at the end up to ``ack_timeout`` s for the
    reliable deliveries.  DDS stays on loopback unless ``ROS_AUTOMATIC_DISCOVERY_RANGE``
    is set.  Returns ``{"messages", "clock", "topics", "duration_s"}``.
    """
    path = open_log(path)
    info = channels(path)
    if topics:
        topics = list(dict.fromkeys(topics))
        unknown = [t for t in topics if t not in info]
        if unknown:
            raise ReplayError(f"{path}: no topic {', '.join(unknown)} in the log")
    else:
        topics = sorted(info)
    types = {t: message_class(info[t].datatype) for t in topics}
    if rate < 0 or math.isnan(rate) or math.isinf(rate):
        raise ReplayError(f"--rate: {rate!r} is not allowed; expected a number >= 0 (0: as fast "
                          "as possible)")
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if domain_id is not None:
        os.environ["ROS_DOMAIN_ID"] = str(int(domain_id))
    import rclpy
    from builtin_interfaces.msg import Time
    from rosgraph_msgs.msg import Clock

    context = rclpy.Context()
    rclpy.init(context=context)
    node = None
    sent = clocks = 0
    t_wall = time.monotonic()
    try:
        node = rclpy.create_node("repatt_replay", context=context)
        pubs = {t: node.create_publisher(types[t], t, qos_profile(info[t].qos_yaml, depth))
                for t in topics}
        clock_pub = None
        if clock and CLOCK_TOPIC not in pubs:
            clock_pub = node.create_publisher(Clock, CLOCK_TOPIC, qos_profile("", depth))
        deadline = time.monotonic() + max(0.0, wait_for_subscribers)
        while time.monotonic() < deadline and \
                any(p.get_subscription_count() < 1 for p in pubs.values()):
            time.sleep(0.02)
        last_t = None
        for topic, t, data in paced(messages(path, topics=topics, decode=False), rate):
            if clock_pub is not None and t != last_t:
                clock_pub.publish(Clock(clock=Time(sec=t // 1_000_000_000,
                                                   nanosec=t % 1_000_000_000)))
                clocks += 1
            last_t = t
            pubs[topic].publish(bytes(data))
            sent += 1
        from rclpy.duration import Duration
        for p in list(pubs.values()) + ([clock_pub] if clock_pub is not None else []):
            if p.get_subscription_count() > 0:
                p.wait_for_all_acked(Duration(seconds=ack_timeout))
    finally:
        if node is not None:
            node.destroy_node()
        context.try_shutdown()
    return {"messages": sent, "clock": clocks, "topics": len(topics),
            "duration_s": time.monotonic() - t_wall}
