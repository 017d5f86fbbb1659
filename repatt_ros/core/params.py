"""Typed, validated parameters of the Rep-Att controller, its signals and the worlds.

Every default lives in ``config/params.yaml``; this module holds only the schema
(type, unit, allowed range or choices) and the loading / validation logic, so a
parameter has one name and one default.  Keys are ``section.name``; the sections
are ``robot``, ``controller``, ``signal``, ``world``, ``bullet`` (the pybullet world only),
``run``, and the tools' own defaults ``display`` (state colours of snapshots and
markers).  Named scenarios (partial parameter files) are in ``config/scenarios/``
(:mod:`repatt_ros.core.run_params`).

Typical use::

    params = load_params(config_file=None, overrides=["signal.queue=40"])
    params.signal.queue            # -> 40
    core = params.core()           # numba-friendly NamedTuple for the policy

Bad input raises :class:`ParamError` whose message names the key and what is
allowed; command-line tools print that one line and exit non-zero.
"""
from __future__ import annotations

import copy
from dataclasses import make_dataclass, replace as dc_replace
import functools
import math
import os
from pathlib import Path
import re
import sys
from typing import Any, Iterable, Mapping, NamedTuple

import yaml

from repatt_ros.core import plugins
from repatt_ros.core.options import (AVOID_CODES, COMBINE_CODES, FILTER_CODES, HOMING_AVOIDANCE_CODES,
                                     HOMING_CODES, HOMING_FOLLOW, NOISE_CODES, RESTART_CODES,
                                     SIGNAL_MODEL_CODES, SIGNAL_TYPE_CODES, SOUND_MODEL_CODES, STATE_NAMES)
from repatt_ros.core.shapes import ALLOWED as SHAPES_ALLOWED, check_shape, placement_problems
from repatt_ros.core.spec import ParamError, Spec, UNSET  # noqa: F401 - the schema's types, re-exported
from repatt_ros.core.variants import (COMM_MODELS, on_registry_change, variant_flags, variant_overrides,
                                      VARIANTS)


_POS = {"lo": 0.0, "lo_open": True}
_NONNEG = {"lo": 0.0}
_PROB = {"lo": 0.0, "hi": 1.0}
_COLOUR = {"pattern": "#[0-9a-fA-F]{6}", "pattern_text": "a colour written #rrggbb (hex digits)"}

