#!/usr/bin/env python3
"""Benchmark of the ROS 2 + pybullet swarm: real-time factor and messages per second.

    python bench/ros_swarm.py [--robots 36] [--sim-time 60] [--modes inline,workers_1] [--json]
    python bench/ros_swarm.py --live [--sim-time 20] [--repeats 3] [--concurrent] [--json]

Measured side by side in one run, on this machine, after a 1-s warm-up swarm (numba's cache):

* ``swarm_<mode>``: the full lockstep swarm (``repatt-swarm``, the paper scenario:
  two clusters, 200 targets, 50 m, Rep-Att, idealised) for ``--sim-time`` s (default 60),
  with the controllers in the world's process (``inline``: messages by the local bus,
  ``inline_dds``: over DDS), one extra process (``workers_1``) or two (``workers_2``);
  real-time factor = simulated / wall time after
  start-up, messages = every topic message the world sent and consumed, and
  ``step_budget_ms``: ms per step of physics, contacts (bumpers), observe, messages out,
  messages in, controllers, recording (those of the run's main process) and other (the
  executor, DDS, callback dispatch: the rest of the wall time);
* ``swarm_record``: inline, every topic recorded (``--record``, as ``make run`` does);
  ``swarm_4``: 4 robots, 10 m, 8 targets; ``swarm_100``: 100 robots, 100 m, 556 targets
  (the paper's density) for ``--scale-sim-time`` s: the growth per robot-step from 36;
  targets (issue 10): best mode >= 2x, swarm_record >= 1x, swarm_4 >= 8x (``meets_targets``);
* where a step's time goes: ``physics`` (BulletWorld.step + observe for the same
  robots, no ROS), ``controllers`` (the 36 RobotController steps, no ROS; ``batched``: in
  one call of the core, as the composed controllers step), and
  ``rclpy_message`` (publish + take + callback of one small message on loopback, as CDR
  bytes the way the nodes send them, EventsExecutor, one process), from which
  ``message_floor_ms_per_step`` (the messages of one lockstep step at that cost) follows.

``--live``: instead, the cost of ``repatt-swarm --live`` (issue 14: at most 10 %): a
4-robot lockstep run (composed, seed 1) of ``--sim-time`` s without the live view, with it
(no viewer) and with it and a viewer subscribed to every channel, interleaved
``--repeats`` times after one warm-up run (the numba cache; ``--concurrent``: the three of
a repeat at the same time, sharing the load of a busy machine); wall and CPU times in s,
medians; and ``tick``: the time of one update of the view for 36 robots, in process.

The wall time of a lockstep step is at least physics + controllers + messages x
per-message cost, all in Python.
"""
from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import subprocess
import sys
import time

ROOT = Path(__file__).resolve().parent.parent


#: the swarms bench/ab.py runs side by side (its ``ros_*`` cases): keyword arguments of :func:`swarm_args`
AB_SWARMS = {
    "ros_36": {"robots": 36, "world_size": 50.0, "targets": 200},
    "ros_36_record": {"robots": 36, "world_size": 50.0, "targets": 200, "record": True},
    "ros_100": {"robots": 100, "world_size": 100.0, "targets": 556},
}


def swarm_args(robots: int, sim_time: float, workers: int = 0, world_size: float = 50.0,
               targets: int = 200, record=None, local_bus: bool = True) -> list[str]:
    """Return the ``repatt-swarm`` arguments of one bench run (seed 1, Rep-Att, two clusters, ``--json``).

    ``record``: the MCAP file to record every topic into (None: no recording).  Options every
    revision since the swarm's ``--workers`` has (bench/ab.py runs them in old trees too).
    """
    argv = ["--robots", str(robots), "--world-size", str(world_size), "--targets", str(targets),
            "--time-cap", str(sim_time), "--workers", str(workers), "--seed", "1", "--json"]
    argv += ["--record", str(record)] if record else []
    argv += [] if local_bus else ["--no-local-bus"]
    return argv


