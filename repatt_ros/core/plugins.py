"""Plugins: variants, layouts and parameters from a researcher's own file, selected by name.

A plugin is a Python file (or an installed package) that defines ``PLUGIN``, a
:class:`Plugin`::

    PLUGIN = Plugin(
        variants={"memory": Variant(VariantFlags(True, True, False), "...",
                                    extension=Extension(...), section="memory")},
        layouts={"ring": Layout(generate_ring, "...", section="ring")},
        sections={"memory": {"arrive_radius": Spec(float, "m", lo=0.0, default=0.5)}},
    )

It is loaded from

* a path: ``--plugin PATH`` (repeatable) of ``repatt-sim``, ``repatt-swarm``,
  ``repatt-turtlebot2``, ``repatt-replay check``, or ``plugins: [path]`` in an experiment
  definition (:func:`use_plugins`); the paths go into ``$REPATT_PLUGINS`` (``os.pathsep``
  between them), so every process the command starts (ROS nodes, workers) loads them too;
* an installed package: the entry-point group ``repatt_ros.plugins`` (an entry point names
  a module defining ``PLUGIN``, or a :class:`Plugin` itself).

:func:`ensure_loaded` loads both, once per process; :func:`repatt_ros.core.params.load_params`
calls it, so no process forgets.  A variant's name, a layout's name and a section's name
may not be a built-in's or another plugin's (:class:`PluginError`, one line naming the file).
A plugin's hooks compile with the engine's kernels, in the process, uncached
(:func:`repatt_ros.core.policy.step_function`); a hook numba cannot compile is named with
its file (:func:`compile_errors_named`).
"""
from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass, field
import hashlib
import os
from pathlib import Path
import re
import sys
from typing import Any, Callable, Iterator, Mapping

from repatt_ros.core.extension import Extension, NoMemory
from repatt_ros.core.spec import ParamError, Spec
from repatt_ros.core.variants import register_variant, unregister_variant, Variant, VARIANTS

#: the environment variable of the plugin paths a process and its children load
ENV = "REPATT_PLUGINS"
#: the entry-point group of installed plugins
ENTRY_POINT_GROUP = "repatt_ros.plugins"
#: the built-in variants' names (a plugin may not take one)
BUILTIN_VARIANTS = frozenset(VARIANTS)
#: the built-in layouts' names (a plugin may not take one): the schema's own choices of
#: ``world.distribution``, filled by :mod:`repatt_ros.core.params` when it loads (this module
#: is below it and cannot read them)
BUILTIN_LAYOUTS: set[str] = set()


class PluginError(ParamError):
    """A plugin cannot be used; the message (one line) names its file and the problem."""


@dataclass(frozen=True)
class Plugin:
    """What a plugin adds: variants, layouts and params sections, each by name.

    ``variants``: name -> :class:`repatt_ros.core.variants.Variant`; ``layouts``: name ->
    ``sim_world.layouts.Layout``; ``sections``: params section -> key -> ``Spec`` (each with
    ``default=``), the options of its variants and layouts (``--set memory.arrive_radius=1``).
    """

    variants: Mapping[str, Variant] = field(default_factory=dict)
    layouts: Mapping[str, Any] = field(default_factory=dict)
    sections: Mapping[str, Mapping[str, Spec]] = field(default_factory=dict)
    description: str = ""


@dataclass(frozen=True)
class Loaded:
    """A loaded plugin: where it came from (a resolved path, or ``entry point NAME``), its sha256."""

    source: str
    sha256: str
    plugin: Plugin

    def record(self) -> dict:
        """Return what a results row or run record keeps of it (to recompute the row)."""
        return {"path": self.source, "sha256": self.sha256}


#: source -> Loaded, in load order
LOADED: dict[str, Loaded] = {}
#: section name -> (its keys, the plugin's source): :mod:`repatt_ros.core.params` adds them
SECTIONS: dict[str, tuple[Mapping[str, Spec], str]] = {}
#: layout name -> (Layout, source); sim_world.layouts registers them (:func:`on_layout`)
LAYOUTS: dict[str, tuple[Any, str]] = {}
_LAYOUT_LISTENERS: list[Callable[[str, Any], None]] = []
_OWNER: dict[tuple[str, str], str] = {}      # (kind, name) -> source
_SOURCE_OF_MEMORY: dict[type, str] = {}
_ENTRY_POINTS_DONE = False


def on_layout(listener: Callable[[str, Any], None]) -> None:
    """Call ``listener(name, layout)`` for every plugin layout, those loaded so far included."""
    _LAYOUT_LISTENERS.append(listener)
    for name, (layout, _) in LAYOUTS.items():
        listener(name, layout)


def _claim(kind: str, name: str, source: str, builtin: bool) -> None:
    if not isinstance(name, str) or not re.fullmatch(r"[a-z][a-z0-9_]*", name):
        raise PluginError(f"plugin {source}: {kind} name {name!r} is not a lower-case name "
                          "(letters, digits, _)")
    if builtin:
        raise PluginError(f"plugin {source}: {kind} {name!r} clashes with a built-in {kind}; "
                          "give it a name of its own")
    owner = _OWNER.get((kind, name))
    if owner is not None and owner != source:
        raise PluginError(f"plugin {source}: {kind} {name!r} is already defined by plugin {owner}")


