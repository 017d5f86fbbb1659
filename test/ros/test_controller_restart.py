"""A controller process that dies and restarts mid-run, free-running (as on a real robot).

The world node (free-running, one robot) runs in this process; the controller is a
``controller_node`` process.  Killed with SIGKILL it sends nothing more: the world's
``cmd_vel_timeout`` watchdog stops the robot after 0.5 s = 20 steps, the robot stands
still, and a new controller process drives it on (no handshake after step 0).
"""
import math
import signal
import subprocess
import sys

import pytest

rclpy = pytest.importorskip("rclpy")
pytest.importorskip("pybullet")
from nav_msgs.msg import Odometry  # noqa: E402, I100
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from helpers import SpinThread, wait_until  # noqa: E402
from repatt_ros.core.params import load_params  # noqa: E402
from repatt_ros.ros.wire import topics  # noqa: E402
from repatt_ros.ros.world_node import CmdVelWatchdog, WorldNode  # noqa: E402

DT = 0.025                 # s, one step at robot.control_rate 40 Hz
TIMEOUT_STEPS = 20         # cmd_vel_timeout 0.5 s / 0.025 s
MOVED_M = 0.05             # m: "the robot moves"
STILL_M = 5e-4             # m (and rad): "the pose did not change" over STILL_STEPS steps (a robot
#                            at rest creeps ~0.4 mm/s in Bullet: test_bullet_fidelity.py)
STILL_STEPS = 10           # consecutive steps with the pose unchanged: "the robot stopped"
SPEED_STILL = 1e-2         # m/s and rad/s: the odometry's twist of a standing robot (contact jitter
#                            of ~4 mrad/s in Bullet; driving is 0.6 m/s, rotating ~1.5 rad/s)
STAND_M = 0.01             # m: a standing robot stays within this of where it stopped
START_S = 300.0            # s of wall time a controller process may take to start (loaded CI)


def test_watchdog_counts_steps_from_the_last_cmd_vel():
    w = CmdVelWatchdog(2, 0.5, DT)
    assert w.timeout_steps == TIMEOUT_STEPS
    assert w.expired(500) == []                    # nothing heard yet: nothing to stop
    w.heard(0, 100)
    w.heard(1, 110)
    assert w.expired(119) == []                    # heard at 100: drives steps 100..119
    assert w.expired(120) == [0]
    assert w.expired(125) == []                    # stopped once, not again
    assert w.heard(0, 130) is True and w.heard(1, 131) is False
    assert w.stops == [(0, 120, 100)] and w.resumes == [(0, 130, 100)]
    assert CmdVelWatchdog(1, 0.0, DT).timeout_steps == 0    # 0 s: off
    off = CmdVelWatchdog(1, 0.0, DT)
    off.heard(0, 0)
    assert off.expired(10 ** 6) == []


class OdomLog:
    """Every /robot_0/odom the world publishes: (step, x m, y m, yaw rad, |v| m/s, |w| rad/s)."""

    def __init__(self, node):
        self.rows = []
        node.create_subscription(Odometry, topics.robot_topic(0, topics.ODOM), self._on, 100)

    def _on(self, m):
        t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
        q = m.pose.pose.orientation
        yaw = 2.0 * math.atan2(q.z, q.w)
        self.rows.append((round(t / DT), m.pose.pose.position.x, m.pose.pose.position.y, yaw,
                          math.hypot(m.twist.twist.linear.x, m.twist.twist.linear.y),
                          abs(m.twist.twist.angular.z)))

    def since(self, step):
        return [r for r in list(self.rows) if r[0] >= step]

    def moved_from(self, ref, step) -> bool:
        return any(math.hypot(r[1] - ref[1], r[2] - ref[2]) > MOVED_M for r in self.since(step))

    def still_run(self, step):
        """Return the first row from which STILL_STEPS consecutive steps kept the pose, or None."""
        rows = self.since(step)
        for k in range(len(rows) - STILL_STEPS):
            window = rows[k:k + STILL_STEPS + 1]
            if all(b[0] == a[0] + 1 for a, b in zip(window, window[1:])) and \
                    all(_same(window[0], r) for r in window):
                return window[0]
        return None


def _same(a, b) -> bool:
    return (abs(a[1] - b[1]) < STILL_M and abs(a[2] - b[2]) < STILL_M
            and abs(math.remainder(a[3] - b[3], math.tau)) < STILL_M)


def _distance(a, b) -> float:
    return math.hypot(a[1] - b[1], a[2] - b[2])


def _controller():
    return subprocess.Popen(
        [sys.executable, "-m", "repatt_ros.ros.controller_node", "--ros-args",
         "-r", f"__ns:={topics.robot_namespace(0)}", "-p", "robot_id:=0", "-p", "use_sim_time:=true"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def test_a_killed_controller_stops_its_robot_and_a_new_one_drives_it_on(ros):
    world = WorldNode(params=load_params(overrides={"world.start_mode": "pose", "world.start_x": 2.0}),
                      parameter_overrides=[Parameter(k, value=v) for k, v in {
                          "robots": 1, "targets": 0, "world_size": 10.0, "lockstep": False}.items()])
    assert world.watchdog.timeout_steps == TIMEOUT_STEPS       # config/world_node.yaml: 0.5 s
    observer = rclpy.create_node("restart_test_observer")
    odom = OdomLog(observer)
    spin = SpinThread(SingleThreadedExecutor(), (world, observer))
    procs = [_controller()]
    try:
        wait_until(lambda: odom.rows and odom.moved_from(odom.rows[0], 0), START_S,
                   "the first controller to drive the robot")
        procs[0].send_signal(signal.SIGKILL)
        procs[0].wait()
        # the stop after the dead controller's last cmd_vel: the one the robot is in (a
        # controller slowed by a loaded machine may have had the robot stopped and resumed
        # before, so it need not be the first)
        wait_until(lambda: 0 in world.watchdog.stopped, what="the world's watchdog to stop the robot")
        robot, stop_step, last_cmd_step = world.watchdog.stops[-1]
        assert robot == 0 and stop_step - last_cmd_step == TIMEOUT_STEPS
        wait_until(lambda: odom.still_run(stop_step) is not None,
                   what=f"{STILL_STEPS} steps without motion after step {stop_step}")
        still = odom.still_run(stop_step)
        assert still[0] - stop_step < 40             # decelerated within 1 s of sim time
        launch_step = odom.rows[-1][0]              # the world's step as the new one starts
        procs.append(_controller())
        wait_until(lambda: odom.moved_from(still, still[0]), START_S,
                   "the new controller to drive the robot")
        # it stood from the stop until after the new controller started (pybullet's contacts
        # let a standing robot creep by less than STAND_M), then it drove on
        first_move = next(r for r in odom.since(still[0]) if _distance(still, r) > STAND_M)
        assert first_move[0] > launch_step
        standing = [r for r in odom.since(still[0] + 1) if r[0] <= launch_step]
        assert max(max(r[4], r[5]) for r in standing) < SPEED_STILL, standing[:3]
        # the new controller's first cmd_vel resumed it (it may be stopped again later, when
        # a loaded machine slows the new one down)
        resumed = [r for r in world.watchdog.resumes if r[1] > stop_step]
        assert resumed and resumed[0][0] == 0 and resumed[0][2] == last_cmd_step
        assert resumed[0][1] <= first_move[0]
    finally:
        for p in procs:
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
                try:
                    p.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
        spin.close()                      # the spin thread done before its nodes are destroyed
        observer.destroy_node()
        world.destroy_node()