def swarm(robots: int, sim_time: float, workers: int, world_size: float = 50.0, targets: int = 200,
          record: bool = False, local_bus: bool = True) -> dict:
    """One ``repatt-swarm`` run (seed 1, Rep-Att, two clusters); its speed and step budget (ms)."""
    import tempfile
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    with tempfile.TemporaryDirectory() as tmp:
        argv = [sys.executable, "-m", "repatt_ros.tools.swarm"] + swarm_args(
            robots, sim_time, workers, world_size, targets, Path(tmp) / "run.mcap" if record else None,
            local_bus)
        proc = subprocess.run(argv, capture_output=True, text=True, env=env, timeout=3600)
        log_bytes = (Path(tmp) / "run.mcap").stat().st_size if record else None
    if proc.returncode != 0:
        raise RuntimeError(proc.stderr[-2000:])
    s = json.loads(proc.stdout)
    ms = 1e3 * s["sim_time"] / s["real_time_factor"] / s["steps"]
    out = {"real_time_factor": round(s["real_time_factor"], 3), "robots": robots,
           "world_size_m": world_size, "targets": targets,
           "messages_per_s": round(s["messages_per_s"]), "messages": s["messages"],
           "steps": s["steps"], "startup_s": round(s["startup_s"], 2), "ms_per_step": round(ms, 2),
           "us_per_robot_step": round(1e3 * ms / robots, 1), "processes": s["processes"],
           "step_budget_ms": s["step_budget_ms"]}
    if record:
        out["log_bytes"] = log_bytes
    return out


def _viewer(proc, counts: dict) -> None:
    """Be a Foxglove viewer of ``proc`` (a ``repatt-swarm --live 0``) until it closes.

    Reads the port from its stderr, subscribes to every channel and counts the messages.
    """
    import re
    import struct
    from websockets.sync.client import connect
    for line in proc.stderr:
        m = re.search(r"ws://localhost:(\d+)", line)
        if m:
            break
    else:
        return
    try:
        with connect(f"ws://127.0.0.1:{m.group(1)}",
                     subprotocols=["foxglove.websocket.v1", "foxglove.sdk.v1"]) as ws:
            while True:
                data = ws.recv(timeout=600)
                if isinstance(data, str):
                    msg = json.loads(data)
                    if msg["op"] == "advertise":
                        ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                            {"id": c["id"], "channelId": c["id"]} for c in msg["channels"]]}))
                elif data[0] == 1:
                    counts["messages"] = counts.get("messages", 0) + 1
                    counts["bytes"] = counts.get("bytes", 0) + len(data)
                    counts["last_log_time_s"] = struct.unpack_from("<Q", data, 5)[0] / 1e9
    except Exception:  # noqa: BLE001 - the run ended: the server closed the connection
        pass


def live_run(robots: int, sim_time: float, live: str) -> dict:
    """Run one composed lockstep swarm; return its wall times (s).

    ``live``: "off", "server" (``--live 0``) or "viewer" (and a client subscribed to every channel).
    """
    import threading
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    argv = [sys.executable, "-m", "repatt_ros.tools.swarm", "--robots", str(robots),
            "--time-cap", str(sim_time), "--seed", "1", "--json", "--no-progress"]
    argv += [] if live == "off" else ["--live", "0"]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    counts: dict = {}
    reader = threading.Thread(target=_viewer if live == "viewer" else
                              (lambda p, c: c.update(stderr=p.stderr.read())), args=(proc, counts))
    reader.start()
    out = proc.stdout.read()
    _, status, usage = os.wait4(proc.pid, 0)     # CPU time: steadier than wall on a busy machine
    proc.returncode = os.waitstatus_to_exitcode(status)
    reader.join()
    if proc.returncode != 0:
        raise RuntimeError(f"{live}: exit {proc.returncode}: {counts.get('stderr', '')[-2000:]}")
    s = json.loads(out)
    run_wall = s["sim_time"] / s["real_time_factor"]
    return {"wall_time_s": round(s["wall_time"], 2), "run_wall_s": round(run_wall, 2),
            "cpu_s": round(usage.ru_utime + usage.ru_stime, 2), "steps": s["steps"],
            **({"viewer": counts} if live == "viewer" else {})}