def _install(plugin: Any, source: str, sha: str) -> Loaded:
    if not isinstance(plugin, Plugin):
        raise PluginError(f"plugin {source}: PLUGIN must be a repatt_ros.core.plugins.Plugin, "
                          f"got {type(plugin).__name__}")
    for name, variant in plugin.variants.items():
        _claim("variant", name, source, name in BUILTIN_VARIANTS)
        if not isinstance(variant, Variant):
            raise PluginError(f"plugin {source}: variant {name!r} must be a Variant, got "
                              f"{type(variant).__name__}")
        ext = variant.extension
        if ext is not None:
            if not isinstance(ext, Extension):
                raise PluginError(f"plugin {source}: variant {name!r}: extension must be an Extension")
            if ext.memory_type is NoMemory or not (isinstance(ext.memory_type, type)
                                                   and issubclass(ext.memory_type, tuple)):
                raise PluginError(f"plugin {source}: variant {name!r}: memory_type must be a NamedTuple "
                                  "class of its own")
        if variant.section is not None and variant.section not in plugin.sections:
            raise PluginError(f"plugin {source}: variant {name!r} names section {variant.section!r}, "
                              "which PLUGIN.sections does not define")
    for name in plugin.layouts:
        _claim("layout", name, source, name in BUILTIN_LAYOUTS)
    for name, keys in plugin.sections.items():
        _claim("section", name, source, False)
        if not isinstance(keys, Mapping):
            raise PluginError(f"plugin {source}: section {name!r} must map keys to Spec")
    for name, variant in plugin.variants.items():
        _OWNER[("variant", name)] = source
        if variant.extension is not None:
            _SOURCE_OF_MEMORY[variant.extension.memory_type] = source
        register_variant(name, variant)
    for name, keys in plugin.sections.items():
        _OWNER[("section", name)] = source
        SECTIONS[name] = (dict(keys), source)
    for name, layout in plugin.layouts.items():
        _OWNER[("layout", name)] = source
        LAYOUTS[name] = (layout, source)
        for listener in _LAYOUT_LISTENERS:
            try:
                listener(name, layout)
            except (TypeError, ValueError) as exc:     # the layouts' registry refuses it
                raise PluginError(f"plugin {source}: {exc}") from None
    loaded = Loaded(source, sha, plugin)
    LOADED[source] = loaded
    return loaded


_UNLOAD_LISTENERS: list[Callable[[str, str], None]] = []


def on_unload(listener: Callable[[str, str], None]) -> None:
    """Call ``listener(kind, name)`` (variant, layout or section) for each thing :func:`unload` drops."""
    _UNLOAD_LISTENERS.append(listener)


def unload(source: str) -> None:
    """Remove what the plugin loaded from ``source`` registered (a test's temporary plugin)."""
    loaded = LOADED.pop(source, None)
    if loaded is None:
        return
    for (kind, name), owner in list(_OWNER.items()):
        if owner != source:
            continue
        del _OWNER[(kind, name)]
        if kind == "variant":
            unregister_variant(name)
        elif kind == "section":
            SECTIONS.pop(name, None)
        else:
            LAYOUTS.pop(name, None)
        for listener in _UNLOAD_LISTENERS:
            listener(kind, name)
    have = [p for p in env_paths() if p != source]
    if have:
        os.environ[ENV] = os.pathsep.join(have)
    else:
        os.environ.pop(ENV, None)


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def load_plugin(path: str | os.PathLike) -> Loaded:
    """Import the plugin file ``path`` and register what its ``PLUGIN`` defines (once per file).

    PluginError (one line naming the file) when the file is missing, does not import, has
    no ``PLUGIN``, or a name clashes with a built-in's or another plugin's.
    """
    import importlib.util  # lazy: only when a plugin is loaded
    p = Path(path).expanduser().resolve()
    source = str(p)
    if source in LOADED:
        return LOADED[source]
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise PluginError(f"plugin {path}: cannot read it ({exc.strerror or exc})") from None
    sha = hashlib.sha256(data).hexdigest()
    modname = "repatt_plugin_" + re.sub(r"\W", "_", p.stem) + "_" + sha[:8]
    spec = importlib.util.spec_from_file_location(modname, p)
    if spec is None or spec.loader is None:
        raise PluginError(f"plugin {path}: not a Python file")
    module = importlib.util.module_from_spec(spec)
    sys.modules[modname] = module   # classes and functions of the plugin resolve by module name
    try:
        spec.loader.exec_module(module)
    except Exception as exc:  # noqa: BLE001 - any error of a user's file is reported in one line
        sys.modules.pop(modname, None)
        raise PluginError(f"plugin {path}: does not import: {_one_line(exc)}") from None
    if not hasattr(module, "PLUGIN"):
        raise PluginError(f"plugin {path}: defines no PLUGIN (PLUGIN = Plugin(variants=..., layouts=...))")
    return _install(module.PLUGIN, source, sha)


