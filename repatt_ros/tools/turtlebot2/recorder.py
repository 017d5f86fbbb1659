"""The recorder and monitor of ``repatt-turtlebot2`` (a node process of its own).

    python -m repatt_ros.tools.turtlebot2.recorder --mode sim|robot [--record FILE]
        [--metadata FILE.json] [--status-period S]

It watches robot_0 and prints, one line each: ``listening on N topics`` once its
subscriptions exist, ``robot_0 running: ...`` at the first command that moves the robot
(after an odometry message), and every ``--status-period`` s of wall time the robot's
pose (m, odom), its state and the message counts.  With ``--record`` it writes MCAP with
:class:`repatt_ros.tools.swarm.recording.Recorder` (the project's recorder): in ``sim``
mode every topic of a one-robot swarm (``topics.record_topics(1)``) with log time =
the simulated time of ``/clock``, in ``robot`` mode the topics of
:data:`repatt_ros.tools.turtlebot2.plan.BAG_TOPICS` (those whose message package is
installed) with log time = the system clock; ``--metadata`` is written as the log's
``repatt_run`` record.  With ``--reset-odometry`` (the driver started by the same run) it
first resets the driver's odometry (:class:`OdometryReset`), so that the virtual walls
are centred where the robot stands.  SIGINT closes the log (summary section written); a failed write
(disk full) prints one line and exits 1.
"""
from __future__ import annotations

import argparse
import json
import math
import sys

from repatt_ros.common.messages import message_class
from repatt_ros.ros.node_main import run_node
from repatt_ros.ros.wire.topics import CMD_VEL, ODOM, QOS_DEPTH, record_topics, robot_topic, STATE

#: s of wall time between status lines (0: none)
STATUS_PERIOD_S = 10.0
#: m/s or rad/s of commanded speed that counts as "the robot moves"
MOVING = 1e-6
#: the Kobuki driver's odometry reset (std_msgs/Empty), README "Run"
RESET_TOPIC = "/commands/reset_odometry"


def topics_of(mode: str) -> tuple[list[tuple[str, type]], list[str]]:
    """((topic, class) to record, topics left out because their message package is missing)."""
    if mode == "sim":
        return record_topics(1), []
    from repatt_ros.tools.turtlebot2.plan import BAG_TOPICS  # lazy: start-up, robot mode only (yaml: 40 ms)
    out, missing = [], []
    for topic, datatype in BAG_TOPICS.items():
        try:
            out.append((topic, message_class(datatype)))
        except (ImportError, AttributeError):
            missing.append(f"{topic} ({datatype})")
    return out, missing


class Monitor:
    """Status of robot_0 from its odometry, cmd_vel and state (no ROS types kept)."""

    def __init__(self, say):
        self.say = say
        self.odom = None          # (t s, x m, y m, yaw rad)
        self.counts = {"odom": 0, "cmd_vel": 0}
        self.state = "?"
        self.running = False

    def on_odom(self, m) -> None:
        q = m.pose.pose.orientation
        t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
        self.odom = (t, m.pose.pose.position.x, m.pose.pose.position.y,
                     2.0 * math.atan2(q.z, q.w))
        self.counts["odom"] += 1

    def on_cmd_vel(self, m) -> None:
        self.counts["cmd_vel"] += 1
        if not self.running and self.odom is not None and \
                max(abs(m.linear.x), abs(m.angular.z)) > MOVING:
            self.running = True
            self.say(f"robot_0 running: first command v={m.linear.x:.3f} m/s "
                     f"w={m.angular.z:.3f} rad/s at t={self.odom[0]:.2f} s")

    def on_state(self, m) -> None:
        self.state = m.data

    def line(self, recorded: int | None) -> str:
        if self.odom is None:
            where = "no odometry yet"
        else:
            t, x, y, yaw = self.odom
            where = f"t={t:.1f} s: robot_0 at ({x:.2f}, {y:.2f}) m, {math.degrees(yaw):.0f} deg"
        text = f"{where}, {self.state}, {self.counts['odom']} odom, {self.counts['cmd_vel']} cmd_vel"
        return text + (f", {recorded} messages recorded" if recorded is not None else "")


