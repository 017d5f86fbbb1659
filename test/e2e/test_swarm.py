"""repatt-swarm end to end (composed mode): a small lockstep swarm, recorded, twice."""
import json
import os
from pathlib import Path
import re
import subprocess
import sys
import threading

import pytest

from helpers import wait_until

pytest.importorskip("rclpy")

ROOT = Path(__file__).resolve().parents[2]


def run_swarm(tmp_path, name, seed):
    out = tmp_path / f"{name}.mcap"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.run(
        [sys.executable, "-m", "repatt_ros.tools.swarm", "--robots", "2", "--distribution", "uniform",
         "--world-size", "10", "--targets", "6", "--seed", str(seed), "--time-cap", "5",
         "--record", str(out), "--json", "--domain-id", os.environ["ROS_DOMAIN_ID"]],
        capture_output=True, text=True, timeout=240, env=env)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout), out


def odom_series(path):
    from repatt_ros.tools.mcap.log import read_messages
    return [(topic, t, round(m.pose.pose.position.x, 12), round(m.pose.pose.position.y, 12))
            for topic, t, m in read_messages(path) if topic.endswith("/odom")]


def test_small_swarm_runs_records_and_repeats(tmp_path):
    a, path_a = run_swarm(tmp_path, "a", 3)
    b, path_b = run_swarm(tmp_path, "b", 3)
    assert a["steps"] == 200 and a["sim_time"] == pytest.approx(5.0) and a["censored"]
    assert a["domain_id"] == int(os.environ["ROS_DOMAIN_ID"])
    assert a["dropped_inputs"] == {"robots": {"robot_0": 0, "robot_1": 0}, "total": 0}   # all valid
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
    proc = subprocess.run([sys.executable, "-m", "repatt_ros.tools.swarm", "--robots", "0",
                           "--domain-id", os.environ["ROS_DOMAIN_ID"]],
                          capture_output=True, text=True, timeout=120, env=env)
    assert proc.returncode == 2 and "robots" in proc.stderr and "Traceback" not in proc.stderr


# ---------------------------------------------------------------- end to end, to the goal
GOAL_ARGS = ["--robots", "4", "--distribution", "uniform", "--world-size", "10", "--targets", "8",
             "--until-fraction", "0.75", "--time-cap", "200", "--set", "controller.capacity=1"]


def swarm(args, timeout=300):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "repatt_ros.tools.swarm", *args],
                          capture_output=True, text=True, timeout=timeout, env=env)


