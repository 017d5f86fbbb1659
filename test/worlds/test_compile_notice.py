"""The first run after an install says on stderr that it compiles (issue 33 item 4, issue 30 item 4).

A wait of 20 s to a minute with nothing on the screen looks like a hang; the line comes at
once, on stderr (``--json`` keeps stdout one JSON object), only when the kernels are not
cached, once per process.
"""
import io
import json
import os
from pathlib import Path
import subprocess
import sys

import numpy as np
import pytest

from repatt_ros.core import compile_notice, jit

ROOT = Path(__file__).resolve().parents[2]


def test_the_line_comes_only_without_a_cached_kernel_and_once(tmp_path, monkeypatch):
    monkeypatch.setattr(compile_notice, "_SAID", set())
    out = io.StringIO()
    assert compile_notice.announce("engine", "the engine's kernels", "20 s", folder=tmp_path, stream=out)
    assert out.getvalue().startswith("compiling the engine's kernels, once per install or update: about 20 s")
    assert not compile_notice.announce("engine", "the engine's kernels", "20 s", folder=tmp_path,
                                       stream=out)                  # once per process
    monkeypatch.setattr(compile_notice, "_SAID", set())
    (tmp_path / "engine_0123abcd").mkdir()
    (tmp_path / "engine_0123abcd" / "kernels.advance-10.py311.nbi").write_bytes(b"")
    (tmp_path / "core_4567").mkdir()
    assert compile_notice.cached("engine", tmp_path) and not compile_notice.cached("core", tmp_path)
    assert not compile_notice.announce("engine", "the engine's kernels", "20 s", folder=tmp_path, stream=out)


def test_the_real_cache_names_its_folders_as_the_notice_reads_them():
    """After the suite's runs the engine's kernels are cached where :func:`cached` looks."""
    if not jit.HAVE_NUMBA:
        pytest.skip("numba is not installed: nothing compiles")
    from sim_world.engine.simulation import Simulation
    from repatt_ros.core.params import load_params
    Simulation(load_params(overrides={"world.robots": 2, "world.targets": 5, "world.size": 10.0}))
    assert compile_notice.cached("engine")


@pytest.mark.skipif(not jit.HAVE_NUMBA, reason="numba is not installed: nothing compiles")
def test_a_first_run_in_an_empty_cache_says_it_compiles_on_stderr_and_json_stays_clean(tmp_path):
    env = dict(os.environ, REPATT_NUMBA_CACHE=str(tmp_path / "cache"))
    cmd = [sys.executable, "-m", "sim_world.cli", "--robots", "2", "--targets", "4", "--world-size", "8",
           "--time-cap", "5", "--json"]
    first = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT, timeout=900)
    assert first.returncode == 0, first.stderr[-2000:]
    assert json.loads(first.stdout)["sim_time"] > 0                # stdout: one JSON object
    assert first.stderr.startswith("compiling the engine's kernels, once per install or update")
    again = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT, timeout=900)
    assert again.returncode == 0 and "compiling" not in again.stderr


# --- announce_call: any one compiled function about to be called (issue 30 item 4) ------------

_TINY = """
from repatt_ros.core.jit import njit


@njit
def plus_one(x):
    return x + 1


@njit(cache=False)
def uncached(x):
    return x + 2


@njit
def with_default(x, y=None):
    return x if y is None else x + y
"""

_ASK = """
import sys
sys.path.insert(0, sys.argv[1])
from repatt_ros.core.compile_notice import will_compile
import tiny_kernel as t
def ask():
    return [will_compile(t.plus_one, (1.0,)), will_compile(t.plus_one, (1,)),
            will_compile(t.uncached, (1.0,)), will_compile(t.with_default, (1.0,)),
            will_compile(t.with_default, (1.0, 2.0))]
before = ask()
t.plus_one(1.0)
t.uncached(1.0)
t.with_default(1.0)
print(before, ask())
"""


@pytest.mark.skipif(not jit.HAVE_NUMBA, reason="numba is not installed: nothing compiles")
def test_will_compile_reads_memory_and_the_cache_index_for_exactly_those_argument_types(tmp_path):
    """A float call compiles once per cache: in a second process it is in the index; an int call is not.

    A call leaving an argument to its default is found too (the pybullet world's microphones
    call ``sense_intensities`` so: before that was handled every run said it compiled).
    """
    (tmp_path / "mod").mkdir()
    (tmp_path / "mod" / "tiny_kernel.py").write_text(_TINY)
    env = dict(os.environ, REPATT_NUMBA_CACHE=str(tmp_path / "cache"))
    runs = [subprocess.run([sys.executable, "-c", _ASK, str(tmp_path / "mod")], capture_output=True,
                           text=True, env=env, cwd=ROOT, timeout=600) for _ in range(2)]
    for r in runs:
        assert r.returncode == 0, r.stderr[-2000:]
    # first process: nothing cached; after the calls the float versions are in memory (with_default's
    # with y left to its default, typed Omitted(None) as numba types it, not with y given)
    first = "[True, True, True, True, True] [False, True, False, False, True]"
    assert runs[0].stdout.split() == first.split()
    # second process: the float versions are read from the cache's index, the int one never compiled,
    # the uncached function compiles in every process
    second = "[False, True, True, False, True] [False, True, False, False, True]"
    assert runs[1].stdout.split() == second.split()


