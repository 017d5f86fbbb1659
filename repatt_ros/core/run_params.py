"""One run's parameters from the command line: the flag table, the readers, the scenarios.

Every command that starts a run (``repatt-sim``, ``repatt-swarm``, ``repatt-turtlebot2
--sim``, the scripts) builds **one** validated :class:`repatt_ros.core.params.Params` the
same way (:func:`run_params`): the defaults of ``config/params.yaml``, then a scenario
file (``config/scenarios/<name>.yaml``: ``--scenario``), then ``--config FILE``, then the
named flags (:data:`FLAG_KEYS`, the one flag -> key table), then ``--set KEY=VALUE``
(:func:`repatt_ros.core.params.parse_override`, the one KEY=VALUE parser).  A key given
by a flag and by ``--set`` with different values is refused.

This is the run's edge: the values are checked here, once.  The Params then go whole to
every part of the run in the process (the world node, every controller node), and to a
part in another process as one params file (:func:`write_params_file`; the child reads it
with :func:`repatt_ros.core.params.load_params`, a node by its ``params_file`` parameter).
The command reads the run's settings (robots, seed, cap ...) from the Params too, never
from its argparse flags.

Each part of a run reads a known set of keys (:data:`READERS`); a command refuses a
``--set`` key that no part of its run reads (:func:`check_read`), naming it, so a value
never silently reaches only some parts.  The argparse defaults, choices and help texts
of the flags come from the schema and config/ (:func:`add_flags`), so a default is
written once.
"""
from __future__ import annotations

from pathlib import Path
import sys
from typing import Any, Iterable, Mapping

import yaml

from repatt_ros.core import plugins
from repatt_ros.core.params import (_merge, _read_yaml, apply_overrides, config_dir, load_params, ParamError,
                                    Params, parse_override, resolve_key, SCHEMA)
from repatt_ros.core.variants import VARIANTS

#: command-line flag (argparse ``dest``) -> the key of config/params.yaml it sets
FLAG_KEYS = {
    "robots": "world.robots",
    "targets": "world.targets",
    "world_size": "world.size",
    "distribution": "world.distribution",
    "variant": "controller.variant",
    "comm": "signal.comm",
    "queue": "signal.queue",
    "seed": "run.seed",
    "time_cap": "run.time_cap",
    "until_fraction": "run.goal_fraction",
}
#: what a flag's help says besides the unit, allowed values and default
FLAG_WORDS = {
    "robots": "N_R, robots", "targets": "N_T, targets", "world_size": "side of the square arena",
    "distribution": "target layout", "variant": "controller variant", "comm": "signal model",
    "queue": "Q, readings per averaged gradient", "seed": "run seed",
    "time_cap": "simulated time after which a run is censored",
    "until_fraction": "fraction of the targets delivered that ends the run (T90: 0.9)",
}

#: the Rep-Att keys a controller reads (controller_node declares each under its own name)
CONTROLLER_KEYS = tuple(f"{s}.{k}" for s in ("robot", "controller", "signal") for k in SCHEMA[s]) + (
    "world.nest_radius",)
#: the keys the pybullet world reads (sim_world/bullet/world.py, repatt_ros/ros/world_node.py)
WORLD_KEYS = tuple(f"{s}.{k}" for s in ("robot", "signal", "world", "bullet", "display")
                   for k in SCHEMA[s]) + (
    "controller.variant", "controller.view_range", "controller.pickup_margin", "run.seed",
    "run.band_edges")
#: the keys the run's own loop reads (the cap and the goal)
RUNNER_KEYS = ("run.time_cap", "run.goal_fraction")
#: part of a ROS run -> the keys it reads
READERS = {"controllers": CONTROLLER_KEYS, "world": WORLD_KEYS, "runner": RUNNER_KEYS}


def controller_keys() -> tuple[str, ...]:
    """Return :data:`CONTROLLER_KEYS` and the keys of the plugins' sections loaded now (their options)."""
    return CONTROLLER_KEYS + tuple(f"{sec}.{k}" for sec, (keys, _) in plugins.SECTIONS.items() for k in keys)


def scenario_file(name: str) -> Path:
    """Return the file of scenario ``name`` (``config/scenarios/<name>.yaml``) or ``name`` as a path.

    ParamError names it when neither exists.
    """
    path = config_dir() / "scenarios" / f"{name}.yaml"
    if path.is_file():
        return path
    if Path(name).is_file():
        return Path(name)
    known = sorted(p.stem for p in (config_dir() / "scenarios").glob("*.yaml"))
    raise ParamError(f"--scenario {name}: neither a scenario ({', '.join(known)}) nor a file")


def layered_params(files: Iterable[str | Path | None] = (),
                   overrides: Mapping[str, Any] | Iterable[str] = ()) -> Params:
    """Return config/params.yaml, then each partial params file of ``files`` (None: none), then ``overrides``.

    ParamError names a bad file, key or value.
    """
    values = load_params().as_dict()
    for f in files:
        if f is not None:
            _merge(values, _read_yaml(Path(f)), str(f))
    return apply_overrides(Params(values), overrides)