def live_tick(robots: int, ticks: int = 300) -> dict:
    """Time one update of the live view (:meth:`LiveView.tick`) in this process.

    The world: the paper scenario's with ``robots``; without and with a viewer subscribed
    to every channel; the fraction of wall time the view takes at its rate follows.
    """
    import threading
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("ROS_DOMAIN_ID", str(180 + os.getpid() % 20))
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.parameter import Parameter
    from repatt_ros.ros.world_node import WorldNode
    from repatt_ros.tools.live.view import LIVE_PERIOD_S, LiveView
    rclpy.init()
    out = {"robots": robots, "period_s": LIVE_PERIOD_S}
    try:
        world = WorldNode(parameter_overrides=[Parameter("robots", value=robots)])
        view = LiveView(world, 0, period=3600.0)          # ticks by hand only
        ex = EventsExecutor()
        for n in (world, view.node):
            ex.add_node(n)
        world.markers_pub.publish(world.markers(world.world.observe(), world.stamp()))
        end = time.time() + 30
        while len(view.latest) < len(view.markers) and time.time() < end:
            ex.spin_once(timeout_sec=0.05)
        out["marker_bytes"] = {t: len(b) for t, b in view.latest.items()}
        viewer = {"messages": 0}
        for case in ("no_viewer", "viewer"):
            if case == "viewer":
                threading.Thread(target=_tick_viewer, args=(view.port, viewer), daemon=True).start()
                while viewer["messages"] < 1 and time.time() < end + 30:
                    view.tick()
                    time.sleep(0.05)
            t0 = time.perf_counter()
            for _ in range(ticks):
                view.tick()
            ms = 1e3 * (time.perf_counter() - t0) / ticks
            out[f"{case}_ms_per_tick"] = round(ms, 3)
            out[f"{case}_wall_fraction"] = round(ms / 1e3 / LIVE_PERIOD_S, 5)
        out["viewer_messages"] = viewer["messages"]
        view.close()
        view.node.destroy_node()
        world.destroy_node()
    finally:
        rclpy.shutdown()
    return out


def _tick_viewer(port: int, counts: dict) -> None:
    """Be a Foxglove client on ``port`` subscribed to every channel; count the messages."""
    from websockets.exceptions import ConnectionClosed
    from websockets.sync.client import connect
    with connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.websocket.v1", "foxglove.sdk.v1"]) as ws:
        try:
            while True:
                data = ws.recv(timeout=600)
                if isinstance(data, str):
                    msg = json.loads(data)
                    if msg["op"] == "advertise":
                        ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                            {"id": c["id"], "channelId": c["id"]} for c in msg["channels"]]}))
                else:
                    counts["messages"] += data[0] == 1
        except ConnectionClosed:          # the view was closed
            pass


