"""The first run after an install says on stderr that it compiles the engine (issue 33 item 4, issue 30).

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