class OdometryReset:
    """Reset the Kobuki driver's odometry once it runs (the start pose is (0, 0, 0)), then ``then()``.

    Waits for a message on ``/odom`` and a subscriber on :data:`RESET_TOPIC`; checks every
    0.1 s of wall time.
    """

    def __init__(self, node, say, then):
        from nav_msgs.msg import Odometry  # lazy: ROS message packages, rclpy: not for --help
        from rclpy.clock import Clock, ClockType
        from std_msgs.msg import Empty
        self.say, self.then, self.empty = say, then, Empty
        self.odom = False
        self.pub = node.create_publisher(Empty, RESET_TOPIC, 10)
        node.create_subscription(Odometry, "/odom", self._on_odom, 10)
        self.timer = node.create_timer(0.1, self._tick, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _on_odom(self, _msg) -> None:
        self.odom = True

    def _tick(self) -> None:
        if self.odom and self.pub.get_subscription_count() > 0:
            self.timer.cancel()
            self.pub.publish(self.empty())
            self.say(f"reset the driver's odometry ({RESET_TOPIC}): the start pose is (0, 0, 0)")
            self.then()


def build_node(args):
    """Return the node: monitor subscriptions, the recorder (with ``--record``) and the status timer."""
    import rclpy  # lazy: rclpy and the ROS message classes (TYPES), not for --help
    from rclpy.clock import Clock, ClockType
    from rclpy.parameter import Parameter
    from repatt_ros.ros.wire.topics import TYPES
    from repatt_ros.tools.mcap.log import RUN_METADATA  # lazy: optional dependency (mcap)
    from repatt_ros.tools.swarm.recording import Recorder
    node = rclpy.create_node("turtlebot2_recorder", parameter_overrides=[
        Parameter("use_sim_time", value=args.mode == "sim")])
    say = (lambda text: print(text, flush=True))
    node.failed = None
    node.recorder = None
    mon = Monitor(say)
    for topic, cb in ((ODOM, mon.on_odom), (CMD_VEL, mon.on_cmd_vel), (STATE, mon.on_state)):
        node.create_subscription(TYPES[topic], robot_topic(0, topic), cb, QOS_DEPTH)
    topics, missing = topics_of(args.mode)
    if args.record:
        def failed(msg):
            node.failed = msg
        node.recorder = Recorder(node, args.record, topics,
                                 lambda: node.get_clock().now().nanoseconds * 1e-9, on_failure=failed)
        if args.metadata:
            with open(args.metadata) as f:
                node.recorder.metadata(RUN_METADATA, json.load(f))
    if missing:
        say(f"not recording {', '.join(missing)}: message package not installed")
    what = f"recording {len(topics)} topics to {args.record}" if args.record else "monitoring robot_0"
    ready = f"listening on {len(topics) if args.record else 3} topics: {what}"
    if args.reset_odometry:     # the driver started with this run: its odometry from (0, 0, 0)
        node.reset = OdometryReset(node, say, lambda: say(ready))
    else:
        say(ready)
    if args.status_period > 0:
        node.create_timer(args.status_period, lambda: say(mon.line(
            node.recorder.count if node.recorder else None)),
            clock=Clock(clock_type=ClockType.STEADY_TIME))
    return node


def spin(node) -> None:
    """Spin until shutdown (SIGINT) or a failed write (RecordingFailed, exit 1)."""
    import rclpy  # lazy: rclpy, mcap (optional), not for --help
    from rclpy.executors import SingleThreadedExecutor
    from repatt_ros.tools.mcap.log import RecordingFailed
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    while rclpy.ok() and node.failed is None:
        ex.spin_once(timeout_sec=0.1)
    if node.failed is not None:
        raise RecordingFailed(node.failed)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="turtlebot2_recorder", description=__doc__.split("\n")[0])
    ap.add_argument("--mode", choices=("sim", "robot"), required=True)
    ap.add_argument("--record", help="MCAP file to write")
    ap.add_argument("--metadata", help="JSON file: the log's repatt_run record")
    ap.add_argument("--status-period", type=float, default=STATUS_PERIOD_S, help="s of wall time")
    ap.add_argument("--reset-odometry", action="store_true",
                    help="robot: reset the driver's odometry before saying it listens")
    args = ap.parse_args(argv)
    from repatt_ros.tools.mcap.log import RecordingFailed  # lazy: optional dependency (mcap), not for --help

    def make():
        node = build_node(args)
        base = node.destroy_node

        def destroy():
            try:
                if node.recorder is not None:
                    node.recorder.close()
                    print(f"closed {args.record}: {node.recorder.count} messages", flush=True)
            finally:
                base()
        node.destroy_node = destroy
        return node
    return run_node("turtlebot2_recorder", make, [], {RecordingFailed: 1, OSError: 1}, spin=spin)


if __name__ == "__main__":
    sys.exit(main())