def live_overhead(robots: int, sim_time: float, repeats: int, concurrent: bool = False) -> dict:
    """Run without / with ``--live`` (no viewer / a viewer), interleaved; return the medians.

    The overhead of each: its run wall time after start-up relative to the run without.
    ``concurrent``: the three kinds of each repeat run at the same time, so that they share
    whatever else loads the machine.
    """
    import statistics
    import threading
    live_run(robots, min(sim_time, 5.0), "off")            # warm-up: compiles the numba cache
    runs: dict = {"off": [], "server": [], "viewer": []}
    for _ in range(repeats):
        if not concurrent:
            for mode in runs:
                runs[mode].append(live_run(robots, sim_time, mode))
            continue
        threads = [threading.Thread(target=lambda m=m: runs[m].append(live_run(robots, sim_time, m)))
                   for m in runs]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    out = {"robots": robots, "sim_time_s": sim_time, "repeats": repeats, "concurrent": concurrent,
           "runs": runs}
    base = statistics.median(r["run_wall_s"] for r in runs["off"])
    for mode, rs in runs.items():
        med = statistics.median(r["run_wall_s"] for r in rs)
        out[f"{mode}_run_wall_s"] = round(med, 2)
        out[f"{mode}_wall_time_s"] = round(statistics.median(r["wall_time_s"] for r in rs), 2)
        out[f"{mode}_cpu_s"] = round(statistics.median(r["cpu_s"] for r in rs), 2)
        out[f"{mode}_overhead"] = round(med / base - 1.0, 3)
    return out


def physics(robots: int, steps: int = 200) -> dict:
    from repatt_ros.core.params import load_params
    from repatt_ros.core.policy import make_command
    from sim_world.bullet.world import BulletWorld
    with BulletWorld(load_params(overrides={"world.robots": robots}), seed=1) as w:
        cmd = make_command(robots)
        cmd.linear[:] = 0.605
        cmd.angular[::2] = 0.5
        t0 = time.perf_counter()
        for _ in range(steps):
            w.step(cmd)
            w.observe()
        dt = (time.perf_counter() - t0) / steps
    return {"ms_per_step": round(1e3 * dt, 2), "real_time_factor": round(w.p.dt / dt, 2)}


def controllers(robots: int, steps: int = 400) -> dict:
    """Time the robots' RobotController steps, one core call each and (``batched``) one for all."""
    from repatt_ros.core.params import load_params
    from repatt_ros.core.robot_controller import ControllerBatch, RobotController
    p = load_params()
    out = {}
    for batched in (False, True):
        ctrl = [RobotController(p, seed=1, robot_id=i) for i in range(robots)]
        batch = ControllerBatch(ctrl) if batched else None
        for c in ctrl:
            c.step(1.0, 1.0, 0.0)           # compiled / warmed up
        if batch is not None:
            batch.step()
        t0 = time.perf_counter()
        for k in range(steps):
            for c in ctrl:
                c.set_mic(0.1 * (k % 7), 0.0)
                if batch is None:
                    c.step(1.0 + 0.01 * k, 1.0, 0.0)
                else:
                    c.prepare(1.0 + 0.01 * k, 1.0, 0.0)
            if batch is not None:
                batch.step()
        dt = (time.perf_counter() - t0) / steps
        part = {"ms_per_step": round(1e3 * dt, 2), "us_per_robot_step": round(1e6 * dt / robots, 1)}
        out.update(part if not batched else {"batched": part})
    return out