#: The schema: section -> name -> Spec.  Defaults are in config/params.yaml.
SCHEMA: dict[str, dict[str, Spec]] = {
    "robot": {
        "radius": Spec(float, "m", **_POS, hi=5.0),
        "speed": Spec(float, "m/s", **_POS, hi=10.0),
        "turn_rate": Spec(float, "rad/s", **_POS),
        "control_rate": Spec(float, "Hz", **_POS, hi=10000.0),
    },
    "controller": {
        "variant": Spec(str, choices=tuple(VARIANTS)),
        "p_base": Spec(float, "per step", **_PROB),
        "gain_attract": Spec(float, "", lo=1.0),
        "gain_repel": Spec(float, "", lo=1.0),
        "combine": Spec(str, choices=tuple(COMBINE_CODES)),
        "capacity": Spec(int, "targets", lo=1, hi=1000),
        "view_range": Spec(float, "m", **_NONNEG),
        "turn_mean_deg": Spec(float, "deg", lo=-360.0, hi=360.0),
        "turn_std_deg": Spec(float, "deg", lo=0.0, hi=360.0),
        "processing_time": Spec(float, "s", **_NONNEG, hi=3600.0),
        "homing_rule": Spec(str, choices=tuple(HOMING_CODES)),
        "homing_timeout": Spec(float, "s", **_POS),
        "avoid_distance_max": Spec(float, "m", **_NONNEG, hi=100.0),
        "avoid_spread_deg": Spec(float, "deg", lo=0.0, hi=180.0),
        "avoid_turn": Spec(str, choices=tuple(AVOID_CODES)),
        "heading_tolerance": Spec(float, "rad", **_POS, hi=math.pi),
        "pickup_margin": Spec(float, "m", **_NONNEG, hi=100.0),
        "homing_avoidance": Spec(str, choices=tuple(HOMING_AVOIDANCE_CODES), neutral="straight"),
    },
    "signal": {
        "comm": Spec(str, choices=tuple(COMM_MODELS)),
        "c_max": Spec(float, "m", **_POS),
        "a0": Spec(float, "intensity", **_NONNEG),
        "alpha": Spec(float, "1/m", **_NONNEG),
        "ambient": Spec(float, "intensity", **_NONNEG),
        "noise_std": Spec(float, "", **_NONNEG, hi=1.0),
        "noise_kind": Spec(str, choices=tuple(NOISE_CODES)),
        "sound_model": Spec(str, choices=tuple(SOUND_MODEL_CODES)),
        "queue": Spec(int, "readings", lo=1, hi=100000),
        "filter": Spec(str, choices=tuple(FILTER_CODES)),
        "filter_restart": Spec(str, choices=tuple(RESTART_CODES)),
    },
    "world": {
        "size": Spec(float, "m", lo=2.0, hi=10000.0),
        "nest_radius": Spec(float, "m", **_NONNEG, hi=100.0),
        "robots": Spec(int, "robots", lo=1, hi=10000),
        "targets": Spec(int, "targets", lo=0, hi=1000000),
        # the built-in layouts; the registry sim_world.layouts.LAYOUTS sets them (set_distribution_choices)
        "distribution": Spec(str, choices=("one_cluster", "two_clusters", "four_clusters",
                                           "uniform", "half_cluster")),
        "redraw_layout": Spec(bool),
        "start_spacing": Spec(float, "m", **_POS, hi=10.0),
        "cluster_radius": Spec(float, "m", **_POS),
        "cluster_distance": Spec(float, "m", **_NONNEG),
        "uniform_margin": Spec(float, "m", **_NONNEG),
        "layout_seed": Spec(int, "", lo=0, hi=2**63 - 1),
        "arena_height": Spec(float, "m", lo=0.0, hi=10000.0),
        "start_mode": Spec(str, choices=("rings", "pose", "annulus", "uniform")),
        "start_inner_radius": Spec(float, "m", **_NONNEG, hi=10000.0),
        "start_outer_radius": Spec(float, "m", **_POS, hi=10000.0),
        "start_x": Spec(float, "m"),
        "start_y": Spec(float, "m"),
        "start_heading_deg": Spec(float, "deg", lo=-360.0, hi=360.0),
        "source_signal": Spec(str, choices=("none", *SIGNAL_TYPE_CODES)),
        "source_x": Spec(float, "m"),
        "source_y": Spec(float, "m"),
        "source_radius": Spec(float, "m", lo=0.0, hi=100.0),
        "target_claims": Spec(bool, neutral=False),
        # a list of shapes (repatt_ros.core.shapes); the empty list is the paper's arena
        "obstacles": Spec(list, "m", item=check_shape, item_text=SHAPES_ALLOWED, neutral=[]),
        "obstacles_block_sight": Spec(bool, neutral=False),
        "obstacles_block_sound": Spec(bool, neutral=False),
    },
    "run": {
        "seed": Spec(int, "", lo=0, hi=2**63 - 1),
        "time_cap": Spec(float, "s", **_POS),
        "goal_fraction": Spec(float, "", lo=0.0, lo_open=True, hi=1.0),
        "band_edges": Spec(list, "m", lo=0.0, lo_open=True),
        "idealized_form": Spec(str, choices=("per_trip", "printed")),
    },
    # the pybullet world only (the fast engine's kinematics are instant); not in config hashes
    "bullet": {
        "accel_limit": Spec(float, "m/s^2", **_POS),
    },
    # the tools' own defaults (not a run's parameters: not in config hashes, and a bare key
    # such as ``seed`` never means one of these, see QUALIFIED_ONLY_SECTIONS)
    "display": {
        "color_searching": Spec(str, **_COLOUR),
        "color_acquiring": Spec(str, **_COLOUR),
        "color_homing": Spec(str, **_COLOUR),
        "color_avoiding": Spec(str, **_COLOUR),
    },
}

plugins.BUILTIN_LAYOUTS.update(SCHEMA["world"]["distribution"].choices)

#: Sections whose keys must be written with their section (the tools' own defaults).
QUALIFIED_ONLY_SECTIONS = frozenset({"display"})


def section_type(name: str, spec: Mapping[str, Spec]) -> type:
    """Return the frozen dataclass of section ``name`` (``params.world``): one field per key of ``spec``."""
    return make_dataclass(name.capitalize() + "Params", [(k, s.kind) for k, s in spec.items()], frozen=True)


_SECTION_TYPES = {name: section_type(name, spec) for name, spec in SCHEMA.items()}
#: the sections of the schema itself; the others are plugins' (:func:`register_section`)
BUILTIN_SECTIONS = frozenset(SCHEMA)


