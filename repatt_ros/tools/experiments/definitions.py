"""Experiment definitions: one YAML file per experiment under ``config/experiments/``.

A definition names its cells as the product of *axes*; each level of an axis is a
set of parameter overrides (``section.key: value``)::

    name: exp1_idealised
    repetitions: 30
    base_seed: 1000
    time_cap: 5000            # s, written to run.time_cap
    base: {signal.comm: ideal}     # overrides of every cell
    axes:
      distribution: {one_cluster: {world.distribution: one_cluster}, ...}
      algorithm:    {random_walk: {controller.variant: random_walk}, ...}
    reference: random_walk     # the algorithm level results are normalised by
    idealized: true            # report eq 6 beside the simulated algorithms

An axis may also be a list of values of one parameter: ``world.size: [50, 100]``
(levels named by the value).  A cell's key is ``axis=level`` joined by ``|``.
``exclude`` drops cells from the product: a list of ``{axis: level or [levels]}``
mappings, a cell matching every axis of one entry is left out (e.g. Random Walk under
choices that act on the signals only, which it never hears)::

    exclude:
      - {algorithm: random_walk, choice: [sliding_filter, adjacent_filter]}

A name of :data:`ALIASES` loads the definition it stands for (its name, its folder).

``platform: engine | ros`` (default ``engine``) says where the runs run (the fast engine
or the ROS 2 + pybullet stack: :mod:`repatt_ros.tools.experiments.platforms`); an axis
``platform: [engine, ros]`` runs every other cell on both (its levels set no parameter),
and ``repatt-experiments run NAME --platform ros`` runs a definition on one platform
(:meth:`Experiment.on_platform`).

Seeds derive from (base_seed, cell key, repetition) through numpy's SeedSequence
(:func:`run_seed`; axes named in ``common_seeds_over`` are left out of the key, so
their levels run on common random numbers), so any single row is recomputed exactly by
``repatt-sim --seed SEED --set ...`` with the cell's overrides
(``repatt-experiments command NAME --cell KEY --rep R`` prints that line).
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
import hashlib
import itertools
import json
from pathlib import Path
import zlib

import numpy as np
import yaml

from repatt_ros.core.params import (BUILTIN_SECTIONS, config_dir, load_params, ParamError, Params,
                                    resolve_key, SCHEMA, UNSET, yaml_error_line)
from repatt_ros.core.plugins import use_plugins

_TOP_KEYS = {"plugins", "name", "description", "repetitions", "base_seed", "time_cap", "base", "axes",
             "reference", "idealized", "figure", "compare", "metrics", "common_seeds_over", "exclude",
             "platform", "report"}
#: report kinds a definition may ask for (``report:``): the T90 tables and bars (default), the
#: distance bands (also chosen by ``metrics: [bands]``), the distributions of T per level
REPORTS = ("cells", "bands", "distributions")
METRICS = ("bands",)   # extra measures a definition may ask for
#: where a cell's runs run: the fast engine or the ROS 2 + pybullet stack
#: (:mod:`repatt_ros.tools.experiments.platforms` runs them)
PLATFORMS = ("engine", "ros")
#: old experiment name -> the definition it now is (``repatt-experiments run exp6_choices``
#: runs ``sens_choices`` into reports/sens_choices)
ALIASES = {"exp6_choices": "sens_choices"}


def check_platform(name: str, source: str = "--platform") -> str:
    """Return ``name`` if it is one of :data:`PLATFORMS`; ValueError naming it otherwise."""
    if name not in PLATFORMS:
        raise ValueError(f"{source}: unknown platform {name!r}; allowed: {', '.join(PLATFORMS)}")
    return name


@dataclass(frozen=True)
class Cell:
    """One cell: a level of every axis and the overrides they add up to."""

    key: str                      # "distribution=two_clusters|algorithm=rep_att"
    levels: dict                  # axis -> level name
    overrides: dict               # section.key -> value (base, then each axis in order)


@dataclass
class Experiment:
    name: str
    description: str
    repetitions: int
    base_seed: int
    time_cap: float
    base: dict
    axes: dict                    # axis -> {level: overrides}
    reference: str | None = None
    idealized: bool = False
    figure: str = "bars"
    compare: list = field(default_factory=list)
    metrics: list = field(default_factory=list)
    common_seeds_over: list = field(default_factory=list)
    exclude: list = field(default_factory=list)   # [{axis: [levels]}], cells left out
    path: Path | None = None
    platform: str = "engine"      # where a cell without a platform axis runs
    report: str = "cells"         # the report kind (REPORTS)
    only_platform: str | None = None   # --platform on a definition with a platform axis
    plugins: list = field(default_factory=list)   # [(path as written, sha256)], loaded with the definition

    def plugins_text(self) -> str:
        """Return the ``plugins`` column of a row: ``path@sha256`` of each plugin file, ``;`` between."""
        return ";".join(f"{path}@{sha}" for path, sha in self.plugins)

    def platform_of(self, cell: "Cell") -> str:
        """Return where ``cell`` runs: its ``platform`` level, else the definition's platform."""
        return cell.levels.get("platform", self.platform)

    def on_platform(self, platform: str) -> "Experiment":
        """Return this definition run on ``platform`` only (``--platform``).

        With a platform axis, the cells of the other platforms are left out (their seeds
        stay as they are); without one, every cell runs on ``platform``.
        """
        check_platform(platform)
        if "platform" in self.axes:
            if platform not in self.axes["platform"]:
                raise ParamError(f"{self.name}: no cell runs on {platform!r} (its platform axis: "
                                 f"{', '.join(self.axes['platform'])})")
            return replace(self, only_platform=platform)
        return replace(self, platform=platform)

    def band_columns(self) -> list[str]:
        """Columns of the time fractions per distance band (metric ``bands``), e.g. ``time_lt_0.5``."""
        if "bands" not in self.metrics:
            return []
        return band_names(self.band_edges())

    def band_edges(self) -> list[float]:
        """Return the distance bands' edges (m, ``run.band_edges`` of the first cell)."""
        return list(self.params(self.cells()[0]).run.band_edges)

    def cells(self) -> list[Cell]:
        names = list(self.axes)
        out = []
        for combo in itertools.product(*(list(self.axes[a].items()) for a in names)):
            overrides = dict(self.base)
            overrides["run.time_cap"] = self.time_cap
            levels = {}
            for axis, (level, ov) in zip(names, combo):
                levels[axis] = level
                overrides.update(ov)
            if any(all(levels[a] in lv for a, lv in entry.items()) for entry in self.exclude):
                continue
            if self.only_platform is not None and levels.get("platform") != self.only_platform:
                continue
            key = "|".join(f"{a}={levels[a]}" for a in names)
            out.append(Cell(key, levels, overrides))
        return out

    def params(self, cell: Cell) -> Params:
        return load_params(overrides=cell.overrides)

    def seed_key(self, cell: Cell) -> str:
        """Return the part of a cell's key its seeds derive from.

        Axes listed in ``common_seeds_over`` are left out, so their levels share
        seeds (common random numbers: a level that changes nothing gives identical runs).
        """
        return "|".join(f"{a}={cell.levels[a]}" for a in self.axes if a not in self.common_seeds_over)

    def seed(self, cell: Cell, rep: int) -> int:
        return run_seed(self.base_seed, self.seed_key(cell), rep)

    def runs(self, reps: int | None = None):
        """(cell, repetition, seed) for every run, in a fixed order."""
        reps = self.repetitions if reps is None else reps
        for cell in self.cells():
            for rep in range(reps):
                yield cell, rep, self.seed(cell, rep)