def test_announce_call_asks_once_per_what_and_names_an_uncached_kernel_as_a_plugins(monkeypatch):
    monkeypatch.setattr(compile_notice, "_SAID", set())
    asked = []
    monkeypatch.setattr(compile_notice, "will_compile", lambda fn, args: asked.append(args) or True)

    class Cached:               # what numba's dispatchers hold: a cache with an index file, or a null cache
        _cache = type("C", (), {"_cache_file": object()})()

    class Uncached:
        _cache = type("N", (), {})()

    out = io.StringIO()
    assert compile_notice.announce_call(Cached(), (1,), "the controller's kernels", "10 s", stream=out)
    assert not compile_notice.announce_call(Cached(), (2,), "the controller's kernels", "10 s", stream=out)
    assert asked == [(1,)]                      # the second call is a set lookup: no question asked
    assert out.getvalue().startswith(
        "compiling the controller's kernels, once per install or update: about 10 s")
    out = io.StringIO()
    assert compile_notice.announce_call(Uncached(), (1,), "a plugin's controller", "10 s", stream=out)
    assert out.getvalue() == (
        "compiling a plugin's controller (a plugin's: in each process, not cached): about 10 s\n")
    monkeypatch.setattr(compile_notice, "will_compile", lambda fn, args: False)
    out = io.StringIO()
    assert not compile_notice.announce_call(Cached(), (1,), "the microphones", "5 s", stream=out)
    assert out.getvalue() == ""


def _said_on_first_use(monkeypatch, capsys, use):
    """Run ``use`` twice as if nothing were compiled; return the compile lines it wrote to stderr."""
    monkeypatch.setattr(compile_notice, "_SAID", set())
    monkeypatch.setattr(compile_notice, "will_compile", lambda fn, args: True)
    capsys.readouterr()
    use()
    use()
    return [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("compiling")]


def test_the_controller_the_composed_controllers_and_the_sound_fit_say_so_on_their_first_call(monkeypatch,
                                                                                              capsys):
    from repatt_ros.core.params import load_params
    from repatt_ros.core.robot_controller import ControllerBatch, RobotController
    from repatt_ros.tools.sound_fit.fit import model
    p = load_params()
    robot = RobotController(p, seed=1, robot_id=0)
    said = _said_on_first_use(monkeypatch, capsys, lambda: robot.step(0.0, 0.0, 0.0))
    assert len(said) == 1 and said[0].startswith("compiling the controller's kernels, once per install")
    robots = [RobotController(p, seed=1, robot_id=i) for i in range(2)]
    batch = ControllerBatch(robots)

    def batch_step():
        for r in robots:
            r.prepare(0.0, 0.0, 0.0)
        batch.step()
    said = _said_on_first_use(monkeypatch, capsys, batch_step)
    assert len(said) == 1 and said[0].startswith("compiling the composed controllers' kernels")
    said = _said_on_first_use(monkeypatch, capsys, lambda: model(np.array([1.0, 2.0]), 1.0, 1.0, 0.0))
    assert len(said) == 1 and said[0].startswith("compiling the sound model's kernel")


def test_the_pybullet_worlds_microphones_say_so_on_their_first_observation(monkeypatch, capsys):
    pytest.importorskip("pybullet")
    from repatt_ros.core.params import load_params
    from sim_world.bullet.world import BulletWorld
    small = {"world.robots": 2, "world.targets": 4, "world.size": 10.0}
    w = BulletWorld(load_params(overrides=small), seed=3)
    try:
        said = _said_on_first_use(monkeypatch, capsys, w.observe)
    finally:
        w.close()
    assert len(said) == 1 and said[0].startswith("compiling the pybullet world's microphones")


@pytest.mark.skipif(not jit.HAVE_NUMBA, reason="numba is not installed: nothing compiles")
def test_a_compiled_controller_is_not_announced_again():
    """After a step the controller's version for its arguments is in memory: no line."""
    from repatt_ros.core.params import load_params
    from repatt_ros.core.robot_controller import RobotController
    robot = RobotController(load_params(), seed=1, robot_id=0)
    robot.step(0.0, 0.0, 0.0)
    assert not compile_notice.will_compile(robot.controller_step,
                                           (robot.state, robot.obs, robot.cmd, robot.core, robot.rng))


def test_warm_kernels_says_it_in_its_own_lines_without_a_notice_splitting_them(monkeypatch, capsys):
    """The ``warm: KERNEL ... N s`` lines of make setup stay whole: warm_kernels silences the notices."""
    if not jit.HAVE_NUMBA:
        pytest.skip("numba is not installed: warm_kernels compiles nothing")
    from sim_world import warm_kernels
    monkeypatch.setattr(compile_notice, "_SAID", set())
    monkeypatch.setattr(compile_notice, "_QUIET", False)
    monkeypatch.setattr(compile_notice, "will_compile", lambda fn, args: True)

    class Cached:
        _cache = type("C", (), {"_cache_file": object()})()

    said = []
    monkeypatch.setattr(warm_kernels, "KERNELS", (
        ("fake kernel", lambda: said.append(compile_notice.announce_call(Cached(), (1,), "fake", "1 s"))),))
    assert warm_kernels.main([]) == 0
    err = capsys.readouterr().err.splitlines()
    assert said == [False] and not any(ln.startswith("compiling") for ln in err)
    assert err[-1].startswith("warm: fake kernel ... ") and err[-1].endswith(" s")
