"""Seeded damage to an MCAP log, and the check that the reader never misreads one.

:func:`layout` finds the records of an undamaged log (chunks: header and data, message
indexes, the summary section, the footer); :func:`damaged_copy` applies one damage of a
:data:`KINDS` kind, drawn by a ``random.Random``; :func:`run_case` reads the damaged copy
with :class:`repatt_ros.tools.mcap.reading.McapLog` and runs ``repatt-replay`` verbs on it
in this process, and :func:`fuzz` runs many cases.  A case counts:

* ``recovered``: messages the reader yielded, each of them present, byte for byte with its
  topic and log time, in the undamaged log (nothing invented, nothing altered);
* ``misreads``: yielded messages that are not (must be 0);
* ``lost``: messages of the undamaged log that were not yielded;
* ``tracebacks``: exceptions out of the reader or a verb (must be 0); a verb's exit status
  must be one it documents (:data:`EXIT_CODES`).

Each case also runs ``summary --verify`` (every chunk checked whole: all the damage there
is).  A verb reads the chunks it needs and checks all of them once it meets damage, so the
damaged regions a verb names are either none or exactly those ``summary --verify`` names;
and ``check``, which reads every chunk holding its robots' topics, must name damage whenever
``--verify`` finds a lost region, or a lost chunk that holds a robot topic (damage outside
the summary section is found by the verb that reads it).

Offsets are bytes from the start of the file.  Used by scripts/fuzz_logs.py and
test/e2e/test_fuzz_logs.py.
"""
from __future__ import annotations

from collections import Counter
import contextlib
import io
import json
from pathlib import Path
import random
import re
import struct
import traceback
import warnings

from repatt_ros.tools.mcap import records as rec
from repatt_ros.tools.mcap.reading import McapLog
from repatt_ros.tools.replay.cli import main as replay_main
from repatt_ros.tools.sound_fit.cli import main as fit_main

#: the damage kinds: anywhere in the file, then aimed at one kind of record
KINDS = ("flip", "overwrite", "zero", "truncate", "chunk_header", "chunk_data", "message_index",
         "summary", "footer")
#: exit statuses each verb documents (repatt_ros/tools/replay/cli.py, docs/logs.md)
EXIT_CODES = {"summary": {0, 2, 3}, "verify": {0, 2, 3}, "check": {0, 1, 2, 3}, "render": {0, 2, 3},
              "play": {0, 2, 3}, "fit-sound": {0, 2}}
#: ``repatt-fit-sound`` on a swarm log: robot 0's attraction microphone against a source at (0, 0)
FIT_SOUND_ARGS = ["--robot-namespace", "/robot_0", "--intensity-topic", "mic/attraction",
                  "--source-x", "0", "--source-y", "0", "--order-tolerance", "100", "--json"]
#: the most bytes one overwrite / zeroing damages
MAX_RANGE = 512


class Layout:
    """Where the records of an undamaged log lie: lists of (start, stop) byte ranges."""

    def __init__(self):
        self.chunk_headers: list[tuple[int, int]] = []
        self.chunk_data: list[tuple[int, int]] = []
        self.message_indexes: list[tuple[int, int]] = []
        self.summary: tuple[int, int] | None = None
        self.footer: tuple[int, int] | None = None
        self.size = 0


def layout(path) -> Layout:
    """Return the :class:`Layout` of the undamaged MCAP file ``path``."""
    buf = Path(path).read_bytes()
    lay = Layout()
    lay.size = len(buf)
    pos = len(rec.MAGIC)
    while pos + 9 <= len(buf):
        op, length = struct.unpack_from("<BQ", buf, pos)
        stop = pos + 9 + length
        if op == rec.OP_CHUNK:
            ch = rec.parse_chunk(buf, pos, stop)
            lay.chunk_headers.append((pos, ch.data_at))
            lay.chunk_data.append((ch.data_at, stop))
        elif op == rec.OP_MESSAGE_INDEX:
            lay.message_indexes.append((pos, stop))
        elif op == rec.OP_DATA_END and lay.summary is None:
            lay.summary = (stop, stop)
        elif op == rec.OP_FOOTER:
            lay.footer = (pos, len(buf))
            lay.summary = (lay.summary[0], pos) if lay.summary else (pos, pos)
            break
        pos = stop
    return lay


