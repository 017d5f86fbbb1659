"""Shared fixtures and the layer markers; every process the tests start keeps DDS on loopback.

Each folder of ``test/`` is one layer and gets its marker (registered in setup.cfg):
``core``, ``worlds``, ``tools``, ``ros``, ``e2e``.  ``make test-core`` runs
``-m core`` alone (no ROS).  Plain helper functions are in ``helpers.py``.
"""
import os
from pathlib import Path
import tempfile

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))
os.environ.setdefault("MPLBACKEND", "Agg")
# generated world files of the tests' layouts stay out of the user's ~/.cache (sim_world.layouts)
os.environ.setdefault("REPATT_WORLD_CACHE", tempfile.mkdtemp(prefix="repatt-test-worlds-"))

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from repatt_ros.core.params import load_params  # noqa: E402

LAYERS = ("core", "worlds", "tools", "ros", "e2e")
#: the ament_python template's linter tests, at the top of test/ as the template has them
#: (marked ``linter`` and ``flake8`` / ``pep257`` by the files themselves)
LINTER_TESTS = ("test_flake8.py", "test_pep257.py")
_HERE = Path(__file__).resolve().parent


def pytest_collection_modifyitems(config, items):
    """Mark every test with the layer of its folder; a test outside a layer folder is an error."""
    for item in items:
        rel = Path(str(item.fspath)).resolve().relative_to(_HERE)
        layer = rel.parts[0] if len(rel.parts) > 1 else None
        if layer is None and rel.name in LINTER_TESTS:
            continue
        if layer not in LAYERS:
            raise pytest.UsageError(f"{rel}: every test lives in one of the layer folders {LAYERS}")
        item.add_marker(getattr(pytest.mark, layer))


@pytest.fixture(scope="session")
def defaults():
    return load_params()


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@pytest.fixture(scope="module")
def ros():
    """Initialise rclpy for one test module (ROS tests: real pub/sub on loopback)."""
    rclpy = pytest.importorskip("rclpy")
    rclpy.init()
    yield
    rclpy.shutdown()


@pytest.fixture(scope="session")
def recorded_run(tmp_path_factory):
    """Return (path, --json summary) of a 5 s lockstep run of 2 robots (200 steps), recorded once.

    ``repatt-swarm --record`` (uniform, 10 m, 6 targets, seed 3); shared by the replay, damage
    and fuzz tests, which only read it.
    """
    import json
    import subprocess
    import sys
    out = tmp_path_factory.mktemp("recorded_run") / "run.mcap"
    env = dict(os.environ, PYTHONPATH=str(_HERE.parent))
    proc = subprocess.run(
        [sys.executable, "-m", "repatt_ros.tools.swarm", "--robots", "2", "--distribution",
         "uniform", "--world-size", "10", "--targets", "6", "--seed", "3", "--time-cap", "5",
         "--record", str(out), "--json", "--domain-id", os.environ["ROS_DOMAIN_ID"]],
        capture_output=True, text=True, timeout=240, env=env)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return out, json.loads(proc.stdout)


@pytest.fixture
def two_tone_wav(tmp_path):
    """Return a WAV of :func:`helpers.two_tone_signal` (16 kHz)."""
    path = tmp_path / "two_tones.wav"
    from helpers import RATE, two_tone_signal
    from repatt_ros.core.mic_analysis import write_wav
    write_wav(path, two_tone_signal(), RATE)
    return path
