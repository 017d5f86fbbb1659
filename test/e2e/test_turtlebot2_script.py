"""``scripts/turtlebot2.py --sim``: the Turtlebot2 run rehearsed with world_node in place of the robot.

The script starts the project's recorder, a free-running world_node and controller_node
with config/turtlebot2_real.yaml, prefixes every process's output, and leaves the log,
the parameter file and a summary side by side in ``--out``; it stops after ``--duration``
or on Ctrl-C (SIGINT, exit 0) with every child process gone.
"""
import json
import os
from pathlib import Path
import re
import signal
import subprocess
import sys
import threading

import pytest
import yaml

pytest.importorskip("rclpy")
pytest.importorskip("pybullet")
pytest.importorskip("mcap")
from helpers import wait_until  # noqa: E402
from repatt_ros.core.params import load_params  # noqa: E402
from repatt_ros.tools.mcap.log import read_messages  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "turtlebot2.py"
PARAMS = ROOT / "config" / "turtlebot2_real.yaml"
RUN_S = 600          # s of wall time a whole run may take on a loaded machine
PREFIXED = re.compile(r"^\[(\w+)\] ")


def _read(path: Path) -> dict:
    """{topic: [message]} of the log (every message decoded)."""
    out = {}
    for topic, _, msg in read_messages(path):
        out.setdefault(topic, []).append(msg)
    return out


def _prefixes(lines) -> set:
    assert lines, "no output"
    bad = [line for line in lines if not PREFIXED.match(line)]
    assert not bad, f"lines without a [name] prefix: {bad[:5]}"
    return {PREFIXED.match(line).group(1) for line in lines}


def _check_side_by_side(out: Path) -> dict:
    """Check that the log, the parameter file (same bytes), the world's file and the summary lie side by side.

    Returns the summary.
    """
    assert (out / "run.mcap").is_file()
    assert (out / PARAMS.name).read_bytes() == PARAMS.read_bytes()
    assert (out / "sim_world.yaml").is_file() and (out / "logs" / "controller.log").is_file()
    return json.loads((out / "summary.json").read_text())


def _gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return Path(f"/proc/{pid}/stat").read_text().split()[2] == "Z"   # a zombie is not running


def test_a_sim_run_of_given_duration_leaves_log_and_params_side_by_side(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, str(SCRIPT), "--sim", "--duration", "3", "--out", str(out)],
                          capture_output=True, text=True, timeout=RUN_S, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    lines = proc.stdout.splitlines()
    assert {"turtlebot2", "recorder", "world", "controller"} <= _prefixes(lines)
    # the controller's own line (free-running), and the robot ran before the stop
    assert any(line.startswith("[controller] ") and "free-running" in line for line in lines)
    assert any(line.startswith("[recorder] robot_0 running") for line in lines)
    summary = _check_side_by_side(out)
    assert summary["mode"] == "sim" and summary["exit_code"] == 0
    assert summary["stopped"] == "--duration 3 s" and summary["params_file"] == PARAMS.name
    skipped = {s["what"] for s in summary["skipped"]}
    assert skipped == {"kobuki", "kobuki_bridge", "mic_driver_node", "ros2 bag record"}
    # the world of the virtual walls (5 m x 3 m) plus 1 m on each side: its one params file
    # (config/params.yaml layout), the only one its world_node reads (-p params_file:=)
    world = load_params(out / "sim_world.yaml")
    assert world.as_dict() == yaml.safe_load((out / "sim_world.yaml").read_text())   # every key
    assert (world.world.size, world.world.arena_height, world.world.robots) == (7.0, 5.0, 1)
    assert world.robot.speed == 0.1 and world.world.source_signal == "attraction"
    start = [line for line in lines if line.startswith("[turtlebot2] starting world: ")]
    assert len(start) == 1 and start[0].endswith(
        f"-p params_file:={out / 'sim_world.yaml'} -p lockstep:=false -p wait_for_subscribers:=2")
    log = _read(out / "run.mcap")
    cmd = log["/robot_0/cmd_vel"]
    assert len(cmd) > 0 and len(log["/robot_0/mic/attraction"]) > 0
    assert summary["messages"]["/robot_0/cmd_vel"] == len(cmd)
    # the file's robot.speed (0.1 m/s) drives the robot: every command is 0 or 0.1 m/s forward
    assert max(m.linear.x for m in cmd) == pytest.approx(0.1)
    assert all(m.linear.x == pytest.approx(0.0) or m.linear.x == pytest.approx(0.1) for m in cmd)