def register_section(name: str, spec: Mapping[str, Spec]) -> None:
    """Add the params section ``name`` (a plugin's options): ``name.key`` is then a parameter.

    Every key needs ``Spec(..., default=...)`` (``config/params.yaml`` has no line for it);
    its ``neutral`` is its default unless given, so a run at the defaults keeps the config
    hash it had without the plugin.  Registering the same section again replaces it (a
    plugin loaded twice); a built-in section's name is refused.  ParamError names the
    problem.
    """
    if name in BUILTIN_SECTIONS:
        raise ParamError(f"section {name!r} is built in; a plugin's section needs a name of its own")
    if not re.fullmatch(r"[a-z][a-z0-9_]*", name or ""):
        raise ParamError(f"section {name!r}: expected a lower-case name (letters, digits, _)")
    checked = {}
    for key, entry in spec.items():
        if not isinstance(entry, Spec):
            raise ParamError(f"{name}.{key}: expected a Spec, got {type(entry).__name__}")
        if entry.default is UNSET:
            raise ParamError(f"{name}.{key}: a plugin's key needs a default (Spec(..., default=...))")
        entry.check(f"{name}.{key}", entry.default)
        checked[key] = entry if entry.neutral is not UNSET else dc_replace(entry, neutral=entry.default)
    SCHEMA[name] = checked
    _SECTION_TYPES[name] = section_type(name, checked)


def _sync_plugin_sections() -> None:
    """Add the params sections of the plugins loaded so far (:data:`repatt_ros.core.plugins.SECTIONS`)."""
    for name, (keys, source) in plugins.SECTIONS.items():
        if SCHEMA.get(name) is not keys and _REGISTERED.get(name) is not keys:
            try:
                register_section(name, keys)
            except ParamError as exc:
                raise plugins.PluginError(f"plugin {source}: {exc}") from None
            _REGISTERED[name] = keys


_REGISTERED: dict[str, Mapping[str, Spec]] = {}


def _drop_section(kind: str, name: str) -> None:
    """Forget an unloaded plugin's section (:func:`repatt_ros.core.plugins.unload`)."""
    if kind == "section" and name not in BUILTIN_SECTIONS:
        for table in (SCHEMA, _SECTION_TYPES, _REGISTERED):
            table.pop(name, None)


plugins.on_unload(_drop_section)


def _section_defaults(sec: str) -> dict:
    return {k: e.check(f"{sec}.{k}", e.default) for k, e in SCHEMA[sec].items()}


def _refresh_variant_choices() -> None:
    """Make ``controller.variant``'s choices the registry's names (repatt_ros.core.variants)."""
    SCHEMA["controller"]["variant"] = dc_replace(SCHEMA["controller"]["variant"], choices=tuple(VARIANTS))


on_registry_change(_refresh_variant_choices)


def set_distribution_choices(names: Iterable[str]) -> None:
    """Make ``world.distribution``'s choices ``names`` (in order, once each): the layouts' names.

    The layouts are ``sim_world.layouts.LAYOUTS``, which this module may not import (core
    imports nothing of sim_world): that registry calls this when it loads and after every
    change.  Until then the Spec's own tuple, the built-in five, holds: a layout of one's
    own is a ``sim_world.layouts.Layout``, so a process that has one has loaded the registry.
    """
    SCHEMA["world"]["distribution"] = dc_replace(SCHEMA["world"]["distribution"],
                                                 choices=tuple(dict.fromkeys(names)))


class CoreParams(NamedTuple):
    """Flat, numeric view of the parameters for the jitted policy and signal code.

    The string options are integer codes (:mod:`repatt_ros.core.options`).  All lengths in metres,
    times in seconds, angles in radians, rates per step.
    """

    dt: float                 # s, control period
    radius: float             # m
    speed: float              # m/s
    turn_rate: float          # rad/s
    p_base: float             # per step
    gain_attract: float
    gain_repel: float
    combine: int              # COMBINE_CODES
    capacity: int
    view_range: float         # m (inf for the Global Detector)
    turn_mean: float          # rad
    turn_std: float           # rad
    processing_steps: int     # control steps spent on one pick-up
    homing_rule: int          # HOMING_CODES
    homing_timeout: float     # s
    avoid_distance_max: float  # m
    avoid_spread: float       # rad
    heading_tolerance: float  # rad
    nest_radius: float        # m
    repel: bool               # variant flags, SPEC section 3
    attract: bool
    repeller: bool
    signal_model: int         # SIGNAL_MODEL_CODES
    noisy: bool
    c_max: float              # m
    a0: float
    alpha: float              # 1/m
    ambient: float
    noise_std: float
    sound_model: int          # SOUND_MODEL_CODES
    queue: int
    filter_mode: int          # FILTER_CODES
    filter_restart: int       # RESTART_CODES
    noise_kind: int           # NOISE_CODES
    avoid_turn: int           # AVOID_CODES
    pickup_margin: float      # m, a target is reached within radius + this of the robot's centre
    target_claims: bool       # the Global Detector (infinite view) only: robots claim targets
    homing_avoidance: int     # HOMING_AVOIDANCE_CODES
    block_sight: bool         # world.obstacles hide the targets behind them
    block_sound: bool         # world.obstacles stop the sound between the speakers and microphones
    follow_rule: object       # True with homing_avoidance: follow, else None (policy.follow_contact)


