"""Node parameters through the schema: one table per node, one declaration, one check.

Every ROS parameter of the four nodes has one entry in :data:`TABLES` (a
:class:`repatt_ros.core.params.Spec`, and whether the node can apply a change while it
runs), one default in ``config/`` and one description: the comment after its key there.
The node's own parameters take their defaults from ``config/<node>.yaml``
(``<node>: ros__parameters:``); the parameters that set a key of the Rep-Att schema
(the controller's ``section.key`` ones, the world node's ``robots`` = ``world.robots``
...: :data:`WORLD_FLAGS`, named as repatt-swarm's flags) take their ``Spec`` and their
comment from ``config/params.yaml``.

A node with schema keys runs on one :class:`repatt_ros.core.params.Params` (``params``):
the run's, handed over whole by the process that builds the node (checked there), else
config/params.yaml then the node's ``params_file`` (that layout: how a run's Params reach
another process); its schema keys are declared with those values, and only one given as
a node parameter (``-p signal.queue:=40``, a ROS parameter file) is checked and goes over.

A node built on :class:`SchemaNode` calls :meth:`SchemaNode.declare_schema` once; each
parameter is then declared with a ``rcl_interfaces/ParameterDescriptor``:

* ``description``: the key's comment in config/, with the ``Spec.unit`` in brackets
  unless the comment names it already;
* ``additional_constraints``: ``Spec.describe()`` (e.g. ``float in (0, 10] m/s``) and
  the entry's note (``0: no limit``);
* ``floating_point_range`` / ``integer_range``: the Spec's ``lo`` .. ``hi`` when one of
  them is finite (an infinite end stays ``inf`` for a float, the int64 limit for an
  int).  ROS ranges are closed: an open end of a float range is shown as its bound,
  an open end of an int range as the next integer; the bound itself is refused by the
  Spec, which checks every value exactly, before ROS applies the range;
* ``read_only``: the node reads the value once at start-up (robot_id, lockstep, the
  world's shape, the microphone's source, the bridge's topics ...).

Every value given to the node, at start-up (``--ros-args -p`` overrides) and every later
change (``ros2 param set``, the ``set_parameters`` services, ``Node.set_parameters``),
goes through ``Spec.check`` once; a refusal names the parameter (``signal.queue: 0 is out
of range; expected int in [1, 100000] readings``), a change of a read-only one says
``<name>: fixed at start-up (restart the node)``, and the value is left unchanged.
Rules that tie several parameters (virtual walls larger than the robot, both
microphone bands or neither, an input topic that is not its own output) are the node's
``derive`` hook, run after the per-key checks; at start-up a refusal raises
:class:`ParamError` (``main`` prints that one line and exits 2), as does a parameter the
node no longer has (:data:`RETIRED`).
"""
from __future__ import annotations

from dataclasses import dataclass
import functools
import math
from pathlib import Path
import re
from typing import Any, Callable, Iterable, Mapping

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.node import Node
import yaml

from repatt_ros.core.mic_analysis import BAND_NAMES
from repatt_ros.core.params import (config_dir, load_params, ParamError, Params, resolve_key, SCHEMA,
                                    Spec)
#: the Rep-Att keys a controller_node declares under their own names (config/params.yaml)
from repatt_ros.core.run_params import CONTROLLER_KEYS, FLAG_KEYS


@dataclass(frozen=True)
class NodeParam:
    """One ROS parameter of a node.

    ``spec``: its schema entry (None: the entry of ``key``); ``key``: the schema key
    (``section.name``) it sets, whose default and comment are config/params.yaml's
    ("": a node parameter of config/<node>.yaml); ``read_only``: fixed at start-up;
    ``note``: added to its constraints and refusals (e.g. ``0: no limit``); ``alt``: a
    second accepted form (the microphone's device: a name or an index).
    """

    spec: Spec | None = None
    key: str = ""
    read_only: bool = False
    note: str = ""
    alt: Spec | None = None

    def schema(self) -> Spec:
        if self.spec is not None:
            return self.spec
        sec, name = resolve_key(self.key)
        return SCHEMA[sec][name]

    def describe(self) -> str:
        text = self.schema().describe()
        if self.alt is not None:
            text += f" or {self.alt.describe()}"
        return text + (f" ({self.note})" if self.note else "")


