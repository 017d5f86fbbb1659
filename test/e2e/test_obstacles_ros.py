"""world.obstacles on the ROS 2 stack (issue 31 items 2, 4): markers, the log, render, homing round a wall.

One repatt-swarm run (the pybullet world node and the controller nodes, lockstep,
recorded): a robot that picks its target behind a wall gets home with
``controller.homing_avoidance: follow`` (the controller nodes take the choice), the
arena markers of the log hold the wall, and ``repatt-replay render`` draws it.
"""
import json
import os
from pathlib import Path
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("rclpy")

ROOT = Path(__file__).resolve().parents[2]
WALL = "world.obstacles=[{segment: [4.0, -3.0, 4.0, 3.0], thickness: 0.2}]"


@pytest.fixture(scope="module")
def wall_run(tmp_path_factory):
    """(log, --json summary) of one robot homing from behind a wall, following it (cap 150 s)."""
    out = tmp_path_factory.mktemp("wall_run") / "run.mcap"
    sets = [WALL, "controller.homing_avoidance=follow", "world.distribution=one_cluster",
            "world.cluster_distance=7.0", "world.cluster_radius=0.01", "world.start_mode=pose",
            "world.start_x=7.5", "world.start_y=0.0", "world.start_heading_deg=180",
            "controller.capacity=1", "controller.variant=random_walk"]
    cmd = [sys.executable, "-m", "repatt_ros.tools.swarm", "--robots", "1", "--targets", "1",
           "--world-size", "50", "--seed", "0", "--time-cap", "150", "--record", str(out), "--json",
           "--no-progress", "--domain-id", os.environ["ROS_DOMAIN_ID"]]
    for s in sets:
        cmd += ["--set", s]
    env = dict(os.environ, PYTHONPATH=str(ROOT), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=1200, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out, json.loads(proc.stdout.strip().splitlines()[-1])


def test_a_robot_homing_behind_a_wall_reaches_the_nest_on_the_ros_stack(wall_run):
    _, summary = wall_run
    assert summary["delivered"] == 1, summary
    assert summary["t90"] is not None and summary["t90"] < 120.0, summary


def test_the_log_holds_the_wall_and_render_draws_it(wall_run, tmp_path):
    from PIL import Image
    from repatt_ros.tools.replay.rendering import frames, geometry
    log, _ = wall_run
    geo = geometry(log)
    assert len(list(frames(log, every=5.0, geo=geo))) > 2       # the markers come after t = 0
    assert geo.obstacles is not None and np.allclose(geo.obstacles, [[1, 4.0, -3.0, 4.0, 3.0, 0.1]])
    from repatt_ros.tools.replay.cli import main
    out = tmp_path / "frames"
    assert main(["render", str(log), "--out", str(out), "--every", "20", "--quiet"]) == 0
    png = sorted(out.glob("*.png"))[1]
    rgb = np.asarray(Image.open(png).convert("RGB")).astype(int)
    grey = (np.abs(rgb - 0x55).max(axis=2) < 8)                  # the obstacles' colour, #555555
    assert grey.sum() > 20
