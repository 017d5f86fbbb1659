"""repatt-swarm --free-running --respawn: a SIGKILLed controller process is started again.

One robot, one controller process, the world free-running (on the wall clock), recorded.
The test watches the robot's odometry on DDS: once it drives, the controller process is
killed; ``repatt-swarm`` starts it again (one line on stderr), the world's cmd_vel watchdog
holds the robot meanwhile, and the new controller drives it on.  The log shows the gap in
``cmd_vel``, the robot standing in it and moving after it.
"""
import math
import os
from pathlib import Path
import re
import signal
import subprocess
import sys
import threading

import pytest

from helpers import wait_until

rclpy = pytest.importorskip("rclpy")
psutil = pytest.importorskip("psutil")

ROOT = Path(__file__).resolve().parents[2]
#: s of wall time a condition may take on a loaded machine (a controller's start included)
TIMEOUT_S = 300.0
MOVED_M = 0.05          # m: "the robot drives"
GAP_S = 0.5             # s of sim time without cmd_vel: the watchdog's timeout (20 steps)
STILL_M = 0.01          # m: a robot held by the watchdog stays within this
STILL_POSES = 20        # odometry messages (0.5 s of sim time) within STILL_M: "it stands"


def test_respawn_needs_free_running_and_processes():
    from repatt_ros.tools.swarm import main
    assert main(["--respawn"]) == 2
    assert main(["--respawn", "--free-running"]) == 2
    assert main(["--respawn", "--processes"]) == 2


def _controllers(pid):
    out = []
    for p in psutil.Process(pid).children():
        try:
            if "repatt_ros.ros.controller_node" in p.cmdline():
                out.append(p)
        except psutil.Error:
            pass
    return out


def test_a_killed_controller_is_respawned_and_drives_on(ros, tmp_path):
    from nav_msgs.msg import Odometry
    from rclpy.executors import SingleThreadedExecutor
    from repatt_ros.ros import protocol as itf
    log = tmp_path / "run.mcap"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen(
        [sys.executable, "-m", "repatt_ros.tools.swarm", "--robots", "1", "--processes",
         "--free-running", "--respawn", "--world-size", "10", "--targets", "4", "--seed", "2",
         "--time-cap", "3000", "--record", str(log), "--no-progress",
         "--domain-id", os.environ["ROS_DOMAIN_ID"]],
        stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env)
    lines = []
    reader = threading.Thread(target=lambda: lines.extend(proc.stderr), daemon=True)
    reader.start()
    node = rclpy.create_node("respawn_observer")
    poses = []
    node.create_subscription(
        Odometry, itf.robot_topic(0, itf.ODOM),
        lambda m: poses.append((m.pose.pose.position.x, m.pose.pose.position.y,
                                m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec)), 100)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    spin = threading.Thread(target=ex.spin, daemon=True)
    spin.start()

    def moved_since(k):
        return len(poses) > k and any(math.hypot(x - poses[k][0], y - poses[k][1]) > MOVED_M
                                      for x, y, _ in poses[k:])

    def stood_then_moved(k):
        """Tell whether the robot, after pose k, stood for STILL_POSES poses and then drove on."""
        rows = list(poses[k:])
        for j in range(len(rows) - STILL_POSES):
            if all(math.hypot(x - rows[j][0], y - rows[j][1]) < STILL_M
                   for x, y, _ in rows[j:j + STILL_POSES]):
                return moved_since(k + j + STILL_POSES)
        return False
    try:
        wait_until(lambda: moved_since(0) or proc.poll() is not None, TIMEOUT_S, "the robot to drive")
        assert proc.poll() is None, "".join(lines)[-2000:]
        first = _controllers(proc.pid)
        assert len(first) == 1
        killed_at = len(poses)
        first[0].send_signal(signal.SIGKILL)
        wait_until(lambda: any("started again" in ln for ln in lines) or proc.poll() is not None,
                   TIMEOUT_S, "the controller to be started again")
        assert proc.poll() is None, "".join(lines)[-2000:]
        line = next(ln for ln in lines if "started again" in ln)
        assert re.search(rf"robot_0 \(pid {first[0].pid}\) exited with code -9 .*started again", line)
        wait_until(lambda: stood_then_moved(killed_at) or proc.poll() is not None, TIMEOUT_S,
                   "the robot to stand (the watchdog) and the new controller to drive it on")
        assert proc.poll() is None, "".join(lines)[-2000:]
    finally:
        ex.shutdown()
        node.destroy_node()
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        code = proc.wait(timeout=TIMEOUT_S)
        reader.join(timeout=TIMEOUT_S)
    assert code == 130 and "Traceback" not in "".join(lines), "".join(lines)[-2000:]
    from repatt_ros.ros.bus_values import odom_pose
    from repatt_ros.tools.mcap.reading import McapLog
    cmd, odom = [], []
    with McapLog(log) as mlog:
        for topic, t, data in mlog.messages([itf.robot_topic(0, itf.CMD_VEL), itf.robot_topic(0, itf.ODOM)]):
            if topic.endswith(itf.CMD_VEL):
                cmd.append(t)
            else:
                odom.append((t, *odom_pose(data)[1][:2]))
    gaps = sorted(((b - a, a, b) for a, b in zip(cmd, cmd[1:]) if b - a > GAP_S * 1e9), reverse=True)
    assert gaps, "no gap in cmd_vel"
    _, a, b = gaps[0]                 # the kill: the new process takes seconds (a loaded machine
    #                                   may add short gaps of its own)
    held = [(x, y) for t, x, y in odom if a + 1.5 * GAP_S * 1e9 <= t <= b]
    assert held, "the gap is shorter than the watchdog's hold"
    assert max(math.hypot(x - held[0][0], y - held[0][1]) for x, y in held) < STILL_M
    after = [(x, y) for t, x, y in odom if t >= b]
    assert max(math.hypot(x - after[0][0], y - after[0][1]) for x, y in after) > MOVED_M