def _metadata_stamp() -> list:
    """Return what the installed packages' entry points depend on: per ``sys.path`` folder, its dist-infos.

    ``[folder, [[dist-info name, mtime of its entry_points.txt or 0], ...]]`` for every folder of
    ``sys.path``: an install, an uninstall or an edited entry_points.txt changes it.  About
    2 ms for 170 packages, against about 115 ms for ``importlib.metadata.entry_points()``.
    """
    out = []
    for folder in sys.path:
        try:
            with os.scandir(folder or ".") as entries:
                infos = sorted(e.name for e in entries if e.name.endswith((".dist-info", ".egg-info")))
        except OSError:
            continue
        stamps = []
        for name in infos:
            try:
                stamps.append([name, os.stat(os.path.join(folder or ".", name,
                                                          "entry_points.txt")).st_mtime_ns])
            except OSError:
                stamps.append([name, 0])
        out.append([folder, stamps])
    return out


def _entry_point_specs() -> list[tuple[str, str, str]]:
    """Return ``(name, value, distribution)`` of the group's entry points, kept per :func:`_metadata_stamp`.

    The answer is kept in ``$XDG_CACHE_HOME/repatt_ros/entry_points.json`` (or
    ``~/.cache/...``); a cache that cannot be read or written is passed over.
    """
    import json  # lazy: only at the first parameter loading
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    cache = base / "repatt_ros" / "entry_points.json"
    stamp = _metadata_stamp()
    try:
        data = json.loads(cache.read_text())
        if data.get("stamp") == stamp and data.get("group") == ENTRY_POINT_GROUP:
            return [tuple(e) for e in data["entry_points"]]
    except (OSError, ValueError, AttributeError, TypeError):
        pass
    from importlib.metadata import entry_points  # lazy: only when the installed packages changed
    found = []
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        dist = getattr(ep, "dist", None)
        found.append((ep.name, ep.value, f"{dist.name} {dist.version}" if dist is not None else ""))
    try:
        cache.parent.mkdir(parents=True, exist_ok=True)
        tmp = cache.with_name(f"{cache.name}.{os.getpid()}.tmp")
        tmp.write_text(json.dumps({"group": ENTRY_POINT_GROUP, "stamp": stamp, "entry_points": found}))
        os.replace(tmp, cache)
    except OSError:
        pass
    return found


def _load_entry_points() -> None:
    global _ENTRY_POINTS_DONE
    if _ENTRY_POINTS_DONE:
        return
    _ENTRY_POINTS_DONE = True
    for name, value, version in _entry_point_specs():
        source = f"entry point {name} ({value})"
        if source in LOADED:
            continue
        from importlib.metadata import EntryPoint  # lazy: only with an installed plugin
        try:
            obj = EntryPoint(name, value, ENTRY_POINT_GROUP).load()
        except Exception as exc:  # noqa: BLE001 - an installed plugin's error, in one line
            raise PluginError(f"plugin {source}: does not import: {_one_line(exc)}") from None
        _install(getattr(obj, "PLUGIN", obj), source, version)


def env_paths() -> list[str]:
    """Return the plugin paths of ``$REPATT_PLUGINS`` (``os.pathsep`` between them)."""
    return [p for p in os.environ.get(ENV, "").split(os.pathsep) if p]


def ensure_loaded() -> None:
    """Load the plugins of ``$REPATT_PLUGINS`` and of the entry-point group (once each)."""
    for path in env_paths():
        if str(Path(path).expanduser().resolve()) not in LOADED:
            load_plugin(path)
    _load_entry_points()


def use_plugins(paths) -> list[Loaded]:
    """Load the plugin files ``paths`` and add them to ``$REPATT_PLUGINS`` (for this process's children)."""
    out = [load_plugin(p) for p in paths]
    have = env_paths()
    for loaded in out:
        if loaded.source not in have:
            have.append(loaded.source)
    if have:
        os.environ[ENV] = os.pathsep.join(have)
    return out


def records() -> list[dict]:
    """Return the loaded plugins as ``{"path", "sha256"}`` records, in load order."""
    return [loaded.record() for loaded in LOADED.values()]


@contextmanager
def compile_errors_named(ext) -> Iterator[None]:
    """Turn numba's error compiling a plugin variant's hooks into a one-line PluginError naming its file.

    ``ext``: the run's ``ControllerState.ext``; a built-in run passes errors through.
    """
    source = _SOURCE_OF_MEMORY.get(type(ext.memory))
    if source is None:
        yield
        return
    try:
        yield
    except Exception as exc:  # noqa: BLE001 - numba's errors have no one base class outside numba
        if type(exc).__module__.split(".")[0] != "numba":
            raise
        first = next((ln.strip() for ln in str(exc).splitlines() if ln.strip()), type(exc).__name__)
        raise PluginError(f"plugin {source}: its hooks do not compile with numba: {first}") from None
