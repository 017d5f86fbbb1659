"""Damaged logs are named, never read as data: 3 x 256 bytes overwritten inside one chunk.

A small lockstep run of repatt-swarm is recorded once, copied into 16 KiB chunks (so that
one damaged chunk is a small part of it), and three 256-byte runs inside the compressed
data of its middle chunk (found through the chunk index) are overwritten with zeros.
"""
from collections import Counter
import json
from pathlib import Path
import warnings

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("mcap_ros2")

from mcap.reader import make_reader  # noqa: E402, I100
from mcap.records import Chunk, Message  # noqa: E402
from mcap.stream_reader import breakup_chunk  # noqa: E402

from repatt_ros.tools import replay  # noqa: E402
from repatt_ros.tools.mcap.log import DamagedLog, McapRecorder, read_messages  # noqa: E402
from repatt_ros.tools.replay.cli import main  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
STEPS, ROBOTS = 200, 2


@pytest.fixture(scope="module")
def recorded(recorded_run):
    """Return a 5 s lockstep run of 2 robots (200 steps) recorded by repatt-swarm --record (conftest)."""
    return recorded_run[0]


def copy_log(src, dst, compression="zstd", chunk_size=16384):
    """``src`` rewritten by McapRecorder in small chunks (metadata kept)."""
    info = replay.channels(src)
    with McapRecorder(dst, chunk_size=chunk_size, compression=compression) as rec:
        rec.metadata(replay.RUN_METADATA, replay.run_metadata(src))
        for topic, t, data in read_messages(src, decode=False):
            rec.write_raw(topic, info[topic].datatype, data, t)
    return Path(dst)


def chunk_indexes(path):
    with open(path, "rb") as f:
        return make_reader(f).get_summary().chunk_indexes


def chunk_topics(path, ci):
    """Messages per topic inside the chunk of index ``ci`` (read with mcap's own reader)."""
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
        f.seek(ci.chunk_start_offset + 9)
        from mcap.data_stream import ReadDataStream
        chunk = Chunk.read(ReadDataStream(f))
    return Counter(summary.channels[r.channel_id].topic for r in breakup_chunk(chunk)
                   if isinstance(r, Message))


