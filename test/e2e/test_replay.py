"""repatt-replay: summary, check, render and play on a real lockstep log of repatt-swarm."""
from collections import Counter
import json
import math
import os
from pathlib import Path
import subprocess
import sys
import time

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("mcap_ros2")

from repatt_ros.tools import replay  # noqa: E402
from repatt_ros.tools.mcap.log import McapRecorder, read_messages, TruncatedLog  # noqa: E402
from repatt_ros.tools.replay.cli import main  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
STEPS, ROBOTS, DT = 200, 2, 0.025


@pytest.fixture(scope="module")
def log(recorded_run):
    """Return a 5 s lockstep run of 2 robots (200 steps), recorded once (conftest.recorded_run)."""
    out, summary = recorded_run
    assert summary["steps"] == STEPS
    return out


def rewrite(src, dst, change=None, meta=True, chunk_size=1 << 20, extra=(), drop=()):
    """Copy a log with McapRecorder.

    ``change(topic, index, cdr) -> cdr`` doctors messages, ``extra``: (topic, msg, log_time_ns) written first,
    ``drop``: topics left out.
    """
    info = replay.channels(src)
    seen = Counter()
    with McapRecorder(dst, chunk_size=chunk_size) as rec:
        if meta:
            rec.metadata(replay.RUN_METADATA, replay.run_metadata(src))
        for topic, msg, t in extra:
            rec.write(topic, msg, t)
        for topic, t, data in read_messages(src, decode=False):
            if topic in drop:
                continue
            k = seen[topic]
            seen[topic] += 1
            if change is not None:
                data = change(topic, k, data)
            rec.write_raw(topic, info[topic].datatype, data, t)
    return Path(dst)


def truncate(src, dst, fraction=0.6):
    data = Path(src).read_bytes()
    Path(dst).write_bytes(data[: int(len(data) * fraction)])
    return Path(dst)


def count(path, topic):
    return sum(1 for _ in read_messages(path, topics=[topic], decode=False))


def run_cli(capsys, *argv):
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:          # argparse errors (OneLineParser)
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


# ---------------------------------------------------------------------------- summary
def test_summary_counts_equal_the_recorded_topics(log, capsys):
    counts = Counter(t for t, _, _ in read_messages(log, decode=False))
    code, out, err = run_cli(capsys, "summary", log, "--json")
    assert code == 0 and err == ""
    s = json.loads(out)
    assert {k: v["count"] for k, v in s["topics"].items()} == dict(counts)
    for i in range(ROBOTS):
        assert s["topics"][f"/robot_{i}/odom"] == {"type": "nav_msgs/msg/Odometry", "count": STEPS + 1}
        assert s["topics"][f"/robot_{i}/cmd_vel"]["type"] == "geometry_msgs/msg/Twist"
    assert s["messages"] == sum(counts.values()) > 22 * STEPS
    assert s["duration_s"] == pytest.approx(STEPS * DT)     # observations of steps 0 .. 200
    assert s["truncated"] is False
    delivered = [m.data for t, _, m in read_messages(log, topics=["/world/delivered"])]
    assert s["delivered"][0] == [0.0, delivered[0]]
    assert s["delivered"][-1] == [pytest.approx(STEPS * DT), delivered[-1]]
    assert len(s["delivered"]) == 8
    code, out, _ = run_cli(capsys, "summary", log)
    assert code == 0 and "/robot_1/odom" in out and f"{s['messages']} messages" in out


# ---------------------------------------------------------------------------- check
def test_check_of_a_lockstep_log_matches_exactly_for_every_robot(log, capsys):
    code, out, err = run_cli(capsys, "check", log, "--json")
    assert code == 0, out + err
    r = json.loads(out)
    assert r["match"] is True and set(r["robots"]) == {"0", "1"}
    for key, res in r["robots"].items():
        # every recorded decision is checked
        decided = count(log, f"/robot_{key}/cmd_vel")
        assert decided == STEPS + 1          # one decision per observation, the last one too
        assert res["steps"] == decided and res["match"] and res["first_divergence"] is None
        assert res["unverified_steps"] == 0 and res["lockstep"] is True
    code, out, _ = run_cli(capsys, "check", log, "--robot", "1")
    assert code == 0 and f"robot_1: {r['robots']['1']['steps']} steps" in out
    assert "robot_0" not in out


