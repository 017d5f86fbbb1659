"""``repatt-replay check``: re-execute a robot's recorded inputs and compare its decisions.

:func:`check` re-executes one robot's recorded sensor streams through the controller
core (:class:`repatt_ros.core.robot_controller.RobotController`, the code
``controller_node`` runs), decoding every message with the functions of
:mod:`repatt_ros.ros.wire.protocol` the node decodes with, and compares its decisions with the
recorded ``cmd_vel`` / ``speaker`` / ``state`` / ``requests``, message by message.

Pairing: a lockstep controller steps once it has one message on each of the seven
per-step inputs (:data:`repatt_ros.ros.wire.topics.INPUTS`), so step k uses the k-th message
of each input topic (in the order the world publishes them: mic/repulsion,
mic/attraction, bumper, targets, carried, processing, then odom) and its decisions are
the k-th recorded message of each output topic; the recorded values are fed as they are
on the wire (float32 intensities as float32), so a lockstep log matches exactly.  A
free-running controller (``lockstep`` false) steps on each ``odom`` with the latest
inputs in log-time order.  The sim time of a step is the log time of its ``odom`` message.
"""
from __future__ import annotations

from collections import deque
from pathlib import Path
import struct
from typing import Iterable

import yaml

from repatt_ros.core.params import apply_overrides, load_params, ParamError
from repatt_ros.core.robot_controller import RobotController
from repatt_ros.core.virtual_walls import PARAMETERS, walls_from_settings
from repatt_ros.ros.wire import cdr, protocol, topics
from repatt_ros.tools.mcap.reading import damage_warnings
from repatt_ros.tools.replay.log import channels, open_log, open_reader, ReplayError, robots_in, run_metadata


def controller_for(meta: dict | None, robot: int, overrides=(), seed: int | None = None,
                   lockstep: bool | None = None):
    """(RobotController, lockstep) of robot ``robot`` as the run had it.

    Parameters from the log's ``repatt_run`` metadata (``meta``, as :func:`run_metadata`
    gives it), then ``overrides`` (``key=value`` strings or a mapping); ``seed`` and
    ``lockstep`` replace the recorded ones.  Without metadata for the robot the
    defaults of config/params.yaml are used, but only when the caller gives overrides
    or a seed; otherwise :class:`ReplayError`.
    """
    entry = None
    if meta and isinstance(meta.get("controllers"), list):
        ns = topics.robot_namespace(robot)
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
        try:
            params = apply_overrides(params, entry["params"])
        except ParamError as exc:
            used = [p.get("path") for p in meta.get("plugins") or [] if isinstance(p, dict)]
            if not used:
                raise
            raise ParamError(f"{exc} (the run used plugin {', '.join(map(str, used))}: give it with "
                             "--plugin PATH)") from None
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
    """Return the controller's virtual walls, or None.

    Walls when its metadata entry holds the controller_node ``virtual_walls*`` parameters
    (:mod:`repatt_ros.core.virtual_walls`).
    """
    if not all(k in entry for k in PARAMETERS):
        return None
    try:
        return walls_from_settings({k: entry[k] for k in PARAMETERS}, radius)
    except ValueError as exc:
        raise ReplayError(f"recorded controller parameters: {exc}") from None