class Params:
    """All parameters, one frozen dataclass per section (``params.signal.queue``)."""

    def __init__(self, values: Mapping[str, Mapping[str, Any]]):
        self._values = {sec: dict(v) for sec, v in values.items()}
        _sync_plugin_sections()
        for sec in _SECTION_TYPES:
            if sec not in BUILTIN_SECTIONS:   # a plugin's section registered after these values were read
                self._values[sec] = {**_section_defaults(sec), **self._values.get(sec, {})}
        for sec, cls in _SECTION_TYPES.items():
            setattr(self, sec, cls(**self._values[sec]))

    def as_dict(self) -> dict[str, dict[str, Any]]:
        """Nested plain dict (a copy), as YAML would hold it (tuples as lists, a list of shapes copied)."""
        return {sec: {k: copy.deepcopy(list(x)) if isinstance(x, (tuple, list)) else x for k, x in v.items()}
                for sec, v in self._values.items()}

    def get(self, key: str) -> Any:
        sec, name = resolve_key(key)
        return self._values[sec][name]

    def replace(self, **updates: Any) -> "Params":
        """Return new Params with ``section__name=value`` or ``name=value`` keys changed (validated)."""
        return apply_overrides(self, {k.replace("__", "."): v for k, v in updates.items()})

    def core(self) -> CoreParams:
        """Return the numeric view the policy, signal and engine code run on."""
        r, c, s, w = self.robot, self.controller, self.signal, self.world
        flags = variant_flags(c.variant)
        c = dc_replace(c, **variant_overrides(c.variant))     # e.g. the Global Detector's view
        model, noisy = COMM_MODELS[s.comm]
        view = c.view_range
        dt = 1.0 / r.control_rate
        return CoreParams(
            dt=dt, radius=r.radius, speed=r.speed, turn_rate=r.turn_rate,
            p_base=c.p_base, gain_attract=c.gain_attract, gain_repel=c.gain_repel,
            combine=COMBINE_CODES[c.combine], capacity=c.capacity, view_range=view,
            turn_mean=math.radians(c.turn_mean_deg), turn_std=math.radians(c.turn_std_deg),
            processing_steps=int(round(c.processing_time / dt)),
            homing_rule=HOMING_CODES[c.homing_rule], homing_timeout=c.homing_timeout,
            avoid_distance_max=c.avoid_distance_max,
            avoid_spread=math.radians(c.avoid_spread_deg),
            heading_tolerance=c.heading_tolerance, nest_radius=w.nest_radius,
            repel=flags.repel, attract=flags.attract, repeller=flags.repeller,
            signal_model=SIGNAL_MODEL_CODES[model], noisy=noisy, c_max=s.c_max,
            a0=s.a0, alpha=s.alpha, ambient=s.ambient, noise_std=s.noise_std,
            sound_model=SOUND_MODEL_CODES[s.sound_model], queue=s.queue,
            filter_mode=FILTER_CODES[s.filter], filter_restart=RESTART_CODES[s.filter_restart],
            noise_kind=NOISE_CODES[s.noise_kind], avoid_turn=AVOID_CODES[c.avoid_turn],
            pickup_margin=c.pickup_margin, target_claims=bool(w.target_claims) and math.isinf(view),
            homing_avoidance=HOMING_AVOIDANCE_CODES[c.homing_avoidance],
            block_sight=bool(w.obstacles_block_sight) and len(w.obstacles) > 0,
            block_sound=bool(w.obstacles_block_sound) and len(w.obstacles) > 0,
            follow_rule=True if HOMING_AVOIDANCE_CODES[c.homing_avoidance] == HOMING_FOLLOW else None,
        )

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Params) and other._values == self._values

    def __repr__(self) -> str:
        return f"Params({self._values!r})"