@dataclass(frozen=True)
class NodeTable:
    """The parameters of one node.

    ``dynamic_typing``: a value may change its ROS type (an int for a float, as ``-p sample_rate:=44100``
    writes it); ``prefix`` starts every refusal (the world node's ``parameter robots: ...``).
    """

    params: Mapping[str, NodeParam]
    dynamic_typing: bool = False
    prefix: str = ""


_TEXT = {"pattern": r"(?s).*", "pattern_text": "a string"}
_TOPIC = {"pattern": r"(?s).+", "pattern_text": "a topic name"}
_FOREVER = {"hi": math.inf, "hi_open": True}         # finite: a number, not .inf
#: a frame prefix: "" (the driver's frames) or names ending in "/" (``robot_3/``)
_FRAME_PREFIX = Spec(str, pattern=r"([A-Za-z_][A-Za-z0-9_]*/)*",
                     pattern_text='"" or a frame prefix ending in "/", e.g. robot_3/')

#: the world_node parameters that set a Rep-Att key, named as repatt-swarm's flag of that key
#: (:data:`repatt_ros.core.run_params.FLAG_KEYS`: ``robots`` sets world.robots ...)
WORLD_FLAGS = ("robots", "targets", "world_size", "distribution", "variant", "comm", "queue", "seed")
#: node -> parameters it no longer has -> what to use instead (a value given for one is refused)
RETIRED = {"world_node": {
    "config_file": "params_file (the same partial params file)",
    "overrides": "a params_file (config/params.yaml layout) or -p of a parameter"}}
#: band parameters of the microphone: (centre, width), Hz, per band of mic_analysis.BAND_NAMES
MIC_BANDS = {name: (f"{name}_hz", f"{name}_width_hz") for name in BAND_NAMES}
#: parameters rclpy declares itself, accepted by :func:`check_values`
BUILTIN = {"use_sim_time": NodeParam(Spec(bool))}

_HZ = NodeParam(Spec(float, "Hz", lo=0.0, **_FOREVER))

