"""A full disk while recording: one line naming the file and the time, a clean stop, a readable log.

The disk is faked: the recorder's file object (``mcap_log._TrackedFile._put``, its one
write call) accepts a budget of bytes, writes part of the write that crosses it and then
raises ``OSError(ENOSPC)``, as a full filesystem does.
"""
import errno
import json
import os
from pathlib import Path
import subprocess
import sys
import warnings

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("mcap_ros2")

from std_msgs.msg import Float32  # noqa: E402

from repatt_ros.tools.mcap import log as mcap_log  # noqa: E402
from repatt_ros.tools.mcap.log import McapRecorder, read_messages, RecordingFailed, TruncatedLog  # noqa: E402
from repatt_ros.tools.replay import summarize  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]

#: the fake disk, also run inside repatt-swarm (see test_swarm_stops_cleanly_on_a_full_disk)
FULL_DISK = """
import errno
from repatt_ros.tools.mcap import log as mcap_log

def install(budget):
    state = {"left": budget}
    def put(self, view):
        if state["left"] <= 0:
            raise OSError(errno.ENOSPC, "No space left on device")
        n = min(len(view), state["left"])
        n = self._raw.write(view[:n])
        state["left"] -= n
        return n
    mcap_log._TrackedFile._put = put
"""


def fake_disk(monkeypatch, budget):
    ns = {}
    exec(FULL_DISK, ns)
    monkeypatch.setattr(mcap_log._TrackedFile, "_put", mcap_log._TrackedFile._put)
    ns["install"](budget)


def test_recorder_stops_at_a_full_disk_and_the_log_reads_up_to_there(tmp_path, monkeypatch):
    path = tmp_path / "full.mcap"
    fake_disk(monkeypatch, 20_000)
    rec = McapRecorder(path, chunk_size=4096, compression="none")
    k = 0
    with pytest.raises(RecordingFailed) as failed:
        while k < 100_000:
            rec.write("/x", Float32(data=float(k)), k * 1_000_000)    # 1 ms of log time apart
            k += 1
    text = str(failed.value)
    assert str(path) in text and "No space left on device" in text
    assert f"at log time {(k - 1) * 1e-3:.3f} s" in text                    # the last one written
    assert "\n" not in text
    rec.write("/x", Float32(data=-1.0), k * 1_000_000)                       # ignored after that
    rec.close()                                                              # quiet, idempotent
    assert rec.failed is failed.value
    # cut back to the last complete write: nothing half written is left in the file
    assert path.stat().st_size == rec._file.end < 20_000
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        values = [m.data for _, _, m in read_messages(path, topics=["/x"])]
    notes = [str(w.message) for w in caught]
    assert len(notes) == 1 and "no summary" in notes[0] and "all complete records" in notes[0]
    assert issubclass(caught[0].category, TruncatedLog)
    # every complete chunk: lost are at most the chunk being written and the one being built
    # (4 KiB chunks of 39-byte message records: 31 bytes of record header, 8 of CDR)
    assert 0 < len(values) < k and values == [float(i) for i in range(len(values))]
    assert k - len(values) <= 2 * 4096 // 39 + 2


