"""repatt-swarm --live: a Foxglove WebSocket client sees the swarm's channels and its markers."""
import json
import os
from pathlib import Path
import re
import signal
import socket
import struct
import subprocess
import sys
import threading

import pytest

from helpers import wait_until

pytest.importorskip("rclpy")
pytest.importorskip("foxglove")
ws_client = pytest.importorskip("websockets.sync.client")

ROOT = Path(__file__).resolve().parents[2]
#: the protocol's first name (what clients before foxglove-sdk offer) and foxglove-sdk's name
OLD_NAME, SDK_NAME = "foxglove.websocket.v1", "foxglove.sdk.v1"
#: server -> client binary opcode of a message on a subscription
MESSAGE_DATA = 0x01
#: s of wall time any one condition may take on a loaded machine (a failing test pays it)
TIMEOUT_S = 120.0


def start_swarm(*extra):
    """Start a 2-robot repatt-swarm (10 m arena, paced to the wall clock, long cap) with ``extra``."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.Popen(
        [sys.executable, "-m", "repatt_ros.tools.swarm", "--robots", "2", "--distribution", "uniform",
         "--world-size", "10", "--targets", "6", "--seed", "5", "--time-cap", "3000", "--realtime",
         "--no-progress", "--domain-id", os.environ["ROS_DOMAIN_ID"], *extra],
        stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env)


class StderrLines:
    """The lines of a process's stderr, read by a thread (the test waits on them)."""

    def __init__(self, proc):
        self.lines = []
        self.thread = threading.Thread(target=lambda: self.lines.extend(proc.stderr), daemon=True)
        self.thread.start()

    def port(self):
        for line in self.lines:
            m = re.search(r"live view on ws://localhost:(\d+)", line)
            if m:
                return int(m.group(1))
        return None

    def text(self):
        return "".join(self.lines)


def decoders(channel):
    from mcap_ros2._dynamic import generate_dynamic
    return generate_dynamic(channel["schemaName"], channel["schema"])[channel["schemaName"]]


def test_live_view_serves_channels_and_markers():
    from repatt_ros.core.policy import STATE_NAMES
    from repatt_ros.ros.wire import topics
    from repatt_ros.ros.markers import apply_markers, arena_half_sizes
    proc = start_swarm("--live", "0")
    err = StderrLines(proc)
    try:
        wait_until(lambda: err.port() is not None or proc.poll() is not None, TIMEOUT_S,
                   "the live view's address on stderr")
        assert err.port() is not None, err.text()[-2000:]
        with ws_client.connect(f"ws://127.0.0.1:{err.port()}", subprotocols=[OLD_NAME],
                               open_timeout=TIMEOUT_S, max_size=None) as ws:
            assert ws.subprotocol == OLD_NAME          # only the old name offered: accepted
            channels = {}
            expected = {topics.MARKERS_TOPIC, topics.ARENA_MARKERS_TOPIC, topics.DELIVERED_TOPIC,
                        "/robot_0/state", "/robot_1/state"}
            while not expected <= set(channels):
                msg = json.loads(ws.recv(timeout=TIMEOUT_S))
                if msg["op"] == "advertise":
                    channels.update({c["topic"]: c for c in msg["channels"]})
            assert channels[topics.MARKERS_TOPIC]["schemaName"] == "visualization_msgs/msg/MarkerArray"
            assert channels["/robot_1/state"]["schemaName"] == "std_msgs/msg/String"
            assert channels[topics.DELIVERED_TOPIC]["schemaName"] == "std_msgs/msg/Int32"
            assert {c["encoding"] for c in channels.values()} == {"cdr"}
            wanted = [c for c in channels.values()                 # every marker topic, plus these
                      if c["schemaName"].endswith("MarkerArray")
                      or c["topic"] in ("/robot_0/state", topics.DELIVERED_TOPIC)]
            ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": k, "channelId": c["id"]} for k, c in enumerate(wanted)]}))
            decode = [decoders(c) for c in wanted]
            store, got = {}, {}
            while not (("robots", 1) in store and arena_half_sizes(store) and len(got) == len(wanted)):
                data = ws.recv(timeout=TIMEOUT_S)
                if not isinstance(data, bytes) or data[0] != MESSAGE_DATA:
                    continue
                sub, _log_time = struct.unpack_from("<IQ", data, 1)
                message = decode[sub](data[13:])
                got[wanted[sub]["topic"]] = message
                if wanted[sub]["schemaName"].endswith("MarkerArray"):
                    apply_markers(store, message)
        for offered in ([SDK_NAME], [OLD_NAME, SDK_NAME]):      # the SDK's name, and both
            with ws_client.connect(f"ws://127.0.0.1:{err.port()}", subprotocols=offered,
                                   open_timeout=TIMEOUT_S, max_size=None) as ws:
                assert ws.subprotocol in offered
                first = json.loads(ws.recv(timeout=TIMEOUT_S))
                assert first["op"] == "serverInfo" and first["name"] == "repatt-swarm"
        assert arena_half_sizes(store) == pytest.approx((5.0, 5.0))      # --world-size 10
        robots = {mid: m for (ns, mid), m in store.items() if ns == "robots"}
        assert sorted(robots) == [0, 1]
        for m in robots.values():
            assert m.header.frame_id == topics.WORLD_FRAME
            assert abs(m.pose.position.x) < 5.0 and abs(m.pose.position.y) < 5.0
        latched = {}                      # published before the view subscribed: transient-local
        apply_markers(latched, got[topics.ARENA_MARKERS_TOPIC])
        assert arena_half_sizes(latched) == pytest.approx((5.0, 5.0))
        assert got["/robot_0/state"].data in STATE_NAMES
        assert 0 <= got[topics.DELIVERED_TOPIC].data <= 6
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        code = proc.wait(timeout=TIMEOUT_S)
        err.thread.join(timeout=TIMEOUT_S)
    assert code == 130 and "Traceback" not in err.text(), err.text()[-2000:]


def test_live_view_on_a_taken_port_exits_2_naming_it():
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        proc = start_swarm("--live", str(port))
        _, err = proc.communicate(timeout=300)
    assert proc.returncode == 2, err[-2000:]
    assert f"--live: cannot serve on 127.0.0.1:{port}" in err and "Traceback" not in err


def test_live_flag_defaults_to_8765():
    from repatt_ros.tools.swarm.cli import build_parser
    parse = build_parser().parse_args
    assert parse([]).live is None
    assert parse(["--live"]).live == 8765
    assert parse(["--live", "--json"]).live == 8765 and parse(["--live", "--json"]).json
    assert parse(["--live", "9001"]).live == 9001