TABLES: dict[str, NodeTable] = {
    "controller_node": NodeTable({
        "robot_id": NodeParam(Spec(int, "", lo=0), read_only=True),
        "seed": NodeParam(Spec(int, "", lo=0), read_only=True),
        "watchdog_timeout": NodeParam(Spec(float, "s", lo=0.0, lo_open=True)),
        "nest_x": NodeParam(Spec(float, "m"), read_only=True),
        "nest_y": NodeParam(Spec(float, "m"), read_only=True),
        "lockstep": NodeParam(Spec(bool), read_only=True),
        "wait_for_subscribers": NodeParam(Spec(int, "subscribers", lo=0), read_only=True,
                                          note="0: subscribe at once"),
        "frame_prefix": NodeParam(_FRAME_PREFIX, read_only=True),
        "params_file": NodeParam(Spec(str, **_TEXT), read_only=True),
        "virtual_walls": NodeParam(Spec(bool)),
        "virtual_walls_center_x": NodeParam(Spec(float, "m")),
        "virtual_walls_center_y": NodeParam(Spec(float, "m")),
        "virtual_walls_size_x": NodeParam(Spec(float, "m", lo=0.0, lo_open=True),
                                          note="must be > 2 * robot.radius"),
        "virtual_walls_size_y": NodeParam(Spec(float, "m", lo=0.0, lo_open=True),
                                          note="must be > 2 * robot.radius"),
        **{key: NodeParam(key=key) for key in CONTROLLER_KEYS},
    }),
    "world_node": NodeTable({
        "lockstep": NodeParam(Spec(bool), read_only=True),
        "step_timeout": NodeParam(Spec(float, "s", lo=0.0, lo_open=True, **_FOREVER), read_only=True),
        "fail_on_timeout": NodeParam(Spec(bool), read_only=True),
        "connect_timeout": NodeParam(Spec(float, "s", lo=0.0, lo_open=True, **_FOREVER),
                                     read_only=True),
        "realtime": NodeParam(Spec(bool), read_only=True),
        "cmd_vel_timeout": NodeParam(Spec(float, "s", lo=0.0, **_FOREVER), read_only=True,
                                     note="0: off"),
        "max_steps": NodeParam(Spec(int, "steps", lo=0), read_only=True, note="0: no limit"),
        "wait_for_subscribers": NodeParam(Spec(int, "subscribers", lo=0), read_only=True,
                                          note="0: one (two with a recorder of repatt-swarm)"),
        "markers_period": NodeParam(Spec(float, "s", lo=0.0, **_FOREVER), read_only=True,
                                    note="0: no markers"),
        "params_file": NodeParam(Spec(str, **_TEXT), read_only=True),
        **{name: NodeParam(key=FLAG_KEYS[name], read_only=True) for name in WORLD_FLAGS},
    }, dynamic_typing=True, prefix="parameter "),
    "mic_driver_node": NodeTable({
        "source": NodeParam(Spec(str, choices=("device", "file")), read_only=True),
        "file": NodeParam(Spec(str, **_TEXT), read_only=True),
        "loop": NodeParam(Spec(bool)),
        "rate": NodeParam(Spec(float, "x real time", lo=0.0, **_FOREVER), read_only=True,
                          note="0: as fast as possible"),
        "wait_for_subscribers": NodeParam(Spec(int, "subscribers", lo=0), read_only=True),
        "device": NodeParam(Spec(str, pattern=r"(?s).*", pattern_text="a device name"),
                            read_only=True, alt=Spec(int, "", lo=0)),
        "sample_rate": NodeParam(Spec(float, "Hz", lo=0.0, lo_open=True, **_FOREVER),
                                 read_only=True),
        "block_size": NodeParam(Spec(int, "frames", lo=0), read_only=True,
                                note="0: PortAudio's choice"),
        "channels": NodeParam(Spec(int, "channels", lo=1), read_only=True),
        "period": NodeParam(Spec(float, "s", lo=0.0, **_FOREVER), read_only=True,
                            note="0: 1 / robot.control_rate"),
        "gain": NodeParam(Spec(float, "", lo=0.0, lo_open=True, **_FOREVER)),
        "silence_threshold": NodeParam(Spec(float, "full-scale RMS", lo=0.0, **_FOREVER)),
        **{name: _HZ for pair in MIC_BANDS.values() for name in pair},
    }, dynamic_typing=True),
    "kobuki_bridge": NodeTable({
        **{name: NodeParam(Spec(str, **_TOPIC), read_only=True) for name in (
            "controller_cmd_vel", "kobuki_velocity", "kobuki_bumper", "controller_bumper",
            "kobuki_odom", "controller_odom")},
        "odom_rate": NodeParam(Spec(float, "Hz", lo=0.0, **_FOREVER), read_only=True,
                               note="0: forward every message"),
    }),
}


# --- defaults and descriptions from config/ ------------------------------------------

def node_defaults(node: str) -> dict[str, Any]:
    """Return the node's own parameters with their defaults: ``config/<node>.yaml`` ``ros__parameters``."""
    return dict(_config(node, str(config_dir()))[0])


def schema_keys(node: str) -> dict[str, str]:
    """Parameter name -> Rep-Att key for the node's parameters whose default is config/params.yaml's."""
    return {name: p.key for name, p in TABLES[node].params.items() if p.key}


def declared_defaults(node: str) -> dict[str, Any]:
    """Every parameter the node declares with its default (own, then schema keys of params.yaml)."""
    params = load_params()
    return {**node_defaults(node), **{name: params.get(key) for name, key in schema_keys(node).items()}}


def descriptor(node: str, name: str, folder: str | None = None) -> ParameterDescriptor:
    """Return the ParameterDescriptor ``name`` is declared with (``type`` left to ROS).

    ``folder``: the config folder (default :func:`repatt_ros.core.params.config_dir`).
    """
    table = TABLES[node]
    entry = table.params[name]
    spec = entry.schema()
    text = _config(node, folder or str(config_dir()))[1][name]
    d = ParameterDescriptor(name=name, description=text,
                            additional_constraints=entry.describe(), read_only=entry.read_only,
                            dynamic_typing=table.dynamic_typing)
    if entry.alt is None and (math.isfinite(spec.lo) or math.isfinite(spec.hi)):
        if spec.kind is float:
            d.floating_point_range = [FloatingPointRange(from_value=float(spec.lo),
                                                         to_value=float(spec.hi), step=0.0)]
        elif spec.kind is int:
            d.integer_range = [IntegerRange(from_value=_int_end(spec.lo, spec.lo_open, 1),
                                            to_value=_int_end(spec.hi, spec.hi_open, -1), step=1)]
    return d


