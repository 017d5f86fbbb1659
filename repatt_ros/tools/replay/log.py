"""Reading an MCAP log of ``repatt-swarm --record``: checks, channels, metadata, messages.

Every read goes through :class:`repatt_ros.tools.mcap.reading.McapLog` (:func:`open_reader`):
topics, types, counts and the time range from the summary section, messages from the
chunks holding the wanted topics only, every chunk read validated (a damaged one is left
out and named with its log-time range: :class:`repatt_ros.tools.mcap.reading.DamagedLog`).
A truncated log (the writer was killed) is read up to its last complete record
(:class:`repatt_ros.tools.mcap.log.TruncatedLog` says how much was lost).  Times are log times
in ns (the world's sim time).  Bad input raises :class:`ReplayError` (one clear line).
"""
from __future__ import annotations

from dataclasses import dataclass
import json
from pathlib import Path
from typing import Iterable, Iterator

from mcap.records import Metadata
from mcap.stream_reader import StreamReader

from repatt_ros.ros.wire.topics import ODOM, split_robot_topic
from repatt_ros.tools.mcap.log import read_messages
from repatt_ros.tools.mcap.log import RUN_METADATA  # noqa: F401 - the record repatt-swarm writes
from repatt_ros.tools.mcap.reading import McapLog
from repatt_ros.tools.mcap.records import Bad, checked_metadata

MCAP_MAGIC = b"\x89MCAP0\r\n"


class ReplayError(ValueError):
    """Bad input (missing file, not an MCAP log, unknown robot or topic); one clear line."""


class DamagedMetadata(ReplayError):
    """The log's metadata record is damaged (its ``crc32`` does not hold); ``repatt-replay`` exits 3."""


def open_log(path) -> Path:
    """``path`` as a Path after checking it is a readable MCAP file (else :class:`ReplayError`)."""
    p = Path(path)
    if not p.exists():
        raise ReplayError(f"{p}: no such file")
    if not p.is_file():
        raise ReplayError(f"{p}: not a file")
    try:
        with open(p, "rb") as f:
            head = f.read(len(MCAP_MAGIC))
    except OSError as exc:
        raise ReplayError(f"{p}: cannot read: {exc.strerror or exc}") from None
    if head != MCAP_MAGIC:
        raise ReplayError(f"{p}: not an MCAP file")
    return p


def open_reader(path):
    """Open the log for reading: a :class:`repatt_ros.tools.mcap.reading.McapLog`.

    Indexed, chunk CRCs validated, damage named; a context manager.
    """
    p = open_log(path)
    try:
        return McapLog(p)
    except OSError as exc:
        raise ReplayError(f"{p}: cannot read: {exc.strerror or exc}") from None


def summary_section(path):
    """Return the MCAP summary section (its CRC checked), or None.

    None: a truncated, unfinished or damaged-at-the-end log.
    """
    with open_reader(path) as log:
        return log.summary


def _stream_records(path):
    """Yield the top-level records of the file up to the last complete one.

    Chunks are not opened; any damage ends the stream.
    """
    with open(path, "rb") as f:
        try:
            yield from StreamReader(f, skip_magic=False, emit_chunks=True).records
        except Exception:  # noqa: BLE001 - the cut of a truncated log
            return


@dataclass(frozen=True)
class ChannelInfo:
    topic: str
    datatype: str            # pkg/msg/Name
    qos_yaml: str = ""       # offered_qos_profiles, as recorded


def channels(path) -> dict[str, ChannelInfo]:
    """Return topic -> :class:`ChannelInfo` of every channel of the log.

    From the summary; without one from the records read up to the last complete one.
    """
    with open_reader(path) as log:
        if not log.indexed:
            for _ in log.messages(topics=()):     # registers the channels and schemas met
                pass
        out = {}
        for ch in log.channels.values():
            schema = log.schemas.get(ch.schema_id)
            out[ch.topic] = ChannelInfo(ch.topic, schema.name if schema is not None else "",
                                        ch.metadata.get("offered_qos_profiles", ""))
    return out


def metadata(path) -> dict[str, dict[str, str]]:
    """Return the metadata records ``{name: {key: value}}``.

    Through the summary's index, else streamed: a truncated log keeps the records written
    before its last complete one.
    """
    path = open_log(path)
    out = {}
    records = None
    with open_reader(path) as log:
        if log.indexed:
            try:
                records = log.metadata_records()
            except Bad:                  # a damaged index or record: stream instead
                records = None
    if records is None:
        records = [(r.name, dict(r.metadata)) for r in _stream_records(path)
                   if isinstance(r, Metadata)]
    for name, values in records:
        try:
            out[name] = checked_metadata(values)
        except Bad as exc:
            raise DamagedMetadata(f"{path}: the {name!r} {exc}; give the parameters with "
                                  "--params-file") from None
    return out


def run_metadata(path) -> dict | None:
    """Return the ``repatt_run`` record of ``repatt-swarm --record`` with JSON values decoded, or None."""
    raw = metadata(path).get(RUN_METADATA)
    if raw is None:
        return None
    out = {}
    for key, value in raw.items():
        try:
            out[key] = json.loads(value) if key != "command" else value
        except (TypeError, ValueError):
            out[key] = value
    return out


def messages(path, topics=None, decode=True, verify: bool = False) -> Iterator[tuple[str, int, object]]:
    """Yield (topic, log_time_ns, message or CDR bytes) in log-time order.

    See mcap_log.read_messages (chunks validated, damage warned; ``verify``: every chunk
    checked whole at the end); decoded messages are rclpy-free objects with the fields of
    the recorded type.
    """
    yield from read_messages(str(open_log(path)), topics=list(topics) if topics else None,
                             decode=decode, verify=verify)


def robots_in(topics: Iterable[str]) -> list[int]:
    """Return the indices i of the robots with a ``/robot_<i>/odom`` topic, sorted."""
    return sorted(i for i, rel in filter(None, map(split_robot_topic, topics))
                  if rel == ODOM)


def time_range(path) -> tuple[int, int] | None:
    """Return the (first, last) log time in ns of the messages (None: no message).

    From the summary's statistics, else read through.
    """
    with open_reader(path) as log:
        if log.indexed:
            return log.time_range()
    t0 = t1 = None
    for _, t, _ in messages(path, decode=False):
        t0 = t if t0 is None else min(t0, t)
        t1 = t if t1 is None else max(t1, t)
    return None if t0 is None else (t0, t1)
