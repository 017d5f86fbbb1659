"""Plugins: a variant with state and hooks, and its parameters, from a file outside the package.

``examples/plugins/memory.py`` is the worked example (docs/extending.md): the engine and the
reference world agree on it step for step; its decisions on a crafted sequence are checked by
hand; a plugin that draws from its own stream leaves the built-in draws alone; bad plugins are
one line and exit status 2.
"""
import json
import math
import os
from pathlib import Path
import subprocess
import sys

import numpy as np
import pytest

from helpers import assert_engine_matches_reference, small
from repatt_ros.core import plugins
from repatt_ros.core.options import ACQUIRING, HOMING, SEARCHING
from repatt_ros.core.params import load_params, ParamError

ROOT = Path(__file__).resolve().parents[2]
MEMORY = ROOT / "examples" / "plugins" / "memory.py"


@pytest.fixture
def memory():
    """Load the memory plugin for one test; unload it after."""
    loaded = plugins.use_plugins([MEMORY])[0]
    yield loaded
    plugins.unload(loaded.source)


def test_memory_runs_step_for_step_in_the_engine_and_the_reference_world(memory):
    p = small(controller__variant="memory", signal__comm="noisy_sound", signal__queue=5)
    assert_engine_matches_reference(p, seed=3, steps=3000)


def test_memory_goes_back_in_the_engine_and_changes_the_run(memory):
    from sim_world.engine.simulation import Simulation
    p = small(controller__variant="memory")
    sim = Simulation(p, seed=4)
    went_back = 0
    for k in range(1, 81):
        sim.advance_to(k * 2.0)
        went_back += int(sim.state.ext.memory.returning.sum())
    assert went_back > 0                              # some robot drove back to its site
    ref = Simulation(small(controller__variant="rep_att"), seed=4)
    ref.advance_to(160.0)
    assert not np.array_equal(ref.world.px, sim.world.px)


def _one_robot(params):
    from repatt_ros.core.policy import make_command, make_controller_state, make_observation, step_function
    from repatt_ros.core.variants import ext_state_for
    core = params.core()
    s = make_controller_state(1, core.queue, ext_state_for(params, 1, 0))
    return core, s, make_observation(1), make_command(1), step_function(s.ext)


def test_memory_decisions_on_a_crafted_sequence(memory):
    """Pick-up finished at (5, 0); deposit at the nest; then it drives back to (5, 0) and searches there."""
    params = load_params(overrides=["controller.variant=memory", "memory.arrive_radius=0.5",
                                    "controller.processing_time=0.05"])
    core, s, obs, cmd, step = _one_robot(params)
    rng = np.random.default_rng(0)
    obs.x[0], obs.y[0], obs.heading[0] = 5.0, 0.0, 0.0
    obs.n_seen[0], obs.target_x[0], obs.target_y[0] = 1, 5.1, 0.0
    step(s, obs, cmd, core, rng)                      # touching it: pick-up request
    assert cmd.pickup[0] and s.mode[0] == ACQUIRING
    obs.processing[0], obs.n_seen[0] = True, 0
    for _ in range(core.processing_steps):
        step(s, obs, cmd, core, rng)
    assert cmd.finish_pickup[0]
    m = s.ext.memory
    assert (m.site_x[0], m.site_y[0], bool(m.has_site[0])) == (5.0, 0.0, True)
    obs.processing[0], obs.carried[0] = False, 1
    obs.x[0], obs.y[0] = 0.0, 0.0                     # at the nest: deposit
    s.mode[0] = HOMING
    step(s, obs, cmd, core, rng)
    assert cmd.deposit[0] and bool(s.ext.memory.returning[0])
    obs.carried[0] = 0
    obs.heading[0] = math.pi / 2                      # facing +y: the site is at bearing 0
    step(s, obs, cmd, core, rng)                      # homing with nothing: searching, hook turns to the site
    assert s.mode[0] == SEARCHING
    assert cmd.linear[0] == 0.0 and cmd.angular[0] == -core.turn_rate and math.isnan(cmd.turn_probability[0])
    obs.heading[0] = 0.0
    step(s, obs, cmd, core, rng)                      # facing it: drive, no random-walk decision
    assert cmd.linear[0] == core.speed and cmd.angular[0] == 0.0 and math.isnan(cmd.turn_probability[0])
    obs.x[0] = 4.6                                    # within 0.5 m: Rep-Att's walk again
    step(s, obs, cmd, core, rng)
    assert not s.ext.memory.returning[0] and not math.isnan(cmd.turn_probability[0])