def _int_end(bound: float, open_: bool, inward: int) -> int:
    """Return the closed int64 end of an int range: ``bound`` (or the next integer inwards when open)."""
    limit = 2**63 - 1
    if math.isinf(bound):
        return -limit - 1 if bound < 0 else limit
    end = math.ceil(bound) if inward > 0 else math.floor(bound)
    if open_ and end == bound:
        end += inward
    return max(-limit - 1, min(limit, int(end)))


@functools.lru_cache(maxsize=None)
def _config(node: str, folder: str) -> tuple[dict, dict]:
    """(own defaults, name -> description) of ``node`` from ``folder``.

    The node's YAML must list exactly the table's own parameters.
    """
    path = Path(folder) / f"{node}.yaml"
    try:
        own = dict(yaml.safe_load(path.read_text())[node]["ros__parameters"])
    except (OSError, yaml.YAMLError, KeyError, TypeError) as exc:
        raise ParamError(f"{path}: no {node}: ros__parameters: mapping ({exc})") from None
    table = TABLES[node].params
    expected = [n for n, p in table.items() if not p.key]
    if sorted(own) != sorted(expected):
        raise ParamError(f"{path}: keys {sorted(own)} differ from the node's parameters "
                         f"{sorted(expected)} (repatt_ros/ros/node_params.py)")
    node_text = yaml_comments(path)
    core_text = yaml_comments(Path(folder) / "params.yaml")
    texts = {}
    for name, p in table.items():
        text = core_text.get(p.key, "") if p.key else node_text.get(f"{node}.ros__parameters.{name}", "")
        texts[name] = with_unit(text or (p.key or name), p.schema().unit)
    return own, texts


def with_unit(text: str, unit: str) -> str:
    """``text`` with ``[unit]`` appended unless it names the unit already (as a whole word)."""
    if not unit or re.search(rf"(?<![\w/^]){re.escape(unit)}(?![\w/^])", text):
        return text
    return f"{text} [{unit}]"


_KEY_LINE = re.compile(r"""^(\s*)([^\s#:'"][^#:]*?):(?:\s+("[^"]*"|'[^']*'|[^\s#][^#]*?))?"""
                       r"\s*(?:#\s?(.*?))?\s*$")
_COMMENT_LINE = re.compile(r"^(\s*)#\s?(.*?)\s*$")


def yaml_comments(path: Path) -> dict[str, str]:
    """Dotted key (``robot.speed``) -> the comment after it in a block-style YAML file.

    Comment lines right below, indented past the key, continue it.
    """
    out: dict[str, str] = {}
    stack: list[tuple[int, str]] = []          # (indent, name) of the enclosing keys
    last = None                                # (dotted key, indent) the next comment line may continue
    for line in Path(path).read_text().splitlines():
        key = _KEY_LINE.match(line)
        note = _COMMENT_LINE.match(line)
        if note and not key:
            if last is not None and len(note.group(1)) > last[1] and last[0] in out:
                out[last[0]] += " " + note.group(2)
            else:
                last = None
            continue
        if not key:
            last = None
            continue
        indent, name = len(key.group(1)), key.group(2).strip()
        while stack and stack[-1][0] >= indent:
            stack.pop()
        stack.append((indent, name))
        dotted = ".".join(n for _, n in stack)
        if key.group(4):
            out[dotted] = key.group(4)
        last = (dotted, indent)
    return out