def _damage_range(data: bytearray, lo: int, hi: int, rng: random.Random, how: str) -> str:
    """Damage bytes within [lo, hi) by ``how`` (flip / overwrite / zero); return what was done."""
    hi = max(hi, lo + 1)
    if how == "flip":
        n = rng.randint(1, 8)
        spots = sorted(rng.randrange(lo, hi) for _ in range(n))
        for at in spots:
            data[at] ^= 1 << rng.randrange(8)
        return f"{n} bit(s) flipped at {spots[0]}..{spots[-1]}"
    n = rng.randint(1, min(MAX_RANGE, hi - lo))
    at = rng.randrange(lo, max(lo + 1, hi - n + 1))
    data[at:at + n] = bytes(n) if how == "zero" else bytes(rng.randrange(256) for _ in range(n))
    return f"{n} byte(s) {'zeroed' if how == 'zero' else 'overwritten'} at {at}"


def damaged_copy(src, dst, kind: str, rng: random.Random, lay: Layout) -> str:
    """Write ``src`` with one damage of ``kind`` to ``dst``; return a description."""
    data = bytearray(Path(src).read_bytes())
    lo = 8                                  # the magic is left alone (open_log refuses the file)
    if kind == "truncate":
        cut = rng.randrange(lo, len(data))
        del data[cut:]
        what = f"truncated at {cut}"
    elif kind in ("flip", "overwrite", "zero"):
        what = _damage_range(data, lo, len(data), rng, kind)
    else:
        ranges = {"chunk_header": lay.chunk_headers, "chunk_data": lay.chunk_data,
                  "message_index": lay.message_indexes,
                  "summary": [lay.summary] if lay.summary else [],
                  "footer": [lay.footer] if lay.footer else []}[kind]
        ranges = [r for r in ranges if r[1] > r[0]]
        if not ranges:
            raise ValueError(f"the log has no {kind} to damage")
        a, b = rng.choice(ranges)
        what = f"{kind}: " + _damage_range(data, a, b, rng, rng.choice(("flip", "overwrite", "zero")))
    Path(dst).write_bytes(bytes(data))
    return what


def messages_of(path) -> Counter:
    """Return the Counter of (topic, log_time_ns, CDR bytes) of every message of an undamaged log."""
    with McapLog(path) as log:
        return Counter((topic, t, bytes(data)) for topic, t, data in log.messages())


def _verb(argv: list[str]) -> tuple[int | None, str, str, str | None]:
    """Run ``repatt-replay ARGV`` in this process: (exit status, stdout, stderr, traceback or None).

    ``ARGV[0]`` "fit-sound": ``repatt-fit-sound ARGV[1:]`` instead.
    """
    if argv[0] == "fit-sound":
        def main(a):
            return fit_main(a[1:])
    else:
        main = replay_main
    out, err = io.StringIO(), io.StringIO()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(argv)
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 2
    except Exception:  # noqa: BLE001 - what the fuzz counts
        return None, out.getvalue(), err.getvalue(), traceback.format_exc()
    return code, out.getvalue(), err.getvalue(), None