class RobotCheck:
    """Re-executes one robot's recorded inputs and compares with its recorded outputs (streaming)."""

    def __init__(self, robot: int, controller, lockstep: bool = True):
        self.robot, self.ctrl, self.lockstep = robot, controller, lockstep
        self.ns = topics.robot_namespace(robot)
        self.inputs = {t: deque() for t in topics.INPUTS}
        self.expected = {t: deque() for t in topics.OUTPUTS}    # (step, time_s, value)
        self.recorded = {t: deque() for t in topics.OUTPUTS}    # (log_time_s, value)
        self.compared = dict.fromkeys(topics.OUTPUTS, 0)
        self.logged: set[str] = set()     # output topics the log holds (a real robot's may lack some)
        self.steps_run = 0
        self.first: dict | None = None
        self.divergent: set[int] = set()
        self.step_times: list[float] = []
        self.unrecorded_steps = 0    # the controller's steps before the log's first input (diagnostics)
        self._diagnosed = False

    def topics(self) -> list[str]:
        return [topics.robot_topic(self.robot, t) for t in topics.INPUTS + topics.OUTPUTS]

    # --- feeding -----------------------------------------------------------
    def feed(self, topic: str, log_time_ns: int, msg, raw: bool = False) -> None:
        """One message of this robot (``topic`` relative to its namespace).

        ``msg``: the decoded message object, or with ``raw`` its CDR bytes, read as the
        lockstep nodes read them (:func:`repatt_ros.ros.wire.protocol.feed` with ``raw``,
        :func:`repatt_ros.ros.wire.protocol.decode_valid_pose_raw`: bytes that are not the
        type's drop the value, as the node drops them).  A recorded output's raw bytes that do
        not read raise :class:`repatt_ros.ros.wire.cdr.CdrError` or :class:`struct.error`
        (feed the decoded message then).
        """
        if topic in self.recorded:
            value = _raw_output_value(topic, msg) if raw else protocol.output_value(topic, msg)
            self.logged.add(topic)
            self.recorded[topic].append((log_time_ns * 1e-9, value))
            self._compare(topic)
        elif topic in self.inputs:
            if self.lockstep:
                self.inputs[topic].append((log_time_ns, msg, raw))
                while all(self.inputs.values()):
                    got = {t: q.popleft() for t, q in self.inputs.items()}
                    for t in topics.INPUTS[:-1]:
                        self._apply(t, got[t][1], got[t][2])
                    self._step(*got[topics.ODOM])
            elif topic == topics.ODOM:
                self._step(log_time_ns, msg, raw)
            else:
                self._apply(topic, msg, raw)

    def diagnostics(self, msg) -> None:
        """Read the controller's step count from a ``/diagnostics`` message (DiagnosticArray).

        The first status of this robot's ``controller_node`` tells how many steps the
        controller had made by then; more than the log's odometry messages so far (beyond
        one in flight) means it stepped on inputs the log does not hold: the recorder joined
        late, and the steps before its first message cannot be re-run.
        """
        if self._diagnosed:
            return
        for status in getattr(msg, "status", ()):
            if status.name != f"{self.ns}/controller_node":
                continue
            steps = next((kv.value for kv in status.values if kv.key == "steps"), None)
            if steps is None or not str(steps).isdigit():
                continue
            self._diagnosed = True
            missing = int(steps) - self.steps_run
            self.unrecorded_steps = missing if missing > 1 else 0
            return

    def _apply(self, topic: str, msg, raw: bool = False) -> None:
        """Hand a message of input ``topic`` to the controller as controller_node does.

        :func:`repatt_ros.ros.wire.protocol.feed`; a bad bumper code (or bytes that are not the
        type's) is ignored, the node logs it.
        """
        try:
            protocol.feed(self.ctrl, topic, msg, raw=raw)
        except (ValueError, struct.error):
            pass

    def _step(self, log_time_ns: int, odom, raw: bool = False) -> None:
        if raw:
            try:
                pose = protocol.decode_valid_pose_raw(odom)[1]
            except (cdr.CdrError, struct.error):       # not an Odometry's bytes: as the node, no pose
                pose = None
        else:
            pose = protocol.decode_valid_pose(odom)    # a non-finite pose, as the node: dropped; in
        if pose is None:                      # lockstep the step goes on with the last valid one
            if not self.lockstep:
                return
            pose = getattr(self, "_pose", None) or (0.0, 0.0, 0.0)
        self._pose = pose
        d = self.ctrl.step(*pose)
        k, t = self.steps_run, log_time_ns * 1e-9
        self.steps_run += 1
        self.step_times.append(t)
        for topic, value in protocol.decision_values(d).items():
            self.expected[topic].append((k, t, value))
            self._compare(topic)

    # --- comparing ---------------------------------------------------------
    def _diverge(self, step, time_s, topic, expected, recorded) -> None:
        self.divergent.add(step)
        cand = {"step": step, "time_s": round(time_s, 9) if time_s is not None else None,
                "topic": topics.robot_topic(self.robot, topic), "expected": expected,
                "recorded": recorded}
        key = (step, topics.OUTPUTS.index(topic))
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
        """Return ``{"steps", "match", "first_divergence", ...}`` once the log is read."""
        for topic, rec in self.recorded.items():     # recorded decisions of no recorded step
            k = self.compared[topic]
            for t, got in rec:
                self._diverge(k, t, topic, None, got)
                k += 1
        steps = min((self.compared[t] for t in self.logged), default=0)
        return {"namespace": self.ns, "steps": steps, "match": self.first is None,
                "first_divergence": self.first, "divergent_steps": len(self.divergent),
                "unverified_steps": self.steps_run - steps, "lockstep": self.lockstep,
                "unrecorded_steps": self.unrecorded_steps}


def _raw_output_value(topic: str, raw: bytes):
    """Return :func:`repatt_ros.ros.wire.protocol.output_value` of an output message's CDR bytes.

    Raises :class:`repatt_ros.ros.wire.cdr.CdrError` or :class:`struct.error` (and
    UnicodeDecodeError for a state) for bytes that are not the type's.
    """
    if topic == topics.CMD_VEL:
        lx, ly, lz, ax, ay, az = cdr.read_twist(raw)
        return {"linear": [lx, ly, lz], "angular": [ax, ay, az]}
    if topic == topics.STATE:
        return cdr.read_string(raw)
    return list(cdr.read_uint8_array(raw))