DRAWING = """
from typing import NamedTuple
import numpy as np
from repatt_ros.core.extension import Extension
from repatt_ros.core.jit import njit
from repatt_ros.core.plugins import Plugin
from repatt_ros.core.streams import rng_at
from repatt_ros.core.variants import Variant, VariantFlags


class Draws(NamedTuple):
    total: np.ndarray


@njit(cache=False)
def search(ext, i, x, y, heading, rotating, goal, p):
    ext.memory.total[i] += rng_at(ext.rng, i).random()    # draws, never drives
    return False, 0.0, 0.0, rotating, goal


PLUGIN = Plugin(variants={"drawing_rep_att": Variant(
    VariantFlags(True, True, False), "Rep-Att plus draws of its own",
    extension=Extension(Draws, lambda n: Draws(np.zeros(n)), search=search, draws=True))})
"""


def test_a_plugin_that_draws_has_a_stream_of_its_own(tmp_path):
    """Its hook draws at every searching step, yet the run is Rep-Att's bit for bit."""
    from sim_world.engine.simulation import Simulation
    path = tmp_path / "drawing.py"
    path.write_text(DRAWING)
    loaded = plugins.use_plugins([path])[0]
    try:
        a = Simulation(small(controller__variant="drawing_rep_att"), seed=5)
        b = Simulation(small(controller__variant="rep_att"), seed=5)
        a.advance_to(60.0)
        b.advance_to(60.0)
        assert a.state.ext.memory.total.sum() > 10.0    # it did draw
        for field in ("px", "py", "heading", "carried"):
            assert np.array_equal(getattr(a.world, field), getattr(b.world, field))
    finally:
        plugins.unload(loaded.source)


def test_the_plugin_section_is_validated_and_keeps_built_in_hashes(memory):
    from repatt_ros.tools.experiments.definitions import config_hash
    assert load_params(overrides=["memory.arrive_radius=2"]).memory.arrive_radius == 2.0
    with pytest.raises(ParamError, match=r"memory.arrive_radius: -1.0 is out of range"):
        load_params(overrides=["memory.arrive_radius=-1"])
    with_plugin = config_hash(load_params())
    plugins.unload(memory.source)
    assert config_hash(load_params()) == with_plugin
    plugins.use_plugins([MEMORY])


def _sim(*args, env=None):
    return subprocess.run([sys.executable, "-m", "sim_world.cli", *args], capture_output=True, text=True,
                          timeout=600, cwd=ROOT, env={**os.environ, **(env or {})})