def test_check_reports_a_doctored_cmd_vel_at_its_step(log, tmp_path, capsys):
    from geometry_msgs.msg import Twist
    from rclpy.serialization import deserialize_message, serialize_message
    k_bad = 57
    original = {}

    def change(topic, k, cdr):
        if topic == "/robot_1/cmd_vel" and k == k_bad:
            msg = deserialize_message(cdr, Twist)
            original["linear"] = msg.linear.x
            msg.linear.x += 0.125
            return serialize_message(msg)
        return cdr

    bad = rewrite(log, tmp_path / "bad.mcap", change)
    code, out, err = run_cli(capsys, "check", bad, "--json")
    assert code == 1, err
    r = json.loads(out)
    assert r["match"] is False and r["robots"]["0"]["match"] is True
    res = r["robots"]["1"]
    d = res["first_divergence"]
    assert d["step"] == k_bad and d["topic"] == "/robot_1/cmd_vel"
    assert d["time_s"] == pytest.approx(k_bad * DT)
    assert d["expected"]["linear"][0] == original["linear"]
    assert d["recorded"]["linear"][0] == original["linear"] + 0.125
    assert d["expected"]["angular"] == d["recorded"]["angular"]
    assert res["divergent_steps"] == 1      # the inputs come from the log: one step differs
    assert res["steps"] == count(log, "/robot_1/cmd_vel")
    code, out, _ = run_cli(capsys, "check", bad)
    assert code == 1 and f"robot_1: diverges at step {k_bad} (t = 1.425 s)" in out


def test_check_needs_metadata_or_explicit_parameters(log, tmp_path, capsys):
    bare = rewrite(log, tmp_path / "bare.mcap", meta=False)
    code, out, err = run_cli(capsys, "check", bare)
    assert code == 2 and out == "" and len(err.splitlines()) == 1
    assert "metadata" in err and "--set" in err
    code, out, err = run_cli(capsys, "check", bare, "--seed", "3", "--robot", "0", "--json")
    assert code == 0, err        # the run used the defaults of config/params.yaml and seed 3
    assert json.loads(out)["robots"]["0"]["steps"] == count(log, "/robot_0/cmd_vel")


# ---------------------------------------------------------------------------- truncated logs
def test_truncated_log_is_read_up_to_the_last_chunk_by_every_subcommand(log, tmp_path, capsys):
    whole = truncate(log, tmp_path / "cut_one_chunk.mcap")      # one 1 MiB chunk: its index is cut
    code, out, err = run_cli(capsys, "summary", whole, "--json")
    assert code == 0 and json.loads(out)["truncated"] is True
    assert len(err.splitlines()) == 1 and "truncated" in err and "Traceback" not in err

    chunked = rewrite(log, tmp_path / "chunked.mcap", chunk_size=8192)
    cut = truncate(chunked, tmp_path / "cut.mcap")
    code, out, err = run_cli(capsys, "summary", cut, "--json")
    assert code == 0
    assert err.count("\n") == 1 and err.startswith("repatt-replay: warning: ") and "lost" in err
    s = json.loads(out)
    full = sum(1 for _ in read_messages(log, decode=False))
    assert s["truncated"] is True and 0 < s["messages"] < full
    with pytest.warns(TruncatedLog):
        recovered = Counter(t for t, _, _ in read_messages(cut, decode=False))
    assert {k: v["count"] for k, v in s["topics"].items() if v["count"]} == dict(recovered)

    code, out, err = run_cli(capsys, "check", cut, "--json")
    assert code == 0 and err.count("\n") == 1 and "truncated" in err
    r = json.loads(out)
    assert r["match"] and r["truncated"]
    steps = [v["steps"] for v in r["robots"].values()]
    assert all(0 < n < STEPS for n in steps)

    frames = tmp_path / "cut_frames"
    code, out, err = run_cli(capsys, "render", cut, "--out", frames, "--every", "0.5")
    assert code == 0 and "Traceback" not in err
    end = s["end_s"]
    assert len(list(frames.glob("*.png"))) == math.floor(end / 0.5 + 1e-9) + 1


