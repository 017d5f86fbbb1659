"""repatt-swarm end to end (composed mode): a small lockstep swarm, recorded, twice."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("rclpy")

ROOT = Path(__file__).resolve().parent.parent


def run_swarm(tmp_path, name, seed):
    out = tmp_path / f"{name}.mcap"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.run(
        [sys.executable, "-m", "repatt_ros.swarm", "--robots", "2", "--distribution", "uniform",
         "--world-size", "10", "--targets", "6", "--seed", str(seed), "--time-cap", "5",
         "--record", str(out), "--json", "--domain-id", os.environ["ROS_DOMAIN_ID"]],
        capture_output=True, text=True, timeout=240, env=env)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout.strip().splitlines()[-1]), out


def odom_series(path):
    from repatt_ros.mcap_log import read_messages
    return [(topic, t, round(m.pose.pose.position.x, 12), round(m.pose.pose.position.y, 12))
            for topic, t, m in read_messages(path) if topic.endswith("/odom")]


def test_small_swarm_runs_records_and_repeats(tmp_path):
    a, path_a = run_swarm(tmp_path, "a", 3)
    b, path_b = run_swarm(tmp_path, "b", 3)
    assert a["steps"] == 200 and a["sim_time"] == pytest.approx(5.0) and a["censored"]
    assert a["domain_id"] == int(os.environ["ROS_DOMAIN_ID"])
    sa, sb = odom_series(path_a), odom_series(path_b)
    assert len(sa) == 2 * 201 and sa == sb                # same seed: the same run, step by step
    _, path_c = run_swarm(tmp_path, "c", 4)
    assert odom_series(path_c) != sa                      # another seed: another run
    rosbags = pytest.importorskip("rosbags.highlevel")
    with rosbags.AnyReader([path_a]) as reader:
        topics = {c.topic for c in reader.connections}
    for t in ("/clock", "/world/delivered", "/robot_0/cmd_vel", "/robot_1/mic/repulsion",
              "/robot_1/odom", "/robot_0/state", "/robot_0/requests", "/robot_1/targets"):
        assert t in topics


def test_bad_arguments_exit_2(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.run([sys.executable, "-m", "repatt_ros.swarm", "--robots", "0",
                           "--domain-id", os.environ["ROS_DOMAIN_ID"]],
                          capture_output=True, text=True, timeout=120, env=env)
    assert proc.returncode == 2 and "robots" in proc.stderr and "Traceback" not in proc.stderr
