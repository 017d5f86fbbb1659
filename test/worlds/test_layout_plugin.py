"""A layout from a plugin file: ``examples/plugins/ring.py`` (docs/extending.md) in every world.

Targets on a ring of radius ``ring.radius`` (a plugin parameter) around the nest: in the
engine and the reference world (step for step), in the pybullet world of ``repatt-swarm``
(its target markers on the ring), and a ring that does not fit is one line, exit status 2.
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

ROOT = Path(__file__).resolve().parents[2]
RING = ROOT / "examples" / "plugins" / "ring.py"


@pytest.fixture
def ring():
    """Load the ring plugin for one test; unload it after."""
    loaded = plugins.use_plugins([RING])[0]
    yield loaded
    plugins.unload(loaded.source)


def test_the_targets_lie_on_the_ring_and_follow_the_layout_seed(ring):
    from sim_world.layouts import layout_for, layout_options
    p = small(world__distribution="ring", ring__radius=6.0, ring__width=1.0)
    targets, source = layout_for(p.world, seed=1, options=layout_options(p))
    r = np.hypot(targets[:, 0], targets[:, 1])
    assert targets.shape == (40, 2) and r.min() >= 5.5 and r.max() <= 6.5
    again, _ = layout_for(p.world, seed=1, options=layout_options(p))
    assert np.array_equal(targets, again)
    other, _ = layout_for(small(world__distribution="ring", world__layout_seed=9).world, seed=1,
                          options={"radius": 6.0, "width": 1.0})
    assert not np.array_equal(targets, other)


def test_ring_runs_step_for_step_in_the_engine_and_the_reference_world(ring):
    p = small(world__distribution="ring", ring__radius=5.0, signal__comm="sound")
    assert_engine_matches_reference(p, seed=2, steps=2500)


def _cli(module, *args, timeout=600):
    env = dict(os.environ, PYTHONPATH=str(ROOT), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.pop("REPATT_PLUGINS", None)
    return subprocess.run([sys.executable, "-m", module, *args], capture_output=True, text=True,
                          timeout=timeout, env=env)


def test_a_ring_that_does_not_fit_is_one_line():
    proc = _cli("sim_world.cli", "--plugin", str(RING), "--distribution", "ring", "--set", "ring.radius=40")
    line = proc.stderr.strip()
    assert proc.returncode == 2 and "\n" not in line and line.startswith("repatt-sim: error: layout 'ring': ")
    assert line.endswith("ring.radius 40 m (width 1 m) does not fit between the nest (0.5 m) and the walls "
                         "of a 50 m arena (margin 2 m)")


def test_the_pybullet_world_of_repatt_swarm_puts_the_targets_on_the_ring(tmp_path):
    from repatt_ros.tools.mcap.log import read_messages
    log = tmp_path / "ring.mcap"
    proc = _cli("repatt_ros.tools.swarm", "--plugin", str(RING), "--distribution", "ring", "--set",
                "ring.radius=6", "--robots", "2", "--targets", "10", "--world-size", "20", "--time-cap", "3",
                "--record", str(log), "--json", "--quiet", "--domain-id", os.environ["ROS_DOMAIN_ID"])
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert json.loads(proc.stdout)["total_targets"] == 10
    markers = next(msg for topic, _, msg in read_messages(log) if topic == "/world/markers")
    points = next(m.points for m in markers.markers if m.ns == "targets")
    radii = [math.hypot(pt.x, pt.y) for pt in points]
    assert len(radii) == 10 and all(5.5 <= r <= 6.5 for r in radii), radii