def _flatten(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def controllers_from_params_file(params_file, robots: Iterable[int]) -> dict:
    """Return ``repatt_run``-like metadata for ``robots`` from a ROS 2 parameter file.

    E.g. config/turtlebot2_real.yaml: the ``ros__parameters`` of its ``controller_node`` key
    (``controller_node``, ``/**/controller_node`` or ``/robot_<i>/controller_node``);
    ``section.key`` entries are core parameters, the others node parameters (seed,
    virtual_walls ...).  For logs of a real robot, which carry no metadata.
    """
    from repatt_ros.ros.node_params import CONTROLLER_KEYS, node_defaults  # lazy: rclpy (--params-file only)
    try:
        data = yaml.safe_load(Path(params_file).read_text()) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise ReplayError(f"--params-file {params_file}: {exc}") from None
    entries = []
    for r in robots:
        ns = topics.robot_namespace(r)
        section = None
        for key in (f"{ns}/controller_node", "/**/controller_node", "controller_node"):
            if isinstance(data.get(key), dict):
                section = data[key].get("ros__parameters", {})
                break
        if section is None:
            raise ReplayError(f"--params-file {params_file}: no controller_node section")
        section = _flatten(section)       # nested keys are ROS's dotted names (robot: speed:)
        core = {k: v for k, v in section.items() if k in CONTROLLER_KEYS}
        node = {**node_defaults("controller_node"),
                **{k: v for k, v in section.items() if k not in CONTROLLER_KEYS}}
        entries.append({"namespace": ns, **node, "robot_id": r, "params": core})
    return {"controllers": entries}


def check(path, robots: Iterable[int] | None = None, overrides=(), seed: int | None = None,
          lockstep: bool | None = None, params_file=None, verify: bool = False) -> dict:
    """Re-execute and compare every robot in ``robots`` (default: all robots of the log).

    ``params_file``: take the controllers' parameters from this ROS 2 parameter file
    instead of the log's metadata (:func:`controllers_from_params_file`).  ``verify``: every
    chunk of the log checked whole too (else those read, and all of them once one is
    damaged).

    Only the checked robots' input and output topics are read.  Returns ``{"robots": {"<i>":
    {steps, match, first_divergence, unrecorded_steps, ...}}, "match": bool, "truncated": bool, "damaged":
    [{start_s, end_s, offset, reason}], "checked_until_s": None or s}``; ``first_divergence``
    is None or ``{step, time_s, topic, expected, recorded}`` (``expected`` None: a recorded
    decision of a step whose inputs are not in the log).  ``unrecorded_steps``: for a
    free-running controller, the steps it made before the log's first input, from its
    ``/diagnostics`` step count (0 when the log holds them all): the recorder joined late
    and no check from the start can match.  ``verified``: every chunk was checked whole.  A
    damaged chunk (CRC, decompression) ends the check at its start (``checked_until_s``):
    what follows a gap cannot be paired with what precedes it, so it is never compared as data.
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
        for t in topics.INPUTS + topics.OUTPUTS:
            route[topics.robot_topic(r, t)] = (c, t)
    free = [c for c in checks.values() if not c.lockstep]
    with open_reader(path) as log:
        log.whole_reads = verify
        wanted_topics = list(route) + ([topics.DIAGNOSTICS_TOPIC] if free else [])
        for topic, t, data in log.messages(wanted_topics, decode=False, until_damage=True):
            if topic == topics.DIAGNOSTICS_TOPIC:
                msg = log.decoded(topic, t, data)
                for c in free if msg is not None else ():
                    c.diagnostics(msg)
                continue
            c, rel = route[topic]
            try:
                c.feed(rel, t, data, raw=True)                 # as the lockstep nodes read them
            except (cdr.CdrError, struct.error, UnicodeDecodeError):
                msg = log.decoded(topic, t, data)             # an output the fast readers do not take
                if msg is not None:
                    c.feed(rel, t, msg)
        cut = log.damage_cut()
        damage_warnings(log, stacklevel=2, verify=verify)
        damaged = [log.damaged[k] for k in sorted(log.damaged)]
        repaired = [log.repaired[k].as_dict() for k in sorted(log.repaired)]
        truncated = not log.indexed
        verified = log.verified or truncated
    results = {str(r): c.result() for r, c in checks.items()}
    return {"robots": results, "match": all(v["match"] for v in results.values()),
            "truncated": truncated, "damaged": [d.as_dict() for d in damaged],
            "repaired": repaired, "verified": verified,
            "checked_until_s": None if cut is None else round(cut * 1e-9, 9)}
