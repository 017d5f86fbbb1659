"""Seeded damage to a tiny recorded log: nothing misread, no traceback, every damage named.

The first 2 s of a 2-robot lockstep run of repatt-swarm (conftest.recorded_run) are copied
into 4 KiB chunks;
54 damaged copies (6 of each kind of :data:`repatt_ros.tools.mcap_fuzz.KINDS`: byte flips,
overwritten and zeroed ranges, truncation anywhere, damage in chunk headers, chunk data,
message indexes, the summary section and the footer) are read with the project's reader,
and ``repatt-replay summary`` and ``check`` run on each (``render``, ``play`` and
``repatt-fit-sound`` on some), in this process.  Every message yielded must be byte-identical
(topic, log time, CDR bytes) to one of the undamaged log.
"""
from pathlib import Path
import sys

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("mcap_ros2")

from repatt_ros.tools import mcap_fuzz as mcap_damage  # noqa: E402, I100
from repatt_ros.tools.mcap_fuzz import fuzz, KINDS  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
CASES = 54                       # 6 per kind
sys.path.insert(0, str(ROOT / "scripts"))
import fuzz_logs  # noqa: E402, I100


@pytest.fixture(scope="module")
def base(recorded_run, tmp_path_factory):
    """Return the tiny log: the first 2 s (80 steps) of the shared 2-robot run, in 4 KiB chunks."""
    return fuzz_logs.small_chunks(recorded_run[0], tmp_path_factory.mktemp("fuzz") / "base.mcap",
                                  4096, until_s=2.0)


def test_layout_finds_every_kind_of_record(base):
    lay = mcap_damage.layout(base)
    assert len(lay.chunk_headers) == len(lay.chunk_data) >= 20
    assert len(lay.message_indexes) >= len(lay.chunk_data)
    assert lay.summary[1] > lay.summary[0] and lay.footer[1] == lay.size


def test_fuzzed_logs_are_never_misread(base, tmp_path):
    r = fuzz(base, CASES, seed=3, workdir=tmp_path,
             verbs_every={"render": 27, "play": 27, "fit-sound": 9})
    assert r["problems"] == []
    assert r["total"]["cases"] == CASES and all(r["kinds"][k]["cases"] == 6 for k in KINDS)
    assert r["total"]["misreads"] == 0 and r["total"]["tracebacks"] == 0
    n = r["messages"]
    for kind, row in r["kinds"].items():
        assert row["recovered"] + row["lost"] == 6 * n, kind
    # what is only an index or the summary loses nothing: the chunks are read whole, or streamed
    for kind in ("message_index", "summary", "footer"):
        assert r["kinds"][kind]["lost"] == 0, kind
    # damaged data is left out, never passed on: some of it is lost, most of the log is read
    for kind in ("chunk_data", "truncate"):
        assert 0 < r["kinds"][kind]["lost"] < 6 * n, kind
    assert r["total"]["recovered"] > 0.7 * CASES * n


def test_every_verb_names_a_damaged_chunk_once(base, tmp_path):
    lay = mcap_damage.layout(base)
    a, b = lay.chunk_data[len(lay.chunk_data) // 2]
    data = bytearray(base.read_bytes())
    data[a + (b - a) // 2] ^= 0x10                    # one bit inside a middle chunk's data
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    good = mcap_damage.messages_of(base)
    r = mcap_damage.run_case(bad, good, ("summary", "check", "render"), tmp_path)
    assert r["problems"] == [] and r["misreads"] == 0 and 0 < r["lost"] < sum(good.values()) // 4
    assert r["codes"] == {"verify": 0, "summary": 0, "check": 3, "render": 0}
    where = f"(chunk at byte {lay.chunk_headers[len(lay.chunk_data) // 2][0]})"
    # the verbs that read the chunk name it, on one line; summary --verify reads every chunk
    for argv in (["check", str(bad)], ["render", str(bad), "--out", str(tmp_path / "f"), "--quiet"],
                 ["summary", str(bad), "--verify"]):
        code, out, err, tb = mcap_damage._verb(argv)
        assert tb is None and code in (0, 3)
        assert err.count("\n") == 1 and where in err and "damaged chunk left out" in err, argv
    # summary trusts the summary section: it names the chunk only when it reads it (a sampled count)
    code, out, err, tb = mcap_damage._verb(["summary", str(bad)])
    assert tb is None and code == 0 and (err == "" or (err.count("\n") == 1 and where in err))


def test_damaged_metadata_exits_3_and_still_names_every_damaged_chunk(base, tmp_path):
    lay = mcap_damage.layout(base)
    data = bytearray(base.read_bytes())
    meta = data.find(b"repatt_run")                    # inside the metadata record (no MCAP CRC)
    data[meta + 200] ^= 0x01
    a, b = lay.chunk_data[-3]
    data[(a + b) // 2] ^= 0x01                          # and one chunk
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    r = mcap_damage.run_case(bad, mcap_damage.messages_of(base), ("summary", "check", "render"), tmp_path)
    assert r["problems"] == [] and r["misreads"] == 0
    assert r["codes"] == {"verify": 0, "summary": 0, "check": 3, "render": 3}
    code, _, err, tb = mcap_damage._verb(["check", str(bad)])
    assert tb is None and code == 3 and "metadata record damaged" in err
    assert f"(chunk at byte {lay.chunk_headers[-3][0]})" in err


def test_render_of_a_log_cut_before_any_robot_topic_draws_nothing(base, tmp_path):
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(base.read_bytes()[:mcap_damage.layout(base).chunk_headers[1][0] + 20])
    code, out, err, tb = mcap_damage._verb(["render", str(cut), "--out", str(tmp_path / "f"), "--json"])
    assert tb is None and code in (0, 2), err