def help_text(node: str, usage: str = "") -> str:
    """Return the parameters of ``node`` as ``--help`` prints them.

    Per parameter its name, default, allowed values (with the unit) and description, from
    :data:`TABLES` and config/ (no node built).
    """
    texts = _config(node, str(config_dir()))[1]
    every = declared_defaults(node)
    lines = [usage or f"usage: {node} [--ros-args -p NAME:=VALUE ...]", "",
             f"{node} parameters (defaults from config/{node}.yaml and config/params.yaml; "
             "set with --ros-args -p NAME:=VALUE):", ""]
    for name, entry in TABLES[node].params.items():
        flag = ", read-only" if entry.read_only else ""
        lines.append(f"  {name} (default {_yaml_scalar(every[name])}; {entry.describe()}{flag})")
        lines.append(f"      {texts[name]}")
    return "\n".join(lines) + "\n"


def _yaml_scalar(value: Any) -> str:
    """``value`` as it would be written after ``-p NAME:=`` (YAML: true, 0.5, "" ...)."""
    return yaml.safe_dump(value, default_flow_style=True).strip().removesuffix("...").strip()


# --- checks ----------------------------------------------------------------------------

def check_one(node: str, name: str, value: Any) -> Any:
    """``value`` of parameter ``name`` of ``node`` as its Spec types it.

    Else ParamError naming the parameter (and, for a schema key under another name, the key).
    """
    table = TABLES[node]
    entry = table.params.get(name) or BUILTIN[name]
    key = entry.key or name
    try:
        try:
            return entry.schema().check(key, value)
        except ParamError:
            if entry.alt is None:
                raise
            try:
                return entry.alt.check(key, value)
            except ParamError:
                raise ParamError(f"{key}: {value!r} is not allowed; expected {entry.describe()}") \
                    from None
    except ParamError as exc:
        text = str(exc)
        if entry.note and not text.endswith(f"({entry.note})"):
            text += f" ({entry.note})"
        raise ParamError(table.prefix + (f"{name}: " if key != name else "") + text) from None


def check_values(node: str, values: Mapping[str, Any]) -> dict[str, Any]:
    """Typed copy of ``values`` (name -> value) for ``node``.

    ParamError names an unknown parameter or a bad value (e.g. the ``--set`` values of repatt-swarm).
    """
    table = TABLES[node].params
    out = {}
    for name, value in values.items():
        if name not in table and name not in BUILTIN:
            raise ParamError(f"{name}: not a {node} parameter; they are "
                             f"{', '.join(sorted([*table, *BUILTIN]))}")
        out[name] = check_one(node, name, value)
    return out


Derive = Callable[[dict], Any]
Apply = Callable[[dict, Any, set], None]


def with_values(params: Params, values: Mapping[str, Any]) -> Params:
    """Return ``params`` with ``values`` ({section.key: value}, each checked already) in place, unchecked."""
    if not values:
        return params
    out = params.as_dict()
    for key, value in values.items():
        sec, name = key.split(".", 1)
        out[sec][name] = value
    return Params(out)