def test_room_freed_by_the_cut_back_gets_the_summary_section(tmp_path, monkeypatch):
    """The write that fills the disk fails; cutting it back frees its room for the summary."""
    path = tmp_path / "freed.mcap"
    state = {"left": 20_000}
    raw_put = mcap_log._TrackedFile._put

    def put(self, view):
        if state["left"] is not None and len(view) > state["left"]:
            raw_put(self, view[:state["left"]])          # a partial write, then the error
            state["left"] = None                         # the partial write is cut back: room again
            raise OSError(errno.ENOSPC, "No space left on device")
        if state["left"] is not None:
            state["left"] -= len(view)
        return raw_put(self, view)

    monkeypatch.setattr(mcap_log._TrackedFile, "_put", put)
    rec = McapRecorder(path, chunk_size=4096, compression="none")
    k = 0
    with pytest.raises(RecordingFailed, match="with its summary"):
        while k < 100_000:
            rec.write("/x", Float32(data=float(k)), k * 1_000_000)
            k += 1
    with warnings.catch_warnings():
        warnings.simplefilter("error")                    # no note: the summary is there
        values = [m.data for _, _, m in read_messages(path, topics=["/x"])]
        s = summarize(path)
    assert 0 < len(values) < k and values == [float(i) for i in range(len(values))]
    assert s["truncated"] is False and s["damaged"] == []
    assert s["topics"] == {"/x": {"type": "std_msgs/msg/Float32", "count": len(values)}}
    assert s["start_s"] == 0.0 and s["end_s"] == pytest.approx((len(values) - 1) * 1e-3)
    from mcap.reader import make_reader                  # mcap's own reader agrees, CRCs checked
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        assert reader.get_summary().statistics.message_count == len(values)
        times = [m.log_time for _, _, m in reader.iter_messages()]
    assert times == [i * 1_000_000 for i in range(len(values))]


def test_a_full_disk_at_the_summary_leaves_every_chunk_readable(tmp_path, monkeypatch):
    path = tmp_path / "at_close.mcap"
    rec = McapRecorder(path, chunk_size=2048, compression="none")
    for k in range(500):
        rec.write("/x", Float32(data=float(k)), k * 1_000_000)
    fake_disk(monkeypatch, 0)                          # the disk fills before the summary
    with pytest.raises(RecordingFailed, match="at log time 0.499 s"):
        rec.close()
    with warnings.catch_warnings(record=True):
        warnings.simplefilter("always")
        values = [m.data for _, _, m in read_messages(path, topics=["/x"])]
    assert values == [float(i) for i in range(len(values))] and len(values) >= 400


def test_swarm_stops_cleanly_on_a_full_disk(tmp_path):
    """repatt-swarm --record onto a disk that fills after 600 kB (chunks of 32 KiB)."""
    out = tmp_path / "run.mcap"
    code = FULL_DISK + (
        "import functools, sys\n"
        "from repatt_ros.tools.swarm import recording as swarm_recording, cli as swarm\n"
        "swarm_recording.McapRecorder = functools.partial(mcap_log.McapRecorder, chunk_size=32768)\n"
        "install(600_000)\n"
        "sys.exit(swarm.main(sys.argv[1:]))\n")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.run(
        [sys.executable, "-c", code, "--robots", "2", "--distribution", "uniform", "--world-size",
         "10", "--targets", "6", "--seed", "3", "--time-cap", "60", "--record", str(out),
         "--no-progress", "--domain-id", os.environ["ROS_DOMAIN_ID"]],
        capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 1, proc.stderr[-3000:]
    assert "Traceback" not in proc.stderr
    errors = [line for line in proc.stderr.splitlines() if "error" in line.lower()]
    assert len(errors) == 1, proc.stderr
    line = errors[0]
    assert line.startswith("repatt-swarm: error: ") and str(out) in line
    assert "No space left on device" in line and "sim time" in line
    sim_time = float(line.split("sim time ")[1].split(" s")[0])
    assert 0.5 < sim_time < 60.0
    # the log reads up to its last complete chunk, which ends before the failure
    summary = subprocess.run([sys.executable, "-m", "repatt_ros.tools.replay.cli", "summary",
                              str(out), "--json"], capture_output=True, text=True, timeout=120,
                             env=env)
    assert summary.returncode == 0 and "Traceback" not in summary.stderr
    s = json.loads(summary.stdout)
    assert s["truncated"] is True and s["damaged"] == []
    assert s["topics"]["/robot_1/odom"]["count"] > 0 and 0.0 < s["end_s"] <= sim_time
    assert out.stat().st_size <= 600_000


def test_enospc_is_the_errno_the_fake_disk_raises(tmp_path, monkeypatch):
    fake_disk(monkeypatch, 0)
    with pytest.raises(RecordingFailed) as failed:
        McapRecorder(tmp_path / "none.mcap")
    assert os.strerror(errno.ENOSPC) in str(failed.value)
    assert "before the first message" in str(failed.value)
