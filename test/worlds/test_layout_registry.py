"""The layout registry (issue 29 item 5): a layout is a named generator with its own options.

``sim_world.layouts.LAYOUTS`` maps a name to a :class:`Layout`; the schema's
``world.distribution`` choices follow it, the committed world files are its built-ins'
output, and a registered layout with 200 targets in a world of 50 m or more gets its 50 m
reference positions, generated once and cached as a world file.
"""
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from repatt_ros.core import plugins
from repatt_ros.core.params import load_params, ParamError, SCHEMA
from repatt_ros.tools.experiments.stats.summary import ordered_levels
from sim_world import cli, layouts
from sim_world.layouts import (BUILTIN_LAYOUTS, Layout, layout_for, layout_options, LAYOUTS,
                               PAPER_DISTRIBUTIONS, register_layout, unregister_layout)
from sim_world.scenario import build_scenario

PAPER = ("one_cluster", "two_clusters", "four_clusters", "uniform", "half_cluster")


class Ring:
    """A sixth layout: targets on a ring of ``options['radius']`` (0.3 world sizes); counts its calls."""

    def __init__(self):
        self.calls = 0

    def __call__(self, rng, n, world, options):
        self.calls += 1
        radius = options.get("radius", 0.3 * world.size)
        a = 2.0 * math.pi * rng.random(n)
        r = radius + 0.5 * (rng.random(n) - 0.5)
        return np.column_stack([r * np.cos(a), r * np.sin(a)])


@pytest.fixture
def ring(monkeypatch, tmp_path):
    """Register the ``sixth_ring`` layout (world cache in tmp_path) for one test; return its generator."""
    monkeypatch.setenv(layouts.CACHE_ENV, str(tmp_path / "cache"))
    gen = Ring()
    register_layout("sixth_ring", Layout(gen, "targets on a ring"))
    yield gen
    unregister_layout("sixth_ring")


def _world(**kw):
    return load_params(overrides={f"world.{k}": v for k, v in kw.items()}).world


# --------------------------------------------------------------------------- the registry
def test_built_in_order_and_the_schema():
    assert tuple(LAYOUTS) == BUILTIN_LAYOUTS == PAPER_DISTRIBUTIONS == PAPER
    assert SCHEMA["world"]["distribution"].choices == PAPER
    assert all(v.description and "\n" not in v.description and v.section is None for v in LAYOUTS.values())
    assert layouts.DISTRIBUTIONS == PAPER