def run_seed(base_seed: int, cell_key: str, rep: int) -> int:
    """Seed of one run: SeedSequence([base_seed, crc32(cell key), rep]) -> 63-bit int."""
    ss = np.random.SeedSequence([int(base_seed), zlib.crc32(cell_key.encode()), int(rep)])
    return int(ss.generate_state(2, dtype=np.uint32) @ np.array([1 << 31, 1], dtype=np.uint64)
               % (1 << 63))


def band_names(edges) -> list[str]:
    """``[0.5, 1, 2]`` -> ``time_lt_0.5, time_0.5_1, time_1_2, time_gt_2``."""
    e = [f"{float(x):g}" for x in edges]
    return ([f"time_lt_{e[0]}"] + [f"time_{a}_{b}" for a, b in zip(e, e[1:])] + [f"time_gt_{e[-1]}"])


#: Sections left out of :func:`config_hash`: the pybullet world's own (the fast engine never
#: reads it) and the tools' defaults (colours, repatt-swarm), which change no run.
UNHASHED_SECTIONS = frozenset({"bullet", "display"})


def config_hash(params: Params) -> str:
    """Return a short hash of every parameter of a run.

    Left out: the seed, :data:`UNHASHED_SECTIONS` and every key at the neutral value its
    schema entry declares (``Spec(neutral=...)``: a key added after results were committed,
    at the behaviour from before it; any other value enters the hash).
    """
    d = {sec: v for sec, v in params.as_dict().items() if sec not in UNHASHED_SECTIONS}
    d["run"] = {k: v for k, v in d["run"].items() if k != "seed"}
    for sec, spec in SCHEMA.items():
        for name, entry in spec.items():
            if entry.neutral is not UNSET and sec in d and d[sec].get(name, entry.neutral) == entry.neutral:
                d[sec].pop(name, None)
    d = {sec: v for sec, v in d.items() if v or sec in BUILTIN_SECTIONS}   # a plugin's, all at its defaults
    return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:12]