def test_small_swarm_reaches_its_goal_logs_every_topic_and_repeats(tmp_path):
    from repatt_ros.tools.mcap.log import read_messages
    from repatt_ros.ros.world_node import INPUTS, OUTPUTS
    runs = []
    for name in ("a", "b"):
        proc = swarm([*GOAL_ARGS, "--seed", "2", "--out", str(tmp_path / name), "--json"])
        assert proc.returncode == 0, proc.stderr[-2000:]
        summary = json.loads(proc.stdout)
        assert summary == json.loads((tmp_path / name / "summary.json").read_text())
        runs.append(summary)
    a, b = runs
    assert not a["censored"] and a["delivered"] >= a["goal"] == 6 and a["t90"] < 200
    assert a["delivered_series"][-1] == [a["t90"], a["delivered"]]
    assert a["delivered_series"] == b["delivered_series"] and a["t90"] == b["t90"]  # same seed
    png = (tmp_path / "a" / "snapshot.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    log = tmp_path / "a" / "run.mcap"
    expected = {"/clock", "/world/delivered", "/world/markers", "/world/arena_markers", "/diagnostics"} | {
        f"/robot_{i}/{t}" for i in range(4) for t in OUTPUTS + INPUTS}
    counts = {}
    delivered = []
    for topic, t, msg in read_messages(log):      # the mcap reader with mcap-ros2-support
        counts[topic] = counts.get(topic, 0) + 1
        if topic == "/world/delivered" and (not delivered or delivered[-1][1] != msg.data):
            delivered.append([round(t * 1e-9, 9), msg.data])
    assert set(counts) == expected
    assert counts["/robot_3/odom"] == a["steps"] + 1 and counts["/robot_0/cmd_vel"] == a["steps"] + 1
    assert delivered[1:] == a["delivered_series"]          # the log tells the same story
    assert counts["/world/arena_markers"] == 1             # published once, latched, recorded
    assert counts["/diagnostics"] >= 1
    rosbags = pytest.importorskip("rosbags.highlevel")
    with rosbags.AnyReader([log]) as reader:                 # an independent reader
        assert {c.topic for c in reader.connections} == expected
        markers = [c for c in reader.connections if c.topic == "/world/markers"]
        n = 0
        for conn, _, raw in reader.messages(connections=markers):
            msg = reader.deserialize(raw, conn.msgtype)
            assert {m.header.frame_id for m in msg.markers} == {"world"}
            n += 1
        assert n == counts["/world/markers"] > 0


def odom_xy(path):
    from repatt_ros.tools.mcap.log import read_messages
    return [(topic, t, round(m.pose.pose.position.x, 12), round(m.pose.pose.position.y, 12))
            for topic, t, m in read_messages(path, topics=["/robot_0/odom", "/robot_1/odom"])]


def test_processes_and_workers_run_the_same_lockstep_swarm(tmp_path):
    # one process per robot, two composed groups, everything in one process (by the local
    # bus or over DDS): one run
    args = ["--robots", "2", "--distribution", "uniform", "--world-size", "10", "--targets", "6",
            "--seed", "5", "--time-cap", "3", "--json"]
    series = {}
    for mode, extra in (("processes", ["--processes"]), ("workers", ["--workers", "2"]),
                        ("inline", ["--workers", "0"]), ("inline_dds", ["--no-local-bus"])):
        proc = swarm([*args, *extra, "--record", str(tmp_path / f"{mode}.mcap")])
        assert proc.returncode == 0, proc.stderr[-2000:]
        s = json.loads(proc.stdout)
        assert s["processes"] == {"processes": 3, "workers": 3, "inline": 1, "inline_dds": 1}[mode]
        series[mode] = odom_xy(tmp_path / f"{mode}.mcap")
    assert len(series["inline"]) == 2 * 121
    # the in-process bus (inline) and DDS (the rest) carry the same messages: one run
    assert series["processes"] == series["inline"] == series["workers"] == series["inline_dds"]


def _children_of(seed_tag):
    out = subprocess.run(["pgrep", "-f", f"controller_group.*--seed {seed_tag}"],
                         capture_output=True, text=True).stdout.split()
    return [int(p) for p in out]


class _Stderr:
    """A process's stderr read by a thread as it comes (the progress bar's updates included)."""

    SIM = re.compile(r"sim (\d+(?:\.\d+)?) s")   # the progress bar: "sim 12.3 s, 0.50x real time"

    def __init__(self, stream):
        self.chunks = []
        self.thread = threading.Thread(target=self._read, args=(stream.fileno(),), daemon=True)
        self.thread.start()

    def _read(self, fd):
        for chunk in iter(lambda: os.read(fd, 4096), b""):
            self.chunks.append(chunk)

    def text(self) -> str:
        return b"".join(self.chunks).decode(errors="replace")

    def sim_time(self) -> float:
        """Return the last simulated time (s) the progress bar showed, 0 before the first step."""
        found = self.SIM.findall(self.text())
        return float(found[-1]) if found else 0.0

    def close(self) -> str:
        self.thread.join(timeout=30)
        return self.text()


def _start_long_swarm(tmp_path, seed, extra=()):
    """Return a long run (2 robots, one controller process).

    Returns once its progress bar shows RUNNING_S of simulated time: discovery done, every lockstep input
    answered, steps taken.
    """
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-m", "repatt_ros.tools.swarm", "--robots", "2",
                             "--world-size", "10", "--targets", "6", "--seed", str(seed),
                             "--time-cap", "3000", "--workers", "1", *extra],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)
    err = _Stderr(proc.stderr)
    try:
        wait_until(lambda: err.sim_time() >= RUNNING_S or proc.poll() is not None, timeout=240,
                   what=f"{RUNNING_S} s simulated")
        assert proc.poll() is None, err.text()[-2000:]
        kids = _children_of(seed)
        assert kids, "the controller process is not running"
    except BaseException:
        proc.kill()
        proc.wait()
        raise
    return proc, kids, err


#: s simulated before a long run is interrupted (40 steps at 40 Hz: 40 /clock messages)
RUNNING_S = 1.0


def test_a_dying_controller_process_stops_the_swarm_and_is_named(tmp_path):
    import signal
    proc, kids, stderr = _start_long_swarm(tmp_path, 98761)
    os.kill(kids[0], signal.SIGKILL)
    proc.wait(timeout=240)
    err = stderr.close()
    assert proc.returncode == 1, err[-3000:]      # a crash: its faulthandler dump is in err
    assert f"controller process group_0 (pid {kids[0]}) exited with code -9" in err
    assert "Traceback" not in err


def test_ctrl_c_shuts_every_process_down_closes_the_log_and_writes_the_run_so_far(tmp_path):
    # issue 33: Ctrl-C left a complete log but no summary.json or snapshot and said nothing;
    # now they hold the run so far, the summary marked interrupted, named in one stderr line
    import signal
    import warnings
    from repatt_ros.tools.mcap.log import TruncatedLog, read_messages
    out = tmp_path / "run"
    log, summary, snapshot = out / "run.mcap", out / "summary.json", out / "snapshot.png"
    proc, kids, stderr = _start_long_swarm(tmp_path, 98762, ["--out", str(out)])
    proc.send_signal(signal.SIGINT)
    proc.wait(timeout=120)
    err = stderr.close()
    assert proc.returncode == 130 and "Traceback" not in err
    assert not _children_of(98762)                            # no orphan left behind
    with warnings.catch_warnings():
        warnings.simplefilter("error", TruncatedLog)          # a finished, indexed file
        n = sum(1 for _ in read_messages(log, topics=["/clock"]))
    assert n > 20      # RUNNING_S * 40 steps were taken before SIGINT (the last few may be unread)
    s = json.loads(summary.read_text())
    assert s["interrupted"] is True and s["t90"] is None and s["censored"] is True
    assert RUNNING_S <= s["sim_time"] < 3000 and s["steps"] >= 40 and s["record"] == str(log)
    assert snapshot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    lines = [x for x in err.replace("\r", "\n").splitlines() if x.startswith("repatt-swarm: interrupted")]
    assert len(lines) == 1, err[-2000:]
    assert all(str(p) in lines[0] for p in (log, summary, snapshot)) and '"interrupted": true' in lines[0]
