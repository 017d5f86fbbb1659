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

from helpers import SpinThread, wait_until

rclpy = pytest.importorskip("rclpy")
psutil = pytest.importorskip("psutil")

ROOT = Path(__file__).resolve().parents[2]
#: s of wall time a condition may take on a loaded machine (a controller's start included)
TIMEOUT_S = 300.0
#: s of wall time repatt-swarm may take to stop on SIGINT (it flushes and closes its log)
STOP_S = 120.0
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


class Track:
    """The robot's odometry poses, read as they come: did it drive, did it stand then drive.

    Each check reads only the poses that arrived since the last (the list grows at 40 Hz of
    sim time for minutes): a poll every 5 ms that rescanned it would take a core of a
    loaded 2-core machine from the swarm it waits for.
    """

    def __init__(self):
        self.poses = []                 # (x, y) in m, odom frame; appended by the executor thread
        self._seen = 0
        self._origin = None             # pose the "moved" test measures from
        self._still = None              # (first pose of the current still run, its length)
        self.mark = None                # None: watch for a drive; "stand": a stand, then a drive
        self.done = False

    def watch(self, what: str) -> None:
        """Start watching, from the next pose, for "drive" or "stand" (then a drive)."""
        self._seen, self._origin, self._still = len(self.poses), None, None
        self.mark, self.done = what, False

    def check(self) -> bool:
        """Read the new poses; return whether what :meth:`watch` asked for has happened."""
        end = len(self.poses)
        for k in range(self._seen, end):
            if self.done:
                break
            x, y = self.poses[k]
            if self.mark == "stand" and self._origin is None:     # not yet stood
                if self._still and math.hypot(x - self._still[0][0], y - self._still[0][1]) < STILL_M:
                    self._still = (self._still[0], self._still[1] + 1)
                    if self._still[1] >= STILL_POSES:
                        self._origin = (x, y)
                else:
                    self._still = ((x, y), 1)
                continue
            if self._origin is None:
                self._origin = (x, y)
            self.done = math.hypot(x - self._origin[0], y - self._origin[1]) > MOVED_M
        self._seen = end
        return self.done


def _stop(proc, lines_text) -> int:
    """Stop the swarm: SIGINT, then SIGKILL (with its controllers) if it does not exit; its code."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        return proc.wait(timeout=STOP_S)
    except subprocess.TimeoutExpired:
        kids = psutil.Process(proc.pid).children(recursive=True)
        for p in [psutil.Process(proc.pid), *kids]:
            try:
                p.kill()
            except psutil.Error:
                pass
        proc.wait(timeout=STOP_S)
        raise AssertionError(f"repatt-swarm did not stop on SIGINT within {STOP_S:g} s; "
                             f"its stderr:\n{lines_text()[-2000:]}")


def test_a_killed_controller_is_respawned_and_drives_on(ros, tmp_path):
    from nav_msgs.msg import Odometry
    from rclpy.executors import SingleThreadedExecutor
    from repatt_ros.ros.wire import topics
    log = tmp_path / "run.mcap"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    with open(tmp_path / "stdout.txt", "w") as out:      # a file: no pipe left unread
        proc = subprocess.Popen(
            [sys.executable, "-m", "repatt_ros.tools.swarm", "--robots", "1", "--processes",
             "--free-running", "--respawn", "--world-size", "10", "--targets", "4", "--seed", "2",
             "--time-cap", "3000", "--record", str(log), "--no-progress",
             "--domain-id", os.environ["ROS_DOMAIN_ID"]],
            stderr=subprocess.PIPE, stdout=out, text=True, env=env)
    lines = []
    reader = threading.Thread(target=lambda: lines.extend(proc.stderr), daemon=True)
    reader.start()

    def said():
        return "".join(lines)[-2000:]
    node = rclpy.create_node("respawn_observer")
    track = Track()
    node.create_subscription(
        Odometry, topics.robot_topic(0, topics.ODOM),
        lambda m: track.poses.append((m.pose.pose.position.x, m.pose.pose.position.y)), 100)
    spin = SpinThread(SingleThreadedExecutor(), (node,))

    def until(cond, what):
        wait_until(lambda: cond() or proc.poll() is not None, TIMEOUT_S,
                   f"{what} ({len(track.poses)} poses seen; repatt-swarm said: {said()!r})")
        assert proc.poll() is None, f"repatt-swarm exited ({proc.returncode}) waiting for {what}:\n{said()}"
    try:
        track.watch("drive")
        until(track.check, "the robot to drive")
        first = _controllers(proc.pid)
        assert len(first) == 1
        track.watch("stand")
        first[0].send_signal(signal.SIGKILL)
        until(lambda: any("started again" in ln for ln in lines), "the controller to be started again")
        line = next(ln for ln in lines if "started again" in ln)
        assert re.search(rf"robot_0 \(pid {first[0].pid}\) exited with code -9 .*started again", line)
        until(track.check, "the robot to stand (the watchdog) and the new controller to drive it on")
    finally:
        spin.close()                      # the spin thread done before its node is destroyed
        node.destroy_node()
        code = _stop(proc, said)
        reader.join(timeout=STOP_S)
    assert code == 130 and "Traceback" not in "".join(lines), said()
    from repatt_ros.ros.wire.bus_values import odom_pose
    from repatt_ros.tools.mcap.reading import McapLog
    cmd, odom = [], []
    with McapLog(log) as mlog:
        wanted = [topics.robot_topic(0, topics.CMD_VEL), topics.robot_topic(0, topics.ODOM)]
        for topic, t, data in mlog.messages(wanted):
            if topic.endswith(topics.CMD_VEL):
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