def experiments_dir() -> Path:
    return config_dir() / "experiments"


def available() -> list[str]:
    return sorted(p.stem for p in experiments_dir().glob("*.yaml"))


#: Columns of a results table named otherwise than their parameter: a list axis may use
#: either name (``world_size: [50, 100]`` is ``world.size: [50, 100]``, its column stays
#: ``world_size``).  Every other column is a parameter's short name (``robots``, ``queue``).
COLUMN_PARAMS = {"world_size": "world.size"}


def _normalise_axis(name, spec, source):
    if name == "platform":                 # levels name where a cell runs; they set no parameter
        levels = [str(v) for v in (spec if isinstance(spec, list) else [spec])]
        bad = [v for v in levels if v not in PLATFORMS]
        if bad or not levels:
            raise ParamError(f"{source}: axis 'platform' levels must be among {', '.join(PLATFORMS)}"
                             f" (got {', '.join(bad) or 'none'})")
        return {v: {} for v in levels}
    if isinstance(spec, list):
        key = COLUMN_PARAMS.get(name, name)
        try:
            resolve_key(key)
        except ParamError as exc:
            raise ParamError(f"{source}: axis {name!r} is not a parameter: {exc}") from None
        return {str(v): {key: v} for v in spec}
    if isinstance(spec, dict):
        out = {}
        for level, ov in spec.items():
            if ov is None:
                ov = {}
            if not isinstance(ov, dict):
                raise ParamError(f"{source}: axis {name!r} level {level!r} must map keys to values")
            out[str(level)] = dict(ov)
        return out
    raise ParamError(f"{source}: axis {name!r} must be a list of values or a mapping of levels")


def _normalise_exclude(spec, axes, source):
    """``exclude`` entries as ``[{axis: [level names]}]``, every axis and level checked."""
    if not isinstance(spec, list):
        raise ParamError(f"{source}: exclude must be a list of {{axis: level or [levels]}} mappings")
    out = []
    for entry in spec:
        if not isinstance(entry, dict) or not entry:
            raise ParamError(f"{source}: exclude entry {entry!r} must map axes to levels")
        norm = {}
        for axis, levels in entry.items():
            levels = [str(v) for v in (levels if isinstance(levels, list) else [levels])]
            if axis not in axes:
                raise ParamError(f"{source}: exclude names unknown axis {axis!r}")
            stray = [v for v in levels if v not in axes[axis]]
            if stray:
                raise ParamError(f"{source}: exclude names unknown levels of {axis!r}: "
                                 f"{', '.join(stray)}")
            norm[axis] = levels
        out.append(norm)
    return out