def run_case(path, good: Counter, verbs=("summary", "check"), workdir=None) -> dict:
    """Read the damaged log ``path`` and run ``verbs`` (and ``summary --verify``) on it; the case's counts.

    ``{recovered, misreads, lost, tracebacks, problems: [...], codes: {verb: status},
    warnings: n}``; ``problems`` names each traceback, bad exit status, warning named twice,
    --json output that does not parse, a verb naming other damage than ``--verify`` (some,
    not all of it) and a ``check`` silent about a lost chunk holding a robot topic.
    """
    problems, tracebacks, got = [], 0, Counter()
    robot_chunks = None                   # offsets of the chunks holding robot topics (None: no summary)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            with McapLog(path) as log:
                if log.indexed:
                    robot_chunks = {ci.chunk_start_offset for ci in log.summary.chunk_indexes
                                    if any(c in log.channels and log.channels[c].topic.startswith("/robot_")
                                           for c in ci.message_index_offsets)}
                for topic, t, data in log.messages():
                    got[(topic, t, bytes(data))] += 1
                log.verify()
    except Exception:  # noqa: BLE001
        tracebacks += 1
        problems.append("reader: " + traceback.format_exc().strip().splitlines()[-1])
    misreads = sum((got - good).values())
    recovered = sum(got.values()) - misreads
    codes, named, lost_named = {}, {}, False
    for verb in ["verify"] + [v for v in verbs if v != "verify"]:
        argv = [verb, str(path)] if verb != "verify" else ["summary", str(path), "--verify"]
        if verb == "render":
            argv += ["--out", str(Path(workdir or Path(path).parent) / f"{Path(path).stem}_frames"),
                     "--every", "1.0", "--dpi", "20"]
        elif verb == "play":
            argv += ["--rate", "0", "--wait-for-subscribers", "0", "--no-clock"]
        elif verb == "fit-sound":
            argv += FIT_SOUND_ARGS
        if verb not in ("play", "fit-sound"):
            argv.append("--json")
        code, out, err, tb = _verb(argv)
        codes[verb] = code
        if tb is not None:
            tracebacks += 1
            problems.append(f"{verb}: {tb.strip().splitlines()[-1]}")
            continue
        if code not in EXIT_CODES[verb]:
            problems.append(f"{verb}: exit status {code}")
        lines = [ln for ln in err.splitlines() if "warning:" in ln]
        if len(lines) != len(set(lines)):
            problems.append(f"{verb}: a warning named twice")
        if code in (0, 1, 3) and verb != "fit-sound":
            named[verb] = sorted(set(re.findall(r"at byte (\d+)", "\n".join(lines))))
            if verb == "verify":
                lost = {int(m) for ln in lines if "left out" in ln for m in re.findall(r"at byte (\d+)", ln)}
                lost_named = bool(lost if robot_chunks is None else lost & robot_chunks)
        if "Traceback" in err:
            tracebacks += 1
            problems.append(f"{verb}: traceback on stderr")
        if verb != "play" and code in (0, 1, 3) and out.strip():
            try:
                json.loads(out)
            except ValueError:
                problems.append(f"{verb}: --json output is not one JSON document")
    full = named.get("verify")
    if full is not None:
        partial = {v: n for v, n in named.items() if n and n != full}
        if partial:
            problems.append(f"the verbs name different damage: {named}")
        if lost_named and named.get("check") == []:
            problems.append("check names no damage, summary --verify a lost chunk of a robot topic")
    return {"recovered": recovered, "misreads": misreads, "lost": sum(good.values()) - recovered,
            "tracebacks": tracebacks, "problems": problems, "codes": codes}


def fuzz(src, cases: int, seed: int, workdir, verbs_every: dict | None = None,
         progress=None) -> dict:
    """Run ``cases`` seeded damage cases on the undamaged log ``src``; the counts per damage kind.

    Kinds are dealt round-robin (:data:`KINDS`); ``verbs_every`` {verb: k}: run ``verb`` on
    every k-th case besides ``summary`` and ``check`` (default render every 25th, fit-sound every
    5th, play never).
    Returns ``{"kinds": {kind: {cases, recovered, lost, misreads, tracebacks}}, "total": {...},
    "messages": n (of the undamaged log), "problems": [(case, kind, what, problem)]}``.
    """
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    every = {"render": 25, "fit-sound": 5} if verbs_every is None else verbs_every
    good = messages_of(src)
    lay = layout(src)
    rng = random.Random(seed)
    keys = ("cases", "recovered", "lost", "misreads", "tracebacks")
    kinds = {k: dict.fromkeys(keys, 0) for k in KINDS}
    problems = []
    for n in range(cases):
        kind = KINDS[n % len(KINDS)]
        dst = workdir / f"case{n % 4}.mcap"
        what = damaged_copy(src, dst, kind, rng, lay)
        verbs = ["summary", "check"] + [v for v, k in every.items() if k and n % k == 0]
        r = run_case(dst, good, verbs, workdir)
        row = kinds[kind]
        row["cases"] += 1
        for k in keys[1:]:
            row[k] += r[k]
        problems += [(n, kind, what, p) for p in r["problems"]]
        if progress is not None:
            progress(n + 1, cases)
    total = {k: sum(row[k] for row in kinds.values()) for k in keys}
    return {"kinds": kinds, "total": total, "messages": sum(good.values()), "problems": problems}
