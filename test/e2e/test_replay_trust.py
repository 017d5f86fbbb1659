"""The summary section is trusted, the chunks read are checked, ``--verify`` checks them all.

A corrupt chunk body under an intact summary section (its CRC holds, its offsets point into
the data): ``summary`` trusts the section and does not read that chunk (no warning, the
statistics' counts), while every verb that reads the chunk (``check``, ``render``, the
reading of a topic in it) names it, on one line, with no traceback; ``--verify`` reads every
chunk whole and names it too.  A damaged message index (no CRC covers one) loses nothing.
The whole-chunk check (:func:`repatt_ros.tools.mcap.records.tile`) agrees with the
record-by-record scan.  Assertions on outputs only, never on timing.
"""
from collections import Counter
import json
from pathlib import Path
import subprocess
import sys
import warnings

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("mcap_ros2")

from repatt_ros.ros.wire import topics  # noqa: E402, I100
from repatt_ros.tools import replay  # noqa: E402
from repatt_ros.tools.mcap import records as rec  # noqa: E402
from repatt_ros.tools.mcap.log import DamagedLog, McapRecorder, read_messages  # noqa: E402
from repatt_ros.tools.mcap.reading import McapLog  # noqa: E402
from repatt_ros.tools.replay.cli import main  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
ROWS = 8


@pytest.fixture(scope="module")
def chunked(recorded_run, tmp_path_factory):
    """Return the shared 2-robot run rewritten in 16 KiB chunks (metadata kept)."""
    src = recorded_run[0]
    dst = tmp_path_factory.mktemp("trust") / "chunks.mcap"
    info = replay.channels(src)
    with McapRecorder(dst, chunk_size=16384) as w:
        w.metadata(replay.RUN_METADATA, replay.run_metadata(src))
        for topic, t, data in read_messages(src, decode=False):
            w.write_raw(topic, info[topic].datatype, data, t)
    return dst