class SchemaNode(Node):
    """An rclpy Node whose parameters come from one table of :data:`TABLES`.

    :meth:`declare_schema` declares them; afterwards every change is checked once (read-only,
    Spec, the node's ``derive`` hook) before ROS applies the descriptor, so a refusal
    gives the schema's reason, and applied through the node's ``apply`` hook.  A node with
    schema keys runs on :attr:`params` (a Params), kept up to date with every change.
    """

    def declare_schema(self, node: str, derive: Derive | None = None, apply: Apply | None = None,
                       params: Params | None = None) -> tuple[dict, Any]:
        """Declare every parameter of ``node`` with its descriptor.

        Return the checked values (name -> value) and what ``derive(values)`` made of them.

        ``params``: the Params under the schema keys (None: config/params.yaml, then the file of
        ``params_file``), set as :attr:`params` with the node parameters given over them.
        ``derive(values)`` ties parameters together (raises ValueError, whose message starts
        with the parameter's name, to refuse); ``apply(values, derived, changed)`` takes a
        change that passed every check (``changed``: the names set).  A bad start-up value,
        or one for a parameter of :data:`RETIRED`, raises :class:`ParamError` naming it.
        """
        table, folder = TABLES[node], str(config_dir())
        given = getattr(self, "_parameter_overrides", {})      # rclpy's: -p, --params-file, overrides
        for name, instead in RETIRED.get(node, {}).items():
            if name in given:
                raise ParamError(f"{table.prefix}{name}: no longer a {node} parameter; use {instead}")
        own = node_defaults(node)
        for name, value in own.items():
            self._declare(node, name, value, folder)
        values = {n: check_one(node, n, self.get_parameter(n).value) for n in own}
        keys = schema_keys(node)
        if keys:
            try:
                base = params if params is not None else load_params(values["params_file"] or None)
            except ParamError as exc:
                raise ParamError(f"{table.prefix}params_file: {exc}") from None
            changed = {}
            for name, key in keys.items():
                default = base.get(key)
                default = list(default) if isinstance(default, tuple) else default
                self._declare(node, name, default, folder)
                value = self.get_parameter(name).value
                if type(value) is type(default) and value == default:     # not given: the Params
                    values[name] = base.get(key)
                else:                          # given as a node parameter: checked here, once
                    values[name] = changed[key] = check_one(node, name, value)
            self.params = with_values(base, changed)
        derived = _derive(table, derive, values)
        for name in values:
            full = descriptor(node, name, folder)
            full.type = self.describe_parameter(name).type
            self.set_descriptor(name, full)
        self._schema = (node, derive, apply)
        self._reviewed = None
        self.param_values = values
        self.add_on_set_parameters_callback(self._on_schema_set)
        return values, derived

    def _declare(self, node: str, name: str, value: Any, folder: str) -> None:
        full = descriptor(node, name, folder)
        loose = ParameterDescriptor(name=name, description=full.description,
                                    additional_constraints=full.additional_constraints,
                                    dynamic_typing=full.dynamic_typing)
        self.declare_parameter(name, value, loose)    # the range and read_only come once declared

    def _review(self, changes: Iterable) -> tuple[dict, Params | None, Any, set]:
        """Return (values, Params, what derive makes of them, names changed) after ``changes``.

        ``changes``: rclpy Parameters, each checked once; ParamError when one is refused.
        """
        node, derive, _ = self._schema
        table = TABLES[node]
        values, changed, keys = dict(self.param_values), set(), {}
        for change in changes:
            entry = table.params.get(change.name)
            if entry is None:
                continue                   # use_sim_time and the like: ROS's
            if entry.read_only:
                raise ParamError(f"{table.prefix}{change.name}: fixed at start-up (restart the node)")
            values[change.name] = check_one(node, change.name, change.value)
            changed.add(change.name)
            if entry.key:
                keys[entry.key] = values[change.name]
        params = getattr(self, "params", None)
        if keys:
            params = with_values(params, keys)
        return values, params, (_derive(table, derive, values) if changed else None), changed

    def _checked(self, changes, set_):
        """Review ``changes``, then ``set_`` them; the parameter callback takes this review (no second check).

        The review comes before ROS applies the descriptors, so a refusal gives the schema's reason.
        """
        if not hasattr(self, "_schema"):
            return set_(changes)
        try:
            self._reviewed = self._review(changes)
        except ParamError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        try:
            return set_(changes)
        finally:
            self._reviewed = None

    def set_parameters(self, parameter_list):
        """As rclpy's, each change checked by the schema first (the refusal names the key)."""
        return [self._checked([p], lambda ps: super(SchemaNode, self).set_parameters(ps)[0])
                for p in parameter_list]

    def set_parameters_atomically(self, parameter_list):
        """As rclpy's (the SetParameters services call it), checked by the schema first."""
        return self._checked(parameter_list, super().set_parameters_atomically)

    def _on_schema_set(self, changes) -> SetParametersResult:
        reviewed, self._reviewed = self._reviewed, None
        if reviewed is None:               # a change that came another way: checked here
            try:
                reviewed = self._review(changes)
            except ParamError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        values, params, derived, changed = reviewed
        if changed:
            self.param_values = values
            if params is not None:
                self.params = params
            apply = self._schema[2]
            if apply is not None:
                apply(values, derived, changed)
        return SetParametersResult(successful=True)


def _derive(table: NodeTable, derive: Derive | None, values: dict) -> Any:
    if derive is None:
        return None
    try:
        return derive(values)
    except ValueError as exc:          # ParamError is one
        raise ParamError(table.prefix + str(exc)) from None