def config_dir() -> Path:
    """Return the folder holding ``params.yaml`` (and ``experiments/``).

    Looked for in order: $REPATT_CONFIG_DIR, the source tree's ``config/``, the
    ``share/repatt_ros/config`` of the prefix this package is installed in (colcon
    install, pip ``--prefix`` or ``--user``), the ament index, ``sys.prefix/share``.
    """
    env = os.environ.get("REPATT_CONFIG_DIR")
    candidates = [Path(env)] if env else []
    here = Path(__file__).resolve()
    candidates.append(here.parents[2] / "config")
    if len(here.parents) > 5:  # installed: PREFIX/lib/pythonX.Y/site-packages/repatt_ros/core
        candidates.append(here.parents[5] / "share" / "repatt_ros" / "config")
    try:  # colcon install: share/repatt_ros/config
        from ament_index_python.packages import get_package_share_directory  # lazy: optional (ament, ROS)
        candidates.append(Path(get_package_share_directory("repatt_ros")) / "config")
    except Exception:  # noqa: BLE001 - not installed through ament: fine
        pass
    candidates.append(Path(sys.prefix) / "share" / "repatt_ros" / "config")
    for cand in candidates:
        if (cand / "params.yaml").is_file():
            return cand
    raise ParamError("config/params.yaml not found (looked in "
                     f"{', '.join(str(c) for c in candidates)}; set REPATT_CONFIG_DIR)")


@functools.lru_cache(maxsize=32)
def _parsed_yaml(text: str):
    return yaml.safe_load(text)


def _parse_yaml(text: str):
    """``yaml.safe_load(text)``, parsed once per text (an experiment loads params.yaml for every run).

    A deep copy each time: the caller may change what it gets.
    """
    return copy.deepcopy(_parsed_yaml(text))


def yaml_error_line(exc: yaml.YAMLError) -> str:
    """Return a YAML error as one line: where (1-based line, column), what, and the construct it is in."""
    def at(mark):
        return f"line {mark.line + 1}, column {mark.column + 1}"
    mark, problem = getattr(exc, "problem_mark", None), getattr(exc, "problem", None)
    if mark is None or not problem:
        return " ".join(str(exc).split())
    context, cmark = getattr(exc, "context", None), getattr(exc, "context_mark", None)
    inside = f" ({context} at {at(cmark)})" if context and cmark is not None else ""
    return " ".join(f"{at(mark)}: {problem}{inside}".split())