def rclpy_message(n: int = 20000) -> dict:
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("ROS_DOMAIN_ID", str(180 + os.getpid() % 20))
    import rclpy
    from rclpy.experimental import EventsExecutor
    from std_msgs.msg import Float32
    rclpy.init()
    try:
        node = rclpy.create_node("bench_msgs")
        got = []
        node.create_subscription(Float32, "bench", got.append, 1000, raw=True)   # as the nodes: CDR
        pub = node.create_publisher(Float32, "bench", 1000)
        ex = EventsExecutor()
        ex.add_node(node)
        end = time.time() + 10
        while pub.get_subscription_count() < 1 and time.time() < end:
            ex.spin_once(timeout_sec=0.05)
        from repatt_ros.ros.wire import cdr
        t0 = time.perf_counter()
        sent = 0
        while sent < n:
            for _ in range(100):
                pub.publish(cdr.float32(float(sent)))
                sent += 1
            while len(got) < sent - 200:
                ex.spin_once(timeout_sec=0.01)
        while len(got) < n and time.perf_counter() - t0 < 30:
            ex.spin_once(timeout_sec=0.01)
        dt = (time.perf_counter() - t0) / n
        node.destroy_node()
    finally:
        rclpy.shutdown()
    return {"us_per_message": round(1e6 * dt, 1), "received": len(got)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--robots", type=int, default=36)
    ap.add_argument("--sim-time", type=float, default=60.0, help="s simulated per swarm run")
    ap.add_argument("--modes", default="inline,inline_dds,workers_1")
    ap.add_argument("--scale-sim-time", type=float, default=20.0,
                    help="s simulated by swarm_100 (100 robots, 100 m, 556 targets)")
    ap.add_argument("--no-extra", action="store_true",
                    help="only the --modes runs and the parts (no swarm_record, swarm_4, swarm_100)")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--live", action="store_true",
                    help="measure repatt-swarm --live instead (4 robots unless --robots is given)")
    ap.add_argument("--repeats", type=int, default=3, help="runs of each kind with --live")
    ap.add_argument("--concurrent", action="store_true",
                    help="with --live: the three kinds of each repeat at the same time (a busy machine)")
    args = ap.parse_args(argv)
    t0 = time.time()
    given = argv if argv is not None else sys.argv
    if args.live and "--sim-time" not in given:
        args.sim_time = 20.0
    if args.live:
        robots = args.robots if "--robots" in (argv if argv is not None else sys.argv) else 4
        out = {"tick": live_tick(36)}                        # the paper's swarm: the largest
        out.update(live_overhead(robots, args.sim_time, args.repeats, args.concurrent))
        out["wall_time_s"] = round(time.time() - t0, 1)
        print(json.dumps(out) if args.json else
              "\n".join(f"{k}: {v}" for k, v in out.items() if k != "runs"))
        return 0
    out = {"robots": args.robots, "sim_time_s": args.sim_time, "cores": os.cpu_count(),
           "target_real_time_factor": 2.0}
    swarm(4, 1.0, 0, world_size=10.0, targets=8)     # warm-up: numba's cache, not measured
    for mode in args.modes.split(","):
        workers = int(mode.split("_")[1]) if mode.startswith("workers_") else 0
        out[f"swarm_{mode}"] = swarm(args.robots, args.sim_time, workers, local_bus=mode != "inline_dds")
    if not args.no_extra:
        out["swarm_record"] = swarm(args.robots, args.sim_time, 0, record=True)   # as make run does
        out["swarm_4"] = swarm(4, args.sim_time, 0, world_size=10.0, targets=8)
        out["swarm_100"] = swarm(100, args.scale_sim_time, 0, world_size=100.0, targets=556)
        out["targets"] = {"swarm_best": 2.0, "swarm_record": 1.0, "swarm_4": 8.0}
        best = max(v["real_time_factor"] for k, v in out.items()
                   if k.startswith("swarm_") and k[6:] in args.modes.split(","))
        out["meets_targets"] = {"swarm_best": best >= 2.0,
                                "swarm_record": out["swarm_record"]["real_time_factor"] >= 1.0,
                                "swarm_4": out["swarm_4"]["real_time_factor"] >= 8.0}
    out["physics"] = physics(args.robots)
    out["controllers"] = controllers(args.robots)
    out["rclpy_message"] = rclpy_message()
    per_step = 11 * args.robots + 3          # 7 sensor topics + 4 command topics per robot, world topics
    out["messages_per_step"] = per_step
    out["message_floor_ms_per_step"] = round(per_step * out["rclpy_message"]["us_per_message"] / 1e3, 2)
    out["floor_ms_per_step"] = round(out["message_floor_ms_per_step"] + out["physics"]["ms_per_step"]
                                     + out["controllers"]["batched"]["ms_per_step"], 2)
    out["floor_real_time_factor"] = round(25.0 / out["floor_ms_per_step"], 2)
    out["wall_time_s"] = round(time.time() - t0, 1)
    if args.json:
        print(json.dumps(out))
    else:
        for k, v in out.items():
            print(f"{k}: {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