def unsampled_chunk(path):
    """Return a middle chunk index that ``summary`` (8 rows) does not read, and the log's messages."""
    with McapLog(path) as log:
        cid = next(c for c, ch in log.channels.items() if ch.topic == topics.DELIVERED_TOPIC)
        t0, t1 = log.time_range()
        times = [t0 + (t1 - t0) * k / (ROWS - 1) + 0.5 for k in range(ROWS)]
        sampled = {ci.chunk_start_offset for ci in log.sample_chunks(cid, times)}
        cis = log.summary.chunk_indexes
        ci = next(c for c in cis[len(cis) // 2:] if c.chunk_start_offset not in sampled)
        total = log.summary.statistics.message_count
    return ci, total


def corrupt_body(src, dst, ci):
    """Copy ``src`` with 64 bytes in the middle of chunk ``ci``'s compressed data inverted."""
    data = bytearray(Path(src).read_bytes())
    at = ci.chunk_start_offset + ci.chunk_length - ci.compressed_size // 2
    data[at:at + 64] = bytes(b ^ 0xFF for b in data[at:at + 64])
    Path(dst).write_bytes(bytes(data))
    return Path(dst)


def run_cli(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_a_corrupt_chunk_body_is_named_by_every_verb_that_reads_it(chunked, tmp_path, capsys):
    ci, total = unsampled_chunk(chunked)
    bad = corrupt_body(chunked, tmp_path / "bad.mcap", ci)
    where = f"(chunk at byte {ci.chunk_start_offset})"

    # summary trusts the intact summary section: the chunk is not read, nothing is named
    code, out, err = run_cli(capsys, "summary", bad, "--json")
    s = json.loads(out)
    assert code == 0 and err == "" and s["damaged"] == [] and s["verified"] is False
    assert s["messages"] == total and 0 < s["chunks_read"] <= ROWS
    # --verify reads every chunk whole: the damage is named once and left out of the counts
    code, out, err = run_cli(capsys, "summary", bad, "--json", "--verify")
    s = json.loads(out)
    assert code == 0 and err.count("\n") == 1 and where in err and "Traceback" not in err
    assert [d["offset"] for d in s["damaged"]] == [ci.chunk_start_offset] and s["verified"] is True
    assert s["messages"] < total

    # check reads the robots' chunks: exit 3, one line, no traceback
    code, out, err = run_cli(capsys, "check", bad, "--json")
    r = json.loads(out)
    assert code == 3 and err.count("\n") == 1 and where in err and "Traceback" not in err
    assert [d["offset"] for d in r["damaged"]] == [ci.chunk_start_offset]
    assert r["checked_until_s"] == round(ci.message_start_time * 1e-9, 9)
    # render draws from the robots' odometry: the chunk is named, the frames drawn without it
    code, out, err = run_cli(capsys, "render", bad, "--out", tmp_path / "frames", "--quiet", "--json")
    assert code == 0 and err.count("\n") == 1 and where in err and json.loads(out)["frames"] > 0

    # reading one topic of that chunk: one DamagedLog warning; every other message is read
    topic = "/robot_0/odom"
    good = Counter(t for _, t, _ in read_messages(chunked, [topic], decode=False))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        got = Counter(t for _, t, _ in read_messages(bad, [topic], decode=False))
    named = [w for w in caught if issubclass(w.category, DamagedLog)]
    assert len(named) == 1 and where in str(named[0].message)
    with McapLog(chunked) as log:                     # that topic's messages in the damaged chunk
        cid = next(c for c, ch in log.channels.items() if ch.topic == topic)
        lost = Counter(t for t, _, _, _ in log.chunk_messages(ci, {cid}))
    assert lost and got == good - lost


def test_a_damaged_message_index_loses_nothing_and_is_named(chunked, tmp_path, capsys):
    with McapLog(chunked) as log:
        cid = next(c for c, ch in log.channels.items() if ch.topic == "/robot_0/odom")
        ci = log.summary.chunk_indexes[2]
        at = ci.message_index_offsets[cid]
    data = bytearray(chunked.read_bytes())
    data[at + 15 + 8] ^= 0x04                        # the position of the first entry
    bad = tmp_path / "bad_index.mcap"
    bad.write_bytes(bytes(data))
    good = list(read_messages(chunked, ["/robot_0/odom"], decode=False))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        got = list(read_messages(bad, ["/robot_0/odom"], decode=False))
    assert got == good                                # read from the validated chunk itself
    (w,) = [w for w in caught if issubclass(w.category, DamagedLog)]
    assert f"(message index at byte {at})" in str(w.message) and "nothing lost" in str(w.message)
    code, out, err = run_cli(capsys, "check", bad, "--robot", "0", "--json")
    r = json.loads(out)
    assert code == 0 and r["match"] is True and [d["offset"] for d in r["repaired"]] == [at]
    code, out, err = run_cli(capsys, "summary", bad, "--verify", "--json")
    assert code == 0 and [d["offset"] for d in json.loads(out)["repaired"]] == [at]


def test_verify_checks_every_chunk_and_agrees_with_the_scan(chunked):
    with McapLog(chunked) as log:
        assert log.verify() == [] and log.repaired == {} and log.verified
        assert log.chunks_read == len(log.summary.chunk_indexes)
        stated = log.stated_counts()
        assert log.counts() == stated and sum(stated.values()) == log.summary.statistics.message_count
        for ci in log.summary.chunk_indexes:
            ch, data = log._load(ci)
            scanned = rec.scan_records(data)
            t, pos, cid = log.index_entries(ci)
            t, pos, cid, stop = rec.tile(data, rec.views(data), t, pos, cid, ch.start, ch.end)
            assert pos.tolist() == [p for _, p, _, _ in scanned]
            assert cid.tolist() == [c for _, _, c, _ in scanned]
            # one entry pointing one record further: the indexes no longer frame the chunk
            if len(pos) > 2:
                moved = pos.copy()
                moved[1] = moved[2]
                with pytest.raises(rec.Bad):
                    rec.tile(data, rec.views(data), t, moved, cid, ch.start, ch.end)


def test_summary_imports_neither_the_core_nor_numpy(chunked):
    code = ("import sys; from repatt_ros.tools.replay.cli import main; "
            f"code = main(['summary', {str(chunked)!r}, '--json']); "
            "print(code, sorted(m for m in ('numba', 'numpy', 'matplotlib', 'repatt_ros.core.params') "
            "if m in sys.modules))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    *_, last = proc.stdout.strip().splitlines()
    assert last == "0 []"


def test_a_message_index_turned_into_a_message_record_is_not_read_as_one(chunked, tmp_path):
    """Check a flipped opcode: a message index read as a Message record (the fuzz found one).

    One case in 1000 (seed 1, 7cfea7d): a bit flip made a message index's opcode 0x05 (a
    Message record: the same channel field, its first entry's log time) while another damaged
    the summary, so the log was streamed; no CRC covers a record outside the chunks.
    """
    with McapLog(chunked) as log:
        ci = log.summary.chunk_indexes[3]
        at = min(ci.message_index_offsets.values())
        summary_at = log.data_end
    data = bytearray(chunked.read_bytes())
    assert data[at] == rec.OP_MESSAGE_INDEX
    data[at] ^= 0x02                                   # 0x07 -> 0x05
    data[summary_at + 40] ^= 0x01                      # the summary's CRC no longer holds: a stream
    bad = tmp_path / "flipped.mcap"
    bad.write_bytes(bytes(data))
    good = Counter((topic, t, bytes(d)) for topic, t, d in read_messages(chunked, decode=False))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        got = Counter((topic, t, bytes(d)) for topic, t, d in read_messages(bad, decode=False))
    assert not got - good                             # nothing that the log does not hold
    assert sum(got.values()) == sum(good.values())    # and nothing lost: only indexes were skipped
    named = [str(w.message) for w in caught if issubclass(w.category, DamagedLog)]
    assert len(named) == 1 and f"at byte {at})" in named[0] and "outside the chunks" in named[0]