def test_the_schema_knows_the_built_ins_without_sim_world():
    """Core imports nothing of sim_world: the Spec's own choices are the built-ins, in order."""
    code = ("import sys; from repatt_ros.core.params import SCHEMA; "
            "assert not [m for m in sys.modules if m.startswith('sim_world')]; "
            "print(','.join(SCHEMA['world']['distribution'].choices))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         timeout=120)
    assert tuple(out.stdout.strip().split(",")) == BUILTIN_LAYOUTS


def test_a_registered_layout_is_a_distribution_everywhere(ring):
    assert SCHEMA["world"]["distribution"].choices == PAPER + ("sixth_ring",)
    p = load_params(overrides=["world.distribution=sixth_ring", "world.targets=40", "world.size=20"])
    scen = build_scenario(p, np.random.default_rng(0))
    assert scen.layout_source == "generated" and scen.targets.shape == (40, 2)
    assert np.hypot(*scen.targets.T) == pytest.approx(6.0, abs=0.25)
    assert ordered_levels(["sixth_ring", "uniform", "rep_att", "one_cluster"]) == [
        "rep_att", "one_cluster", "uniform", "sixth_ring"]
    assert cli.build_parser().parse_args(["--distribution", "sixth_ring"]).distribution == "sixth_ring"
    redrawn, source = layout_for(p.replace(world__redraw_layout=True).world, seed=4)
    assert source == "redrawn" and not np.array_equal(redrawn, scen.targets)


def test_unregistered_the_name_is_refused_in_one_line(ring):
    unregister_layout("sixth_ring")
    try:
        with pytest.raises(ParamError) as err:
            load_params(overrides=["world.distribution=sixth_ring"])
        assert str(err.value) == ("world.distribution: 'sixth_ring' is not allowed; expected one of "
                                  + ", ".join(PAPER))
        with pytest.raises(ValueError, match="unknown distribution 'sixth_ring'; expected one of one_cl"):
            layouts.draw_layout("sixth_ring", 3, _world(), 1)
    finally:
        register_layout("sixth_ring", Layout(ring, "again, for the fixture to remove"))


def test_the_command_line_names_the_allowed_layouts_in_one_line():
    proc = subprocess.run([sys.executable, "-m", "sim_world.cli", "--set", "world.distribution=sixth_ring"],
                          capture_output=True, text=True, timeout=120)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1 and "Traceback" not in proc.stderr
    assert "world.distribution" in lines[0] and all(d in lines[0] for d in PAPER)


@pytest.mark.parametrize("name, layout, error, match", [
    ("sixth_ring", lambda rng, n, w, o: None, TypeError, "expected a sim_world.layouts.Layout, got function"),
    ("sixth_ring", Layout("not callable", "x"), TypeError, "generate must be callable"),
    ("Ring!", Layout(Ring(), "x"), ValueError, "lower-case name"),
    ("uniform", Layout(Ring(), "x"), ValueError, "layout 'uniform' clashes with a built-in layout"),
])
def test_bad_registrations_are_refused(name, layout, error, match):
    with pytest.raises(error, match=match):
        register_layout(name, layout)
    assert tuple(LAYOUTS) == PAPER and LAYOUTS["uniform"].description.startswith("uniform")


def test_a_built_in_is_replaced_only_when_asked():
    original = LAYOUTS["uniform"]
    register_layout("uniform", Layout(Ring(), "a ring in uniform's place"), replace=True)
    try:
        assert isinstance(LAYOUTS["uniform"].generate, Ring)
        assert SCHEMA["world"]["distribution"].choices == PAPER
    finally:
        register_layout("uniform", original, replace=True)
    assert LAYOUTS["uniform"] is original


def test_a_generator_of_the_wrong_shape_is_named():
    register_layout("broken", Layout(lambda rng, n, w, o: np.zeros((n, 3)), "three columns"))
    try:
        with pytest.raises(ValueError, match=r"layout 'broken' gave targets of shape \(4, 3\)"):
            layouts.draw_layout("broken", 4, _world(), 1)
    finally:
        unregister_layout("broken")


# --------------------------------------------------------------------------- world files and the cache
@pytest.mark.parametrize("dist", PAPER)
def test_committed_world_files_are_the_generator_s_output(defaults, dist):
    """Each committed file is, byte for byte, what ``python -m sim_world.layouts --write`` writes."""
    data = layouts.world_file_data(dist, defaults.world, defaults.world.layout_seed)
    assert layouts.world_file(dist).read_text() == json.dumps(data, indent=1) + "\n"
    t, source = layout_for(defaults.replace(world__distribution=dist, world__size=100.0).world)
    assert source == f"world file {dist}.json" and t.tolist() == data["targets"]


def test_a_registered_layout_at_200_targets_is_generated_once_and_cached(ring, tmp_path):
    t50, s50 = layout_for(_world(distribution="sixth_ring"))
    assert ring.calls == 1
    files = list((tmp_path / "cache").glob("sixth_ring-*.json"))
    assert len(files) == 1 and s50 == f"50 m reference layout, world cache {files[0].name}"
    t100, s100 = layout_for(_world(distribution="sixth_ring", size=100.0))
    assert ring.calls == 1 and s100 == s50 and np.array_equal(t50, t100)    # read from the file
    # the 50 m reference world's positions, to the 6 digits a world file holds
    w50 = _world(distribution="sixth_ring")
    direct = layouts.draw_layout("sixth_ring", 200, w50, w50.layout_seed)
    assert t50.tolist() == [[round(float(x), 6), round(float(y), 6)] for x, y in direct]
    assert np.hypot(*t100.T) == pytest.approx(15.0, abs=0.25)              # 0.3 x 50 m, not 100 m
    ring.calls = 0
    other, _ = layout_for(_world(distribution="sixth_ring", layout_seed=7))
    assert ring.calls == 1 and len(list((tmp_path / "cache").glob("sixth_ring-*.json"))) == 2
    assert not np.array_equal(other, t50)
    assert not list((tmp_path / "cache").glob(".*tmp"))                     # no temporary file left


def test_a_reference_world_the_layout_cannot_fill_is_named(ring):
    with pytest.raises(ValueError, match="layout 'sixth_ring': 200 targets in a world of 100 m take the 50 m "
                                         "reference world's positions, as the committed world files do: "):
        layout_for(_world(distribution="sixth_ring", size=100.0), options={"radius": float("nan")})


def test_an_unwritable_cache_only_costs_the_regeneration(ring, tmp_path, monkeypatch):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    monkeypatch.setenv(layouts.CACHE_ENV, str(blocker / "worlds"))          # mkdir fails (root too)
    a, sa = layout_for(_world(distribution="sixth_ring"))
    b, sb = layout_for(_world(distribution="sixth_ring"))
    assert ring.calls == 2 and np.array_equal(a, b) and sa == sb


def test_a_torn_cache_file_is_written_again(ring, tmp_path):
    first, _ = layout_for(_world(distribution="sixth_ring"))
    (path,) = (tmp_path / "cache").glob("sixth_ring-*.json")
    path.write_text(path.read_text()[:100])
    again, _ = layout_for(_world(distribution="sixth_ring"))
    assert ring.calls == 2 and np.array_equal(first, again)
    assert json.loads(path.read_text())["key"]["name"] == "sixth_ring"
    layout_for(_world(distribution="sixth_ring"))
    assert ring.calls == 2


def test_the_cache_folder(monkeypatch, tmp_path):
    monkeypatch.setenv(layouts.CACHE_ENV, str(tmp_path / "w"))
    assert layouts.world_cache_dir() == tmp_path / "w"
    monkeypatch.delenv(layouts.CACHE_ENV)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert layouts.world_cache_dir() == tmp_path / "xdg" / "repatt_ros" / "worlds"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert layouts.world_cache_dir() == tmp_path / "home" / ".cache" / "repatt_ros" / "worlds"


def test_a_world_without_room_for_uniform_targets_is_an_error():
    """Not a draw that never ends: 12 m is the smallest square leaving room at the default margins."""
    with pytest.raises(ValueError, match="leaves no room for targets 2.0 m clear"):
        layouts.generate_layout("uniform", 10, 7.0, 1)
    assert layouts.generate_layout("uniform", 0, 7.0, 1).shape == (0, 2)


# --------------------------------------------------------------------------- a plugin's layout and options
PLUGIN_FILE = """
import math
import numpy as np
from repatt_ros.core.plugins import Plugin
from repatt_ros.core.spec import Spec
from sim_world.layouts import Layout


def ring(rng, n, world, options):
    a = 2.0 * math.pi * rng.random(n)
    return options["radius"] * np.column_stack([np.cos(a), np.sin(a)])


PLUGIN = Plugin(layouts={"test_ring": Layout(ring, "targets on a ring", section="test_ring")},
                sections={"test_ring": {"radius": Spec(float, "m", lo=0.0, default=4.0)}})
"""


def test_a_plugin_s_layout_gets_its_section_as_options(tmp_path, monkeypatch):
    monkeypatch.setenv(layouts.CACHE_ENV, str(tmp_path / "cache"))
    path = tmp_path / "ring_plugin.py"
    path.write_text(PLUGIN_FILE)
    loaded = plugins.load_plugin(path)
    try:
        assert "test_ring" in LAYOUTS and SCHEMA["world"]["distribution"].choices[-1] == "test_ring"
        p = load_params(overrides=["world.distribution=test_ring", "test_ring.radius=6",
                                   "world.targets=30", "world.size=20"])
        assert layout_options(p) == {"radius": 6.0} and layout_options(p, "uniform") == {}
        scen = build_scenario(p, np.random.default_rng(0))
        assert np.hypot(*scen.targets.T) == pytest.approx(6.0)
        big = load_params(overrides=["world.distribution=test_ring", "test_ring.radius=9"])
        t, source = layout_for(big.world, options=layout_options(big))
        assert "world cache test_ring-" in source and np.hypot(*t.T) == pytest.approx(9.0, abs=1e-5)
        t2, source2 = layout_for(big.world, options={"radius": 8.0})          # the options are in the key
        assert source2 != source and np.hypot(*t2.T) == pytest.approx(8.0, abs=1e-5)
    finally:
        plugins.unload(loaded.source)
    assert "test_ring" not in LAYOUTS and SCHEMA["world"]["distribution"].choices == PAPER
