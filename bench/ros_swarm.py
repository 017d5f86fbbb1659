#!/usr/bin/env python3
"""Benchmark of the ROS 2 + pybullet swarm: real-time factor and messages per second.

    python bench/ros_swarm.py [--robots 36] [--sim-time 20] [--json]

Measured side by side in one run, on this machine:

* ``swarm_<mode>``: the full lockstep swarm (``repatt-swarm``, the paper scenario:
  two clusters, 200 targets, 50 m, Rep-Att, idealised) for ``--sim-time`` s, with the
  controllers in one extra process (``workers_1``, the default), two (``workers_2``) or
  in the world's process (``inline``); real-time factor = simulated / wall time after
  start-up, messages = every topic message the world sent and consumed;
* where a step's time goes: ``physics`` (BulletWorld.step + observe for the same
  robots, no ROS), ``controllers`` (the 36 RobotController steps, no ROS), and
  ``rclpy_message`` (publish + take + callback of one small message on loopback,
  EventsExecutor, one process), from which ``message_floor_ms_per_step`` (the
  messages of one lockstep step at that cost) follows.

Target (issue 4): >= 2x real time for 36 robots.  The wall time of a lockstep step is
at least physics + controllers + messages x per-message cost, all in Python.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def swarm(robots: int, sim_time: float, workers: int) -> dict:
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.run([sys.executable, "-m", "repatt_ros.tools.swarm", "--robots", str(robots),
                           "--time-cap", str(sim_time), "--workers", str(workers), "--seed", "1",
                           "--json"], capture_output=True, text=True, env=env, timeout=3600)
    if proc.returncode != 0:
        raise RuntimeError(proc.stderr[-2000:])
    s = json.loads(proc.stdout.strip().splitlines()[-1])
    return {"real_time_factor": round(s["real_time_factor"], 3),
            "messages_per_s": round(s["messages_per_s"]), "messages": s["messages"],
            "steps": s["steps"], "startup_s": round(s["startup_s"], 2),
            "ms_per_step": round(1e3 * s["sim_time"] / s["real_time_factor"] / s["steps"], 2),
            "processes": s["processes"]}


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
    from repatt_ros.core.params import load_params
    from repatt_ros.core.robot_controller import RobotController
    p = load_params()
    ctrl = [RobotController(p, seed=1, robot_id=i) for i in range(robots)]
    for c in ctrl:
        c.step(1.0, 1.0, 0.0)           # compiled / warmed up
    t0 = time.perf_counter()
    for k in range(steps):
        for i, c in enumerate(ctrl):
            c.set_mic(0.1 * (k % 7), 0.0)
            c.step(1.0 + 0.01 * k, 1.0, 0.0)
    dt = (time.perf_counter() - t0) / steps
    return {"ms_per_step": round(1e3 * dt, 2), "us_per_robot_step": round(1e6 * dt / robots, 1)}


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
        node.create_subscription(Float32, "bench", lambda m: got.append(m.data), 1000)
        pub = node.create_publisher(Float32, "bench", 1000)
        ex = EventsExecutor()
        ex.add_node(node)
        end = time.time() + 10
        while pub.get_subscription_count() < 1 and time.time() < end:
            ex.spin_once(timeout_sec=0.05)
        msg = Float32()
        t0 = time.perf_counter()
        sent = 0
        while sent < n:
            for _ in range(100):
                msg.data = float(sent)
                pub.publish(msg)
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
    ap.add_argument("--sim-time", type=float, default=20.0, help="s simulated per swarm run")
    ap.add_argument("--modes", default="workers_1,workers_2,inline")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    t0 = time.time()
    out = {"robots": args.robots, "sim_time_s": args.sim_time, "cores": os.cpu_count(),
           "target_real_time_factor": 2.0}
    for mode in args.modes.split(","):
        workers = 0 if mode == "inline" else int(mode.split("_")[1])
        out[f"swarm_{mode}"] = swarm(args.robots, args.sim_time, workers)
    out["physics"] = physics(args.robots)
    out["controllers"] = controllers(args.robots)
    out["rclpy_message"] = rclpy_message()
    per_step = 11 * args.robots + 3          # 7 sensor topics + 4 command topics per robot, world topics
    out["messages_per_step"] = per_step
    out["message_floor_ms_per_step"] = round(per_step * out["rclpy_message"]["us_per_message"] / 1e3, 2)
    out["floor_ms_per_step"] = round(out["message_floor_ms_per_step"] + out["physics"]["ms_per_step"]
                                     + out["controllers"]["ms_per_step"], 2)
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