def _load_plugins(spec, path: Path) -> list[tuple[str, str]]:
    """Load a definition's ``plugins: [file, ...]`` (paths relative to the definition); their records.

    The workers and ROS runs it starts load them too (``$REPATT_PLUGINS``).
    """
    if spec is None:
        return []
    items = spec if isinstance(spec, list) else [spec]
    if not all(isinstance(p, str) and p for p in items):
        raise ParamError(f"{path}: plugins must be a list of plugin files (paths), got {spec!r}")
    out = []
    for item in items:
        file = Path(item).expanduser()
        file = file if file.is_absolute() else path.parent / file
        try:
            loaded = use_plugins([file])[0]
        except ParamError as exc:
            raise ParamError(f"{path}: {exc}") from None
        out.append((item, loaded.sha256))
    return out


def load_experiment(name_or_path: str) -> Experiment:
    """Load and validate an experiment by name, an old name (:data:`ALIASES`) or path.

    A name is ``config/experiments/NAME.yaml``.
    """
    name_or_path = ALIASES.get(name_or_path, name_or_path)
    path = Path(name_or_path)
    if not path.suffix:
        path = experiments_dir() / f"{name_or_path}.yaml"
    if not path.is_file():
        raise ParamError(f"unknown experiment {name_or_path!r} (no {path}); "
                         f"available: {', '.join(available()) or 'none'}")
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as exc:
        raise ParamError(f"{path}: not valid YAML: {yaml_error_line(exc)}") from None
    unknown = set(data) - _TOP_KEYS
    if unknown:
        raise ParamError(f"{path}: unknown keys {', '.join(sorted(unknown))}; "
                         f"allowed: {', '.join(sorted(_TOP_KEYS))}")
    for key in ("name", "repetitions", "base_seed", "time_cap", "axes"):
        if key not in data:
            raise ParamError(f"{path}: missing key {key!r}")
    used = _load_plugins(data.get("plugins"), path)
    axes = {a: _normalise_axis(a, s, path) for a, s in data["axes"].items()}
    exp = Experiment(name=str(data["name"]), description=str(data.get("description", "")),
                     repetitions=int(data["repetitions"]), base_seed=int(data["base_seed"]),
                     time_cap=float(data["time_cap"]), base=dict(data.get("base") or {}), axes=axes,
                     reference=data.get("reference"), idealized=bool(data.get("idealized", False)),
                     figure=str(data.get("figure", "bars")), compare=list(data.get("compare") or []),
                     metrics=list(data.get("metrics") or []),
                     common_seeds_over=list(data.get("common_seeds_over") or []),
                     exclude=_normalise_exclude(data.get("exclude") or [], axes, path), path=path,
                     platform=str(data.get("platform", "engine")),
                     report=str(data.get("report", "bands" if "bands" in (data.get("metrics") or [])
                                         else "cells")), plugins=used)
    if exp.platform not in PLATFORMS:
        raise ParamError(f"{path}: platform {exp.platform!r} is not one of {', '.join(PLATFORMS)}")
    if exp.report not in REPORTS:
        raise ParamError(f"{path}: report {exp.report!r} is not one of {', '.join(REPORTS)}")
    stray = [a for a in exp.common_seeds_over if a not in axes]
    if stray:
        raise ParamError(f"{path}: common_seeds_over names unknown axes {', '.join(stray)}")
    bad = [m for m in exp.metrics if m not in METRICS]
    if bad:
        raise ParamError(f"{path}: unknown metrics {', '.join(bad)}; allowed: {', '.join(METRICS)}")
    if exp.repetitions < 1:
        raise ParamError(f"{path}: repetitions must be >= 1")
    if not exp.cells():
        raise ParamError(f"{path}: exclude leaves no cell")
    for cell in exp.cells():           # every cell's parameters must validate
        try:
            exp.params(cell)
        except ParamError as exc:
            raise ParamError(f"{path}: cell {cell.key}: {exc}") from None
    return exp