# ---------------------------------------------------------------------------- render
def test_render_writes_the_frames_into_a_folder_a_gif_and_an_mp4(log, tmp_path, capsys):
    frames = tmp_path / "frames"
    code, out, err = run_cli(capsys, "render", log, "--out", frames, "--every", "1")
    assert code == 0, err
    names = sorted(p.name for p in frames.glob("*.png"))
    assert names == [f"frame_{k:04d}.png" for k in range(6)]     # t = 0, 1, 2, 3, 4, 5 s
    assert "render" in err                                        # the tqdm bar on stderr

    from PIL import Image
    gif = tmp_path / "run.gif"
    code, _, err = run_cli(capsys, "render", log, "--out", gif, "--every", "2", "--fps", "4")
    assert code == 0, err
    with Image.open(gif) as im:
        assert im.n_frames == 3 and im.size[0] > 100              # t = 0, 2, 4 s

    ffmpeg = pytest.importorskip("imageio_ffmpeg")
    mp4 = tmp_path / "run.mp4"
    code, out, err = run_cli(capsys, "render", log, "--out", mp4, "--every", "0.5", "--json")
    assert code == 0, err
    assert json.loads(out)["frames"] == 11             # t = 0, 0.5, ..., 5 s
    assert abs(ffmpeg.count_frames_and_secs(str(mp4))[0] - 11) <= 1   # the codec may merge one


def test_frames_take_robots_from_odom_and_targets_from_the_latest_markers(log, tmp_path):
    plain = rewrite(log, tmp_path / "plain.mcap", drop=("/world/markers",))
    frames = list(replay.frames(plain, every=1.0))
    assert [f.time_s for f in frames] == [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]
    assert all(f.targets is None for f in frames)                 # no /world/markers yet
    odom = [(t, m.pose.pose.position.x, m.pose.pose.position.y)
            for _, t, m in read_messages(log, topics=["/robot_1/odom"])]
    last = [o for o in odom if o[0] <= 2_000_000_000][-1]
    assert frames[2].robots[1][:2] == (last[1], last[2])
    assert frames[2].robots[1][2] in ("searching", "acquiring", "homing", "avoiding")

    from geometry_msgs.msg import Point
    from visualization_msgs.msg import Marker, MarkerArray

    def targets(points, t_ns):
        m = Marker(ns="targets", id=0, type=Marker.SPHERE_LIST)
        m.header.frame_id = "odom"
        m.points = [Point(x=float(x), y=float(y)) for x, y in points]
        return ("/world/markers", MarkerArray(markers=[m]), t_ns)

    marked = rewrite(log, tmp_path / "marked.mcap", drop=("/world/markers",), extra=[
        targets([(1, 2), (3, 4), (-1, -2)], 0), targets([(3, 4)], 1_500_000_000)])
    frames = list(replay.frames(marked, every=1.0))
    assert frames[0].targets.tolist() == [[1, 2], [3, 4], [-1, -2]]
    assert frames[1].targets.tolist() == [[1, 2], [3, 4], [-1, -2]]
    assert frames[2].targets.tolist() == [[3, 4]] == frames[4].targets.tolist()
    assert frames[4].delivered == 0 and frames[4].total == 6

    if count(log, "/world/markers"):           # the world's own markers: the latest one counts
        latest = [(t, m) for _, t, m in read_messages(log, topics=["/world/markers"])
                  if t <= 3_000_000_000][-1][1]
        want = [[p.x, p.y] for m in latest.markers if m.ns == "targets" for p in m.points]
        got = list(replay.frames(log, every=1.0))[3].targets
        assert got is not None and got.tolist() == want