def _read_yaml(path: Path) -> dict:
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise ParamError(f"cannot read config file {path}: {exc.strerror or exc}") from None
    try:
        data = _parse_yaml(text)
    except yaml.YAMLError as exc:
        raise ParamError(f"config file {path} is not valid YAML: {yaml_error_line(exc)}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ParamError(f"config file {path}: expected a mapping of sections, got {type(data).__name__}")
    return data


def resolve_key(key: str) -> tuple[str, str]:
    _sync_plugin_sections()
    if "." in key:
        sec, name = key.split(".", 1)
        if sec not in SCHEMA:
            raise ParamError(f"{key}: unknown section {sec!r}; sections are {', '.join(SCHEMA)}")
        if name not in SCHEMA[sec]:
            raise ParamError(f"{key}: unknown key {name!r} in section {sec!r}; "
                             f"keys are {', '.join(SCHEMA[sec])}")
        return sec, name
    owners = [sec for sec, spec in SCHEMA.items()
              if key in spec and sec not in QUALIFIED_ONLY_SECTIONS]
    if not owners:
        import difflib  # lazy: only for an unknown key's message
        names = sorted({k for sec, spec in SCHEMA.items() if sec not in QUALIFIED_ONLY_SECTIONS
                        for k in spec})
        near = difflib.get_close_matches(key, names, n=1)
        raise ParamError(f"{key}: unknown parameter" + (f" (did you mean {near[0]}?)" if near else ""))
    if len(owners) > 1:
        raise ParamError(f"{key}: ambiguous, write one of " + ", ".join(f"{s}.{key}" for s in owners))
    return owners[0], key


def _merge(base: dict, layer: Mapping, source: str, require_all: bool = False) -> None:
    _sync_plugin_sections()
    for sec, entries in layer.items():
        if sec not in SCHEMA:
            raise ParamError(f"{source}: unknown section {sec!r}; sections are {', '.join(SCHEMA)} "
                             "(a plugin's section? load its plugin with --plugin PATH)")
        if not isinstance(entries, Mapping):
            raise ParamError(f"{source}: section {sec!r} must be a mapping of keys")
        for name, value in entries.items():
            if name not in SCHEMA[sec]:
                raise ParamError(f"{sec}.{name}: unknown key in {source}; "
                                 f"keys of {sec!r} are {', '.join(SCHEMA[sec])}")
            base.setdefault(sec, {})[name] = SCHEMA[sec][name].check(f"{sec}.{name}", value)
    if require_all:
        for sec, spec in SCHEMA.items():
            for k, entry in spec.items():
                if k not in base.get(sec, {}) and entry.default is not UNSET:
                    base.setdefault(sec, {})[k] = entry.check(f"{sec}.{k}", entry.default)
            missing = [k for k in spec if k not in base.get(sec, {})]
            if missing:
                raise ParamError(f"{source}: missing keys " + ", ".join(f"{sec}.{k}" for k in missing)
                                 + f"; give each a line under {sec}: there, or a default in its schema "
                                 "entry (repatt_ros/core/params.py, Spec(..., default=...))")


def parse_override(text: str) -> tuple[str, Any]:
    """Split ``key=value``; the value is read as YAML (``40``, ``true``, ``.inf``, ``sliding``).

    A value starting with ``#`` (a colour, ``#1f77b4``) is the text itself, not a YAML comment.
    """
    if "=" not in text:
        raise ParamError(f"--set {text!r}: expected key=value")
    key, raw = text.split("=", 1)
    if raw.strip().startswith("#"):
        return key.strip(), raw.strip()
    try:
        value = yaml.safe_load(raw) if raw.strip() else raw
    except yaml.YAMLError:
        value = raw
    return key.strip(), value


def apply_overrides(params: Params, overrides: Mapping[str, Any] | Iterable[str]) -> Params:
    """Return new Params with overrides (a mapping key -> value, or ``key=value`` strings)."""
    if not isinstance(overrides, Mapping):
        overrides = dict(parse_override(o) for o in overrides)
    values = params.as_dict()
    for key, value in overrides.items():
        sec, name = resolve_key(key)
        values[sec][name] = SCHEMA[sec][name].check(f"{sec}.{name}", value)
    check_obstacles(values)
    return Params(values)


def check_obstacles(values: Mapping[str, Mapping[str, Any]]) -> None:
    """Refuse ``world.obstacles`` outside the arena or over the nest: ParamError, one line per shape.

    ``values``: the sections of a run (:meth:`Params.as_dict`); the arena and the nest are
    its ``world.size``, ``world.arena_height``, ``world.nest_radius``, the nest's margin a
    robot's diameter (``robot.radius``).
    """
    w = values["world"]
    if w.get("obstacles"):
        half_y = (w["arena_height"] or w["size"]) / 2.0
        problems = placement_problems("world.obstacles", w["obstacles"], w["size"] / 2.0, half_y,
                                      w["nest_radius"], values["robot"]["radius"])
        if problems:
            raise ParamError("\n".join(problems))


def load_params(config_file: str | os.PathLike | None = None,
                overrides: Mapping[str, Any] | Iterable[str] = ()) -> Params:
    """Defaults from ``config/params.yaml``, then ``config_file``, then ``overrides``."""
    plugins.ensure_loaded()
    _sync_plugin_sections()
    defaults_path = config_dir() / "params.yaml"
    values: dict = {}
    _merge(values, _read_yaml(defaults_path), str(defaults_path), require_all=True)
    if config_file is not None:
        _merge(values, _read_yaml(Path(config_file)), str(config_file))
    return apply_overrides(Params(values), overrides)


def state_colors(params: Params) -> dict[str, tuple[float, float, float, float]]:
    """RGBA (floats in [0, 1], alpha 1) of each controller state, from ``params.display``.

    Keyed by the state names of :data:`repatt_ros.core.options.STATE_NAMES`
    (``searching``, ``acquiring``, ``homing``, ``avoiding``); used by the snapshots
    and the ROS markers, so both draw the states in the configured colours.
    """
    out = {}
    for name in STATE_NAMES:
        hexa = getattr(params.display, "color_" + name)
        out[name] = tuple(int(hexa[i:i + 2], 16) / 255.0 for i in (1, 3, 5)) + (1.0,)
    return out