def test_a_rehearsal_is_re_executed_by_repatt_replay_check_from_its_first_step(tmp_path):
    # docs/real_robot.md: `repatt-replay check OUT/run.mcap --robot 0 --no-lockstep` re-runs a
    # rehearsal.  The world's clock starts once the controller and the recorder listen, and
    # the controller listens once the world and the recorder hear it (wait_for_subscribers
    # 2 each), so the log holds every step from step 0 (issue 33: it lacked the first ~2 s)
    out = tmp_path / "run"
    bin_dir = Path(sys.executable).parent
    proc = subprocess.run([str(bin_dir / "repatt-turtlebot2"), "--sim", "--duration", "3", "--out", str(out)],
                          capture_output=True, text=True, timeout=RUN_S, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    start = [x for x in proc.stdout.splitlines() if x.startswith("[turtlebot2] starting controller: ")]
    assert len(start) == 1 and "-p wait_for_subscribers:=2" in start[0]
    check = [str(bin_dir / "repatt-replay"), "check", str(out / "run.mcap"), "--robot", "0", "--no-lockstep"]
    res = subprocess.run(check, capture_output=True, text=True, timeout=RUN_S)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "decisions identical to the recording" in res.stdout
    res = subprocess.run([*check, "--json"], capture_output=True, text=True, timeout=RUN_S)
    assert res.returncode == 0, res.stdout + res.stderr
    robot = json.loads(res.stdout)["robots"]["0"]
    assert robot["match"] and robot["unrecorded_steps"] == 0 and robot["steps"] > 40
    odom = _read(out / "run.mcap")["/robot_0/odom"]
    assert (odom[0].header.stamp.sec, odom[0].header.stamp.nanosec) == (0, 0)     # step 0 is in the log


def test_ctrl_c_stops_every_process_and_leaves_a_readable_log(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, str(SCRIPT), "--sim", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=tmp_path)
    lines = []
    reader = threading.Thread(target=lambda: lines.extend(iter(proc.stdout.readline, "")), daemon=True)
    reader.start()
    try:
        wait_until(lambda: any(line.startswith("[turtlebot2] the robot runs") for line in lines)
                   or proc.poll() is not None, RUN_S, "the robot to run")
        assert proc.poll() is None, "".join(lines[-20:])
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=RUN_S) == 0, "".join(lines[-20:])
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    reader.join(timeout=30)
    assert {"turtlebot2", "recorder", "world", "controller"} <= _prefixes([x.rstrip("\n") for x in lines])
    summary = _check_side_by_side(out)
    assert summary["stopped"] == "SIGINT" and summary["exit_code"] == 0
    pids = {p["name"]: p["pid"] for p in summary["processes"]}
    assert set(pids) == {"recorder", "world", "controller"}
    assert all(_gone(pid) for pid in pids.values())
    log = _read(out / "run.mcap")          # closed cleanly: read through its summary
    assert len(log["/robot_0/cmd_vel"]) > 0 and len(log["/robot_0/odom"]) > 0
    assert summary["messages"]["/robot_0/odom"] == len(log["/robot_0/odom"])


def _executable(path: Path, text: str = "#!/bin/sh\nexit 0\n") -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    path.chmod(0o755)


@pytest.mark.parametrize("installed", [False, True])
def test_the_robot_plan_uses_the_driver_and_ros2_bag_where_installed(tmp_path, installed):
    # --dry-run prints the plan: with kobuki_node and ros2 + rosbag2_storage_mcap in the
    # ament index the driver and ros2 bag record are started, else they are skipped (named)
    env = dict(os.environ, AMENT_PREFIX_PATH=str(tmp_path / "prefix"), PATH=os.environ["PATH"])
    if installed:
        _executable(tmp_path / "prefix" / "lib" / "kobuki_node" / "kobuki_ros_node")
        index = tmp_path / "prefix" / "share" / "ament_index" / "resource_index" / "packages"
        index.mkdir(parents=True)
        (index / "rosbag2_storage_mcap").write_text("")
        _executable(tmp_path / "bin" / "ros2")
        env["PATH"] = f"{tmp_path / 'bin'}{os.pathsep}{env['PATH']}"
    proc = subprocess.run([sys.executable, str(SCRIPT), "--dry-run", "--out", str(tmp_path / "run"),
                           "--seed", "7"], capture_output=True, text=True, env=env, timeout=RUN_S)
    assert proc.returncode == 0, proc.stderr
    starts = re.finditer(r"\[turtlebot2\] would start (\w+): (.*)", proc.stdout)
    plan = {m.group(1): m.group(2) for m in starts}
    skipped = re.findall(r"\[turtlebot2\] skipped ([\w ]+):", proc.stdout)
    copy = str(tmp_path / "run" / PARAMS.name)
    for name in ("bridge", "mic", "controller"):
        assert f"-r __ns:=/robot_0 --params-file {copy}" in plan[name]
    assert plan["controller"].endswith("-p seed:=7")
    if installed:
        assert list(plan) == ["kobuki", "bridge", "mic", "bag", "monitor", "controller"]
        assert plan["kobuki"].endswith(f"kobuki_ros_node --ros-args -r __node:=kobuki --params-file {copy}")
        assert plan["bag"].startswith(f"ros2 bag record -s mcap -o {tmp_path / 'run' / 'bag'} ")
        assert "/robot_0/cmd_vel" in plan["bag"] and "/commands/velocity" in plan["bag"]
        assert "--reset-odometry" in plan["monitor"] and skipped == []
    else:
        assert list(plan) == ["bridge", "mic", "recorder", "controller"]
        assert "--record" in plan["recorder"] and "--reset-odometry" not in plan["recorder"]
        assert skipped == ["kobuki", "ros2 bag record"]
    assert not (tmp_path / "run").exists()          # a dry run writes nothing