# ---------------------------------------------------------------------------- play
def test_paced_follows_the_log_time_at_the_rate():
    clock = [100.0]
    sleeps = []

    def sleep(s):
        sleeps.append(s)
        clock[0] += s

    items = [("/a", int(k * 0.5e9), b"") for k in range(5)]      # 0 .. 2 s of log time
    assert list(replay.paced(items, 2.0, now=lambda: clock[0], sleep=sleep)) == items
    assert sum(sleeps) == pytest.approx(1.0) and clock[0] == pytest.approx(101.0)
    sleeps.clear()
    assert list(replay.paced(items, 0.0, now=lambda: clock[0], sleep=sleep)) == items
    assert sleeps == []


def test_play_republishes_the_recorded_messages_in_order(log):
    import rclpy
    from geometry_msgs.msg import Twist
    from nav_msgs.msg import Odometry
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    topics = {"/robot_0/odom": Odometry, "/robot_1/cmd_vel": Twist, "/clock": Clock}
    recorded = {t: [] for t in topics}
    for topic, t, data in read_messages(log, topics=list(topics)[:2], decode=False):
        recorded[topic].append(data)
        if not recorded["/clock"] or recorded["/clock"][-1] != t:
            recorded["/clock"].append(t)
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node("replay_test_listener", context=context)
        got = {t: [] for t in topics}
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        for topic, cls in topics.items():
            node.create_subscription(cls, topic, lambda raw, t=topic: got[t].append(raw), qos,
                                     raw=True)
        ex = SingleThreadedExecutor(context=context)
        ex.add_node(node)
        want = sum(len(v) for v in recorded.values())
        env = dict(os.environ, PYTHONPATH=str(ROOT))
        env.pop("ROS_AUTOMATIC_DISCOVERY_RANGE", None)               # play sets LOCALHOST itself
        proc = subprocess.Popen(
            [sys.executable, "-m", "repatt_ros.tools.replay.cli", "play", str(log), "--rate", "0",
             "--topics", "/robot_0/odom", "/robot_1/cmd_vel", "--wait-for-subscribers", "120",
             "--queue", str(10 * want), "--ack-timeout", "120",
             "--domain-id", os.environ["ROS_DOMAIN_ID"], "--json"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        # conditions, not the clock: play waits for every subscriber (/clock's too) and for the
        # acknowledgements, each returning as soon as it holds; a queue deeper than the log
        # drops nothing on a loaded machine; the limits only end a run that hangs
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
            if proc.poll() is not None and sum(map(len, got.values())) >= want:
                break
        out, err = proc.communicate(timeout=300)
        assert proc.returncode == 0, err[-2000:]
        assert json.loads(out) == {**json.loads(out), "messages": want - len(recorded["/clock"]),
                                   "clock": len(recorded["/clock"])}
        assert got["/robot_0/odom"] == recorded["/robot_0/odom"]      # byte for byte, in order
        assert got["/robot_1/cmd_vel"] == recorded["/robot_1/cmd_vel"]
        stamps = [deserialize_clock(raw) for raw in got["/clock"]]
        assert stamps == recorded["/clock"]                          # generated from the log time
        ex.shutdown()
        node.destroy_node()
    finally:
        context.try_shutdown()


def deserialize_clock(raw):
    from rclpy.serialization import deserialize_message
    from rosgraph_msgs.msg import Clock
    c = deserialize_message(raw, Clock).clock
    return c.sec * 1_000_000_000 + c.nanosec


# ---------------------------------------------------------------------------- bad input
def test_bad_input_is_one_line_and_exit_2(log, tmp_path, capsys):
    not_mcap = tmp_path / "notes.mcap"
    not_mcap.write_text("hello\n")
    cases = [
        (["summary", tmp_path / "missing.mcap"], "no such file"),
        (["check", not_mcap], "not an MCAP file"),
        (["render", not_mcap, "--out", tmp_path / "x.gif"], "not an MCAP file"),
        (["check", log, "--robot", "7"], "no robot 7"),
        (["check", log, "--set", "controller.p_base=7"], "controller.p_base"),
        (["play", log, "--topics", "/nope"], "no topic /nope"),
        (["render", log, "--out", tmp_path / "x.avi"], "--out"),
        (["render", log, "--out", tmp_path / "d", "--every", "0"], "--every"),
        (["summary"], "LOG.mcap"),
    ]
    for argv, needle in cases:
        code, out, err = run_cli(capsys, *argv)
        assert code == 2, argv
        assert len(err.strip().splitlines()) == 1 and needle in err, (argv, err)
        assert err.startswith("repatt-replay") and "Traceback" not in err
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.run([sys.executable, "-m", "repatt_ros.tools.replay.cli", "check",
                           str(tmp_path / "missing.mcap")], capture_output=True, text=True,
                          timeout=60, env=env)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "no such file" in proc.stderr


# ------------------------------------------------------- a real robot's log: no metadata
def _real_robot_log(path, steps=4000):
    """Return a free-running log as ros2 bag would record a real robot: per step mic readings, then odom.

    The controller (virtual walls of config/turtlebot2_real.yaml on) answers each odom.
    """
    from geometry_msgs.msg import Twist
    from nav_msgs.msg import Odometry
    from std_msgs.msg import Float32, String, UInt8MultiArray
    from repatt_ros.core.frames import quaternion_from_yaw, yaw_from_quaternion
    entry = replay.controllers_from_params_file(ROOT / "config" / "turtlebot2_real.yaml", [0])
    ctrl, _ = replay.controller_for(entry, 0, seed=7)
    assert ctrl.virtual_walls is not None
    x, y, th, dt = 0.0, 0.0, 0.0, 0.025
    with McapRecorder(path) as rec:
        for k in range(steps):
            t = k * 25_000_000
            att = 100.0 + 40.0 * math.exp(-0.12 * math.hypot(x + 1.5, y))
            rec.write("/robot_0/mic/repulsion", Float32(data=0.0), t)
            rec.write("/robot_0/mic/attraction", Float32(data=att), t)
            odom = Odometry()
            odom.pose.pose.position.x, odom.pose.pose.position.y = x, y
            odom.pose.pose.orientation.z, odom.pose.pose.orientation.w = quaternion_from_yaw(th)
            rec.write("/robot_0/odom", odom, t + 1)
            ctrl.set_mic(0.0, float(Float32(data=att).data))
            qz, qw = odom.pose.pose.orientation.z, odom.pose.pose.orientation.w
            d = ctrl.step(x, y, yaw_from_quaternion(qz, qw))   # the heading the node sees
            tw = Twist()
            tw.linear.x, tw.angular.z = d.linear, d.angular
            rec.write("/robot_0/cmd_vel", tw, t + 2)
            rec.write("/robot_0/speaker", UInt8MultiArray(data=list(d.speaker)), t + 2)
            rec.write("/robot_0/state", String(data=d.state), t + 2)
            th += d.angular * dt
            x += d.linear * dt * math.cos(th)
            y += d.linear * dt * math.sin(th)
    return ctrl


def test_check_of_a_real_robot_log_takes_the_params_file_and_its_virtual_walls(tmp_path, capsys):
    log = tmp_path / "real.mcap"
    ctrl = _real_robot_log(log)
    assert ctrl.wall_bumps > 0                      # the robot met the virtual walls
    params = str(ROOT / "config" / "turtlebot2_real.yaml")
    code, out, err = run_cli(capsys, "check", log, "--params-file", params, "--seed", "7",
                             "--no-lockstep", "--json")
    assert code == 0, out + err
    assert json.loads(out)["robots"]["0"]["steps"] == 4000
    # the same core parameters without the walls: the decisions part at the first wall bump
    code, out, _ = run_cli(capsys, "check", log, "--seed", "7", "--no-lockstep", "--json",
                           "--set", "robot.speed=0.1", "--set", "controller.variant=selective_attraction",
                           "--set", "signal.comm=noisy_sound", "--set", "signal.queue=40",
                           "--set", "world.nest_radius=0.0")
    assert code == 1 and json.loads(out)["robots"]["0"]["first_divergence"]["step"] > 0