BAD = {
    "syntax": ("def broken(:\n", "does not import: SyntaxError"),
    "no_plugin": ("X = 1\n", "defines no PLUGIN"),
    "clash": ("from repatt_ros.core.plugins import Plugin\n"
              "from repatt_ros.core.variants import Variant, VariantFlags\n"
              "PLUGIN = Plugin(variants={'rep_att': Variant(VariantFlags(True, True, False), 'mine')})\n",
              "variant 'rep_att' clashes with a built-in variant"),
    "hook": (DRAWING.replace("ext.memory.total[i] += rng_at(ext.rng, i).random()",
                             "ext.memory.total[i] += ext.no_such_field"),
             "its hooks do not compile with numba"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_a_bad_plugin_is_one_line_naming_its_file_exit_2(tmp_path, case):
    text, words = BAD[case]
    path = tmp_path / f"{case}.py"
    path.write_text(text)
    variant = ["--variant", "drawing_rep_att"] if case == "hook" else []
    proc = _sim("--plugin", str(path), *variant, "--robots", "2", "--targets", "2", "--time-cap", "5",
                "--quiet")
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2, proc.stderr
    assert lines[-1].startswith("repatt-sim: error: plugin ") and str(path) in lines[-1], lines
    assert words in lines[-1]
    assert "Traceback" not in proc.stderr


def test_a_missing_plugin_file_and_an_unknown_variant_are_one_line():
    proc = _sim("--plugin", "no/such/plugin.py")
    assert proc.returncode == 2 and proc.stderr.strip() == (
        "repatt-sim: error: plugin no/such/plugin.py: cannot read it (No such file or directory)")
    proc = _sim("--variant", "memory")                # not loaded: the registry's names
    assert proc.returncode == 2 and "invalid choice: 'memory'" in proc.stderr


def test_repatt_sim_runs_the_plugin_variant_and_its_children_inherit_it():
    proc = _sim("--plugin", str(MEMORY), "--variant", "memory", "--set", "memory.arrive_radius=1",
                "--robots", "4", "--targets", "10", "--world-size", "10", "--time-cap", "60", "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["variant"] == "memory" and out["delivered"] > 0
    assert "a plugin's: in each process, not cached" in proc.stderr


ENTRY_POINT_PLUGIN = """
from repatt_ros.core.plugins import Plugin
from repatt_ros.core.variants import Variant, VariantFlags
PLUGIN = Plugin(variants={"installed_walk": Variant(VariantFlags(False, False, False), "installed")})
"""


def test_an_installed_package_adds_a_variant_by_its_entry_point(tmp_path):
    (tmp_path / "my_repatt_plugin.py").write_text(ENTRY_POINT_PLUGIN)
    info = tmp_path / "my_repatt_plugin-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: my-repatt-plugin\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[repatt_ros.plugins]\nwalk = my_repatt_plugin\n")
    proc = _sim("--variant", "installed_walk", "--robots", "2", "--targets", "4", "--world-size", "10",
                "--time-cap", "5", "--json", env={"PYTHONPATH": f"{tmp_path}{os.pathsep}{ROOT}"})
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["variant"] == "installed_walk"


def test_a_variant_of_flags_only_is_one_entry_in_one_file():
    from repatt_ros.core.params import SCHEMA
    from repatt_ros.core.variants import VARIANTS
    from sim_world.engine.simulation import Simulation
    loaded = plugins.use_plugins([ROOT / "examples" / "plugins" / "loud_rep_att.py"])[0]
    try:
        p = small(controller__variant="loud_rep_att")
        core = p.core()
        assert (core.repel, core.attract, core.repeller) == (True, True, True)
        sim = Simulation(p, seed=1)
        sim.advance_to(30.0)
        assert sim.cmd.speaker[:, 0].all()           # every robot broadcasts repulsion, in every state
    finally:
        plugins.unload(loaded.source)
    assert "loud_rep_att" not in VARIANTS and "loud_rep_att" not in SCHEMA["controller"]["variant"].choices


def test_the_entry_points_are_scanned_again_only_when_the_installed_packages_change(tmp_path, monkeypatch):
    import importlib.metadata
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    calls = []
    real = importlib.metadata.entry_points
    monkeypatch.setattr(importlib.metadata, "entry_points", lambda **kw: calls.append(kw) or real(**kw))
    site = tmp_path / "site"
    site.mkdir()
    monkeypatch.syspath_prepend(str(site))
    assert plugins._entry_point_specs() == [] and len(calls) == 1
    assert plugins._entry_point_specs() == [] and len(calls) == 1          # from the cache
    info = site / "mine-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: mine\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[repatt_ros.plugins]\nwalk = my_repatt_plugin\n")
    assert plugins._entry_point_specs() == [("walk", "my_repatt_plugin", "mine 0.1")] and len(calls) == 2
