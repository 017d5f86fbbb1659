"""The recorder's log survives how a run is stopped: Ctrl-C at any moment, or a kill.

A child process records numbered messages through :class:`Recorder` (its ``tap``, the
path of the world's per-step topics) as fast as it can and sends itself SIGINT at a moment
its code does not choose (a timer).  SIGINT raises KeyboardInterrupt
wherever the child's main thread is, also in the middle of handing a batch to the writer
process: the log must still hold its summary and every message 0 .. n-1 exactly once.  A
SIGKILL of the child's process group (what repatt-turtlebot2 sends after a stop timed out)
must leave the writer to finish the file with every message that went through the pipe
(and a few messages, less than a batch, go through it within ``WRITER_IDLE_S``).
"""
import os
from pathlib import Path
import signal
import subprocess
import sys

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("mcap")

from helpers import wait_until  # noqa: E402
from repatt_ros.ros.wire import cdr  # noqa: E402
from repatt_ros.tools.mcap.log import read_messages  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
WAIT_S = 300           # s a child may take on a loaded machine
PAD = 20_000           # bytes of padding per message: batches far larger than a pipe's buffer
LIMIT = 400_000        # messages (8 GB) after which a child gives up waiting for its signal

CHILD = """
import os, signal, sys, time
from std_msgs.msg import String
from repatt_ros.ros.wire import cdr
from repatt_ros.tools.swarm.recording import Recorder, WRITER_BATCH

class NoNode:
    def create_subscription(self, *args, **kwargs):
        raise AssertionError("every topic is tapped")

path, mode, after = sys.argv[1], sys.argv[2], int(sys.argv[3])
delay = float(sys.argv[4]) if len(sys.argv) > 4 else 0.0
# SIGINT raises KeyboardInterrupt even where this process was started with SIGINT ignored
# (a background job of a non-interactive shell: Python then leaves it ignored)
signal.signal(signal.SIGINT, signal.default_int_handler)
signal.signal(signal.SIGALRM, lambda *_: os.kill(os.getpid(), signal.SIGINT))
rec = Recorder(NoNode(), path, [("/n", String)], time.monotonic, tapped=["/n"])
pad = "x" * PAD
k = 0
try:
    while True:
        rec.tap("/n", cdr.string(f"{k:08d}" + pad))
        k += 1
        if k > LIMIT:                    # the signal never came: fail, do not fill the disk
            print("no signal after", k, "messages", flush=True)
            sys.exit(2)
        if k == (after if mode == "kill" else after * WRITER_BATCH):
            if mode == "kill":           # wait until all of them went through the pipe
                while rec.writer.sent < k:
                    time.sleep(0.01)
                print("sent", k, flush=True)
                while True:              # parked until the test kills this process group
                    signal.pause()
            print("started", flush=True)
            signal.setitimer(signal.ITIMER_REAL, delay)   # SIGINT at a moment no code chooses
except KeyboardInterrupt:
    pass
rec.finish()
print("count", rec.count, flush=True)
""".replace("PAD", str(PAD)).replace("LIMIT", str(LIMIT))


def _numbers(path: Path) -> list[int]:
    return [int(cdr.read_string(raw)[:8]) for _, _, raw in read_messages(path, decode=False)]


def _summary_count(path: Path) -> int | None:
    from mcap.reader import make_reader
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    return None if summary is None or summary.statistics is None else summary.statistics.message_count


def _start(path: Path, mode: str, after: int, delay: float = 0.0) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen([sys.executable, "-c", CHILD, str(path), mode, str(after), str(delay)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            process_group=0)


@pytest.mark.parametrize("delay", [0.05, 0.13, 0.29, 0.41, 0.67, 0.83])
def test_ctrl_c_at_any_moment_leaves_every_message_once_and_the_summary(tmp_path, delay):
    path = tmp_path / "run.mcap"
    after = 1
    proc = _start(path, "int", after, delay)      # SIGINT ``delay`` s after the first batch
    assert proc.stdout.readline().strip() == "started"
    out, err = proc.communicate(timeout=WAIT_S)
    assert proc.returncode == 0, err[-2000:]
    count = int(out.split()[-1])
    assert count >= after * 512
    assert _summary_count(path) == count
    assert _numbers(path) == list(range(count))


@pytest.mark.parametrize("n", [10, 4 * 512 + 7])
def test_a_killed_recording_process_leaves_the_writer_to_finish_the_file(tmp_path, n):
    """Also when fewer than a batch were queued: they go after WRITER_IDLE_S s."""
    path = tmp_path / "run.mcap"
    proc = _start(path, "kill", n)
    line = proc.stdout.readline().split()
    assert line[0] == "sent", proc.stderr.read()[-2000:]
    os.killpg(proc.pid, signal.SIGKILL)             # its process group: the writer has its own
    proc.communicate(timeout=WAIT_S)
    assert int(line[1]) == n

    def finished():
        try:
            return _summary_count(path) is not None
        except Exception:  # noqa: BLE001 - not written yet
            return False
    wait_until(finished, WAIT_S, "the writer's summary section")
    assert _summary_count(path) == n
    assert _numbers(path) == list(range(n))