def flag_values(args) -> dict[str, Any]:
    """Return {key: value} of the :data:`FLAG_KEYS` flags given on the command line (not None)."""
    return {key: getattr(args, dest) for dest, key in FLAG_KEYS.items()
            if getattr(args, dest, None) is not None}


def split_sets(items: Iterable[str], own: Iterable[str] = ()) -> tuple[dict[str, Any], dict[str, Any]]:
    """Return ({schema key: value}, {own name: value}) of ``--set KEY=VALUE`` items.

    ``own``: parameter names of a node that are not schema keys (controller_node's
    ``watchdog_timeout`` ...), kept apart; any other unknown key raises ParamError naming it.
    """
    keys, names, own = {}, {}, set(own)
    for item in items:
        key, value = parse_override(item)
        if key in own:
            names[key] = value
            continue
        sec, name = resolve_key(key)
        keys[f"{sec}.{name}"] = value
    return keys, names


def check_read(keys: Iterable[str], parts: Iterable[str], command: str) -> None:
    """Raise ParamError naming the first key that none of ``parts`` (of :data:`READERS`) reads."""
    read = {k for p in parts for k in READERS[p]}
    read |= {f"{sec}.{k}" for sec, (keys, _) in plugins.SECTIONS.items() for k in keys}   # read where needed
    for key in keys:
        if key not in read:
            raise ParamError(f"--set {key}: no part of a {command} run reads it "
                             f"({', '.join(parts)} read the others)")


def run_params(args, sets: Mapping[str, Any], files: Iterable[str | Path | None] = ()) -> Params:
    """Return the run's one Params: config/params.yaml, ``files``, the flags of ``args``, ``sets``.

    ``sets``: {schema key: value} of ``--set`` (:func:`split_sets`).  A key set by a flag and
    by ``--set`` with different values raises ParamError, as does any bad value.
    """
    overrides = flag_values(args)
    for key, value in sets.items():
        if key in overrides and overrides[key] != value:
            raise ParamError(f"{key} given twice with different values "
                             f"({overrides[key]!r} and {value!r})")
        overrides[key] = value
    return layered_params(files, overrides)


def write_params_file(params: Params, path: str | Path) -> Path:
    """Write every key of ``params`` to ``path`` (config/params.yaml layout); return the path.

    The one form in which a run's Params cross a process boundary: the child reads them with
    :func:`repatt_ros.core.params.load_params` (YAML keeps every value: floats as repr, inf as .inf).
    """
    path = Path(path)
    path.write_text(yaml.safe_dump(params.as_dict(), sort_keys=False))
    return path


def add_flags(ap, dests: Iterable[str], defaults: Params | None = None, source: str = "") -> None:
    """Add the flags ``dests`` (of :data:`FLAG_KEYS`) to argparse ``ap``: type, choices, help from the schema.

    Each flag's argparse default is None (the run's value comes from :func:`run_params`); its
    help names the unit, the allowed values and the default of ``defaults`` (config/params.yaml
    when None) with ``source`` (where that default is written).
    """
    defaults = defaults if defaults is not None else load_params()
    for dest in dests:
        key = FLAG_KEYS[dest]
        sec, name = key.split(".")
        spec = SCHEMA[sec][name]
        default = defaults.get(key)
        shown = f"{default:g}" if isinstance(default, float) else str(default)
        allowed = "" if spec.kind is str else f", {spec.describe()}"
        text = f"{FLAG_WORDS[dest]} ({key}{allowed}; default {shown}{' from ' + source if source else ''})"
        if key == "controller.variant":              # what each algorithm of the registry is
            text += ": " + "; ".join(f"{n} = {v.description}" for n, v in VARIANTS.items())
        kwargs = {"choices": spec.choices} if spec.kind is str else {"type": spec.kind}
        ap.add_argument("--" + dest.replace("_", "-"), default=None, help=text.replace("%", "%%"),
                        **kwargs)
    ap.add_argument("--plugin", action="append", default=[], metavar="PATH",
                    help="a plugin file adding variants, layouts and keys of its own (docs/extending.md); "
                    "repeatable; also from $REPATT_PLUGINS and installed packages (entry points "
                    f"{plugins.ENTRY_POINT_GROUP})")


def plugin_paths(argv: Iterable[str]) -> list[str]:
    """Return the values of ``--plugin PATH`` / ``--plugin=PATH`` in ``argv`` (up to a ``--``)."""
    out, items = [], list(argv)
    for k, item in enumerate(items):
        if item == "--":
            break
        if item == "--plugin" and k + 1 < len(items):
            out.append(items[k + 1])
        elif item.startswith("--plugin="):
            out.append(item.split("=", 1)[1])
    return out


def preload_plugins(argv: Iterable[str] | None, prog: str) -> None:
    """Load the ``--plugin`` files of ``argv``, $REPATT_PLUGINS and the entry points, before parsing.

    Loaded before the parser is built, their variants and layouts are choices of
    ``--variant`` and ``--distribution``.  A bad plugin: ``PROG: error: plugin PATH: ...``
    on stderr, exit status 2.
    """
    try:
        plugins.use_plugins(plugin_paths(sys.argv[1:] if argv is None else argv))
        plugins.ensure_loaded()
    except ParamError as exc:
        sys.stderr.write(f"{prog}: error: {exc}\n")
        sys.exit(2)