def damage(src, dst, payload=False):
    """Copy ``src`` with 3 x 256 bytes changed inside the data of its middle chunk.

    Returns (path, chunk index).  Zeroed, or ``payload``: flipped (xor 0x5A), for an
    uncompressed chunk whose framing may survive, so that only the CRC can tell.
    """
    cis = chunk_indexes(src)
    ci = cis[len(cis) // 2]
    data = bytearray(Path(src).read_bytes())
    start = ci.chunk_start_offset + ci.chunk_length - ci.compressed_size   # the records
    for k in range(3):
        at = start + ci.compressed_size * (k + 1) // 4
        data[at:at + 256] = bytes(256) if not payload else bytes(b ^ 0x5A for b in data[at:at + 256])
    Path(dst).write_bytes(bytes(data))
    return Path(dst), ci


def run_cli(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def span(ci):
    return f"log time {ci.message_start_time * 1e-9:.3f}-{ci.message_end_time * 1e-9:.3f} s"


@pytest.fixture(scope="module")
def small_chunks(recorded, tmp_path_factory):
    return copy_log(recorded, tmp_path_factory.mktemp("chunks") / "chunks.mcap")


def test_summary_names_the_damaged_chunk_and_counts_the_rest(recorded, small_chunks, tmp_path, capsys):
    bad, ci = damage(small_chunks, tmp_path / "bad.mcap")
    full = Counter(t for t, _, _ in read_messages(small_chunks, decode=False))
    for log in (recorded, small_chunks):      # the recorder writes statistics and chunk indexes
        with open(log, "rb") as f:
            summary = make_reader(f).get_summary()
        assert summary.statistics.message_count == sum(full.values())
        assert summary.chunk_indexes and all(c.message_index_offsets for c in summary.chunk_indexes)
    assert len(chunk_indexes(small_chunks)) >= 5
    lost = chunk_topics(small_chunks, ci)
    # the summary section is whole: summary trusts it (the damaged chunk is not one it reads)
    code, out, err = run_cli(capsys, "summary", bad, "--json")
    s = json.loads(out)
    assert code == 0 and err == "" and s["damaged"] == [] and s["verified"] is False
    assert s["messages"] == sum(full.values()) and s["chunks_read"] < len(chunk_indexes(bad))
    # --verify checks every chunk: the damaged one is named and left out of the counts
    code, out, err = run_cli(capsys, "summary", bad, "--json", "--verify")
    assert code == 0
    assert err.count("\n") == 1 and err.startswith("repatt-replay: warning: ")
    assert "damaged chunk left out" in err and span(ci) in err and "Traceback" not in err
    s = json.loads(out)
    assert s["damaged"] == [{"start_s": round(ci.message_start_time * 1e-9, 9),
                             "end_s": round(ci.message_end_time * 1e-9, 9),
                             "offset": ci.chunk_start_offset, "reason": s["damaged"][0]["reason"],
                             "lost": True}]
    assert {k: v["count"] for k, v in s["topics"].items()} == dict(full - lost) | \
        {k: 0 for k in full if full[k] == lost[k]}
    assert s["truncated"] is False and s["messages"] == sum(full.values()) - sum(lost.values())
    assert s["verified"] is True and s["chunks_read"] == len(chunk_indexes(bad))
    code, out, err = run_cli(capsys, "summary", bad, "--verify")
    assert code == 0 and "1 damaged chunk(s) left out" in out


def test_check_stops_at_the_damage_names_it_and_exits_non_zero(small_chunks, tmp_path, capsys):
    bad, ci = damage(small_chunks, tmp_path / "bad.mcap")
    code, out, err = run_cli(capsys, "check", bad, "--json")
    assert code == 3 and "Traceback" not in err and span(ci) in err
    r = json.loads(out)
    assert r["checked_until_s"] == round(ci.message_start_time * 1e-9, 9)
    assert [d["offset"] for d in r["damaged"]] == [ci.chunk_start_offset]
    # what precedes the damage is checked and matches; nothing after it is compared
    for res in r["robots"].values():
        assert res["match"] is True and 0 < res["steps"] < STEPS
    code, out, _ = run_cli(capsys, "check", bad, "--robot", "1")
    assert code == 3 and f"damaged log: {span(ci)}" in out and "diverges" not in out


def test_crc_mismatch_of_an_uncompressed_chunk_is_found(small_chunks, tmp_path, capsys):
    plain = copy_log(small_chunks, tmp_path / "plain.mcap", compression="none")
    bad, ci = damage(plain, tmp_path / "bad_plain.mcap", payload=True)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        got = Counter(t for t, _, _ in read_messages(bad, decode=False))
    damaged = [w for w in caught if issubclass(w.category, DamagedLog)]
    assert len(damaged) == 1 and span(ci) in str(damaged[0].message)
    assert "CRC mismatch" in str(damaged[0].message) or "framing" in str(damaged[0].message)
    full = Counter(t for t, _, _ in read_messages(plain, decode=False))
    assert got == full - chunk_topics(plain, ci)           # every other chunk is read


def test_damage_without_a_summary_section_is_found_by_the_scan(small_chunks, tmp_path, capsys):
    bad, ci = damage(small_chunks, tmp_path / "bad.mcap")
    last = chunk_indexes(small_chunks)[-1]
    end = last.chunk_start_offset + last.chunk_length + last.message_index_length
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(bad.read_bytes()[:end])           # no data end, no summary, no footer
    full = Counter(t for t, _, _ in read_messages(small_chunks, decode=False))
    code, out, err = run_cli(capsys, "summary", cut, "--json")
    assert code == 0 and "Traceback" not in err and span(ci) in err
    assert err.count("\n") == 2 and "no summary" in err         # the damage and the note
    s = json.loads(out)
    assert s["truncated"] is True and [d["offset"] for d in s["damaged"]] == [ci.chunk_start_offset]
    assert s["messages"] == sum((full - chunk_topics(small_chunks, ci)).values())
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert replay.time_range(cut) == (0, STEPS * 25_000_000)
    assert sorted(w.category.__name__ for w in caught) == ["DamagedLog", "TruncatedLog"]
