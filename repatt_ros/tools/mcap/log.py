"""MCAP logs of ROS 2 messages: writing (profile ros2, CDR, ros2msg schemas) and reading back.

:class:`McapRecorder` writes rclpy message objects (or their CDR bytes) into a
chunked, indexed, zstd-compressed MCAP file: profile ``ros2``, message encoding
``cdr`` (the bytes rclpy puts on the wire), schema encoding ``ros2msg`` (the full
message definition with its dependencies, as ``ros2 bag`` writes it) and channel
metadata ``offered_qos_profiles``.  Such files open with the ``mcap`` reader plus
``mcap-ros2-support``, with ``rosbags.highlevel.AnyReader`` and in Foxglove.

:func:`read_messages` reads a log back in log-time order through
:class:`repatt_ros.tools.mcap.reading.McapLog` (chunk CRCs validated, a damaged chunk left
out and named); a file cut short (the writer was killed) has no summary, so it is read
as a stream up to the last complete record, and the warning says how much was left unread.

A write that fails (``ENOSPC``: the disk is full) raises :class:`RecordingFailed`; the
file is cut back to the end of its last complete record, so the chunks written so far
stay readable, and the recorder writes nothing more.
"""
from __future__ import annotations

import errno
import json
import os
from pathlib import Path
import re
import struct
import sys
import zlib

from mcap.data_stream import RecordBuilder
from mcap.records import Channel, ChunkIndex, DataEnd, Footer, MetadataIndex, Schema, Statistics
from mcap.writer import CompressionType, Writer

from repatt_ros.tools.mcap.reading import damage_warnings, DamagedLog, McapLog, TruncatedLog  # noqa: F401
from repatt_ros.tools.mcap.reading import MAGIC as MCAP_MAGIC
from repatt_ros.tools.mcap.records import metadata_crc

#: name of the metadata record in which ``repatt-swarm --record`` describes the run (the
#: command, the world's and every controller's parameters), read back by ``repatt-replay``
RUN_METADATA = "repatt_run"

#: QoS a recorder offers (reliable, volatile, keep last 10), as ros2 bag writes it
DEFAULT_QOS_YAML = (
    "- history: 1\n  depth: 10\n  reliability: 1\n  durability: 2\n"
    "  deadline:\n    sec: 2147483647\n    nsec: 4294967295\n"
    "  lifespan:\n    sec: 2147483647\n    nsec: 4294967295\n"
    "  liveliness: 1\n  liveliness_lease_duration:\n    sec: 2147483647\n    nsec: 4294967295\n"
    "  avoid_ros_namespace_conventions: false\n")

_PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
               "int32", "uint32", "int64", "uint64", "string", "wstring"}


def _share_dirs():
    seen = []
    for prefix in [sys.prefix] + os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix and (Path(prefix) / "share").is_dir() and prefix not in seen:
            seen.append(prefix)
            yield Path(prefix) / "share"


def _msg_file(datatype: str) -> Path:
    pkg, _, name = datatype.partition("/msg/") if "/msg/" in datatype else datatype.partition("/")
    for share in _share_dirs():
        path = share / pkg / "msg" / f"{name}.msg"
        if path.is_file():
            return path
    raise FileNotFoundError(f"no message definition for {datatype} (looked in share/{pkg}/msg)")


def _field_types(text: str, pkg: str):
    for line in text.splitlines():
        parts = line.split("#", 1)[0].split()
        if len(parts) < 2 or "=" in parts[1]:      # blank, comment or a constant
            continue
        base = re.sub(r"\[.*\]$", "", parts[0])
        base = re.sub(r"<=\d+$", "", base)
        if base in _PRIMITIVES:
            continue
        if base == "Header":
            yield "std_msgs/Header"
        elif "/" in base:
            yield base.replace("/msg/", "/")
        else:
            yield f"{pkg}/{base}"


def message_definition(datatype: str) -> str:
    """Full ros2msg definition of ``pkg/msg/Name`` (or ``pkg/Name``) with its dependencies."""
    root = datatype.replace("/msg/", "/")
    text = _msg_file(root).read_text()
    parts = [text.rstrip("\n")]
    done = {root}
    todo = list(_field_types(text, root.split("/")[0]))
    while todo:
        dep = todo.pop(0)
        if dep in done:
            continue
        done.add(dep)
        dep_text = _msg_file(dep).read_text()
        parts.append("=" * 80 + f"\nMSG: {dep}\n" + dep_text.rstrip("\n"))
        todo += list(_field_types(dep_text, dep.split("/")[0]))
    return "\n".join(parts) + "\n"


def datatype_of(msg) -> str:
    """``pkg/msg/Name`` of an rclpy message object."""
    mod = type(msg).__module__.split(".")[0]
    return f"{mod}/msg/{type(msg).__name__}"


class RecordingFailed(RuntimeError):
    """A write to the log failed (e.g. ENOSPC: the disk is full).

    The message is one line naming the file, the error and the log time reached.  The log
    stays readable up to its last complete record.
    """


class _TrackedFile:
    """An unbuffered file for the MCAP writer that knows where its last complete write ended.

    ``end`` (bytes): a failed write is cut back to it, a record boundary.
    """

    def __init__(self, path: Path):
        self._raw = open(path, "w+b", buffering=0)
        self.end = 0

    def _put(self, view) -> int:
        return self._raw.write(view)

    def write(self, data) -> int:
        view = memoryview(data).cast("B")
        done = 0
        while done < len(view):
            n = self._put(view[done:])
            if not n:
                raise OSError(errno.EIO, "short write")
            done += n
        self.end += done
        return done

    def tell(self) -> int:
        return self.end

    def flush(self) -> None:
        """Nothing to flush: every write goes straight to the file."""

    def cut_back(self) -> None:
        """Cut the file back to the end of its last complete write (frees what a failed one left)."""
        try:
            os.ftruncate(self._raw.fileno(), self.end)
            self._raw.seek(self.end)           # a partial write moved the position past it
        except OSError:
            pass

    def end_with_summary(self, records) -> None:
        """End a cut-back file properly: data end, summary section, footer, magic.

        The summary indexes its complete chunks and metadata records (``records``: the Schema
        and Channel records registered).
        """
        chunks, metas, counts = _index_records(self._raw.fileno(), self.end)
        builder = RecordBuilder()
        DataEnd(data_section_crc=0).write(builder)
        start = self.end + builder.count
        for record in records:
            record.write(builder)
        Statistics(attachment_count=0, channel_count=sum(1 for r in records if hasattr(r, "topic")),
                   channel_message_counts=counts, chunk_count=len(chunks),
                   message_count=sum(counts.values()),
                   message_end_time=max((c.message_end_time for c in chunks), default=0),
                   message_start_time=min((c.message_start_time for c in chunks), default=0),
                   metadata_count=len(metas),
                   schema_count=sum(1 for r in records if hasattr(r, "encoding"))).write(builder)
        for index in chunks + metas:
            index.write(builder)
        data = builder.end()
        summary = data[start - self.end:]
        crc = zlib.crc32(struct.pack("<BQQQ", 0x02, 20, start, 0), zlib.crc32(summary))
        Footer(summary_start=start, summary_offset_start=0, summary_crc=crc).write(builder)
        self.write(data + builder.end() + MCAP_MAGIC)

    @property
    def closed(self) -> bool:
        return self._raw.closed

    def close(self) -> None:
        self._raw.close()


def _index_records(fd: int, end: int):
    """Index the top-level records of the first ``end`` bytes of an MCAP file (descriptor ``fd``).

    Returns (ChunkIndex list, MetadataIndex list, {channel id: messages}) of the complete
    chunks (with their message indexes) and metadata records, as a writer's summary holds them.
    """
    chunks, metas, counts = [], [], {}
    pos, cur = len(MCAP_MAGIC), None
    while pos + 9 <= end:
        op, length = struct.unpack("<BQ", os.pread(fd, 9, pos))
        if pos + 9 + length > end:
            break
        if op == 0x06:                                    # chunk
            head = os.pread(fd, 32, pos + 9)
            t0, t1, size, _, n = struct.unpack("<QQQII", head)
            comp = os.pread(fd, n, pos + 9 + 32).decode()
            (csize,) = struct.unpack("<Q", os.pread(fd, 8, pos + 9 + 32 + n))
            cur = ChunkIndex(message_start_time=t0, message_end_time=t1, chunk_start_offset=pos,
                             chunk_length=9 + length, message_index_offsets={},
                             message_index_length=0, compression=comp, compressed_size=csize,
                             uncompressed_size=size)
            chunks.append(cur)
        elif op == 0x07 and cur is not None:              # message index of the chunk before
            cid, n = struct.unpack("<HI", os.pread(fd, 6, pos + 9))
            cur.message_index_offsets[cid] = pos
            cur.message_index_length += 9 + length
            counts[cid] = counts.get(cid, 0) + n // 16
        elif op == 0x0C:                                  # metadata
            (n,) = struct.unpack("<I", os.pread(fd, 4, pos + 9))
            metas.append(MetadataIndex(offset=pos, length=9 + length,
                                       name=os.pread(fd, n, pos + 13).decode()))
            cur = None
        else:
            cur = None
        pos += 9 + length
    return chunks, metas, counts


class McapRecorder:
    """Write ROS 2 messages into an MCAP file (context manager).

    A failed write (disk full ...) raises :class:`RecordingFailed` once: the file is cut back
    to its last complete record and closed, and later writes are ignored (``failed`` holds
    the error).
    """

    def __init__(self, path, chunk_size: int = 1 << 20, compression: str = "zstd",
                 time_label: str = "log time"):
        self.path = Path(path)
        self.time_label = time_label
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = _TrackedFile(self.path)
        except OSError as exc:
            raise RecordingFailed(f"{self.path}: cannot write: {exc.strerror or exc}") from None
        comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
                "none": CompressionType.NONE}[compression]
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=comp)
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._records: list = []          # Schema and Channel records, for a summary after a failure
        self.count = 0
        self.last_time_ns: int | None = None
        self.failed: RecordingFailed | None = None
        self._guarded(self._writer.start, profile="ros2", library="repatt_ros")

    def _guarded(self, fn, *args, **kwargs):
        """Call a writer method; an OSError cuts the file back and raises RecordingFailed."""
        if self.failed is not None:
            return None
        try:
            return fn(*args, **kwargs)
        except OSError as exc:
            self._file.cut_back()
            end, how = self._file.end, "with its summary"
            try:
                self._file.end_with_summary(self._records)
            except Exception:  # noqa: BLE001 - no room for the summary: the chunks stay readable
                self._file.end = end
                self._file.cut_back()
                how = "without a summary"
            self._file.close()
            when = "before the first message" if self.last_time_ns is None else \
                f"at {self.time_label} {self.last_time_ns * 1e-9:.3f} s"
            self.failed = RecordingFailed(
                f"{self.path}: {exc.strerror or exc} while recording {when}; recording stopped, "
                f"the log is readable up to its last complete chunk ({end} bytes, {how})")
            raise self.failed from None

    def channel(self, topic: str, datatype: str, qos_yaml: str = DEFAULT_QOS_YAML) -> int:
        """Channel id of ``topic`` (registered with its schema on first use)."""
        if topic not in self._channels:
            if datatype not in self._schemas:
                definition = message_definition(datatype).encode()
                self._schemas[datatype] = self._guarded(
                    self._writer.register_schema, name=datatype, encoding="ros2msg", data=definition)
                self._records.append(Schema(id=self._schemas[datatype], name=datatype,
                                            encoding="ros2msg", data=definition))
            meta = {"offered_qos_profiles": qos_yaml}
            self._channels[topic] = self._guarded(
                self._writer.register_channel, topic=topic, message_encoding="cdr",
                schema_id=self._schemas[datatype], metadata=meta)
            self._records.append(Channel(id=self._channels[topic], topic=topic, message_encoding="cdr",
                                         schema_id=self._schemas[datatype], metadata=meta))
        return self._channels[topic]

    def write(self, topic: str, msg, log_time_ns: int, publish_time_ns: int | None = None) -> None:
        """Record an rclpy message object at ``log_time_ns`` (ns, usually the sim clock)."""
        from rclpy.serialization import serialize_message  # lazy: rclpy, only in a ROS run
        self.write_raw(topic, datatype_of(msg), serialize_message(msg), log_time_ns, publish_time_ns)

    def write_raw(self, topic, datatype, cdr: bytes, log_time_ns, publish_time_ns=None):
        """Record CDR bytes (as a raw rclpy subscription delivers them); nothing after a failure."""
        if self.failed is not None:
            return
        ch = self.channel(topic, datatype)
        self._guarded(self._writer.add_message, ch, log_time=int(log_time_ns), data=cdr,
                      publish_time=int(log_time_ns if publish_time_ns is None else publish_time_ns))
        self.last_time_ns = int(log_time_ns)
        self.count += 1

    def metadata(self, name: str, values: dict) -> None:
        """Write a metadata record (string keys and values; others are JSON-encoded).

        With a ``crc32`` key (:func:`repatt_ros.tools.mcap.records.metadata_crc`): no CRC of
        MCAP covers a metadata record, so the reader can tell a damaged one.
        """
        record = {str(k): v if isinstance(v, str) else json.dumps(v) for k, v in values.items()
                  if k != "crc32"}
        record["crc32"] = metadata_crc(record)
        self._guarded(self._writer.add_metadata, name, record)

    def close(self) -> None:
        """Write the last chunk and the summary section (statistics, chunk indexes) and close.

        Raises :class:`RecordingFailed` when that write fails (once).
        """
        if self._file.closed:
            return
        self._guarded(self._writer.finish)
        self._file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def read_messages(path, topics=None, decode=True, verify: bool = False):
    """Messages of an MCAP log as (topic, log_time_ns, message) in log-time order.

    ``decode``: rclpy-free decoding by mcap-ros2-support (objects with the fields as
    attributes); ``False`` gives the CDR bytes.  Read by
    :class:`repatt_ros.tools.mcap.reading.McapLog`: the chunks read validated, a damaged one
    left out with a :class:`DamagedLog` warning naming its log-time range (once one is met,
    or with ``verify``, every chunk of the log is checked and its damage named); a file
    without a usable summary is read as a stream up to its last complete record, with a
    :class:`TruncatedLog` warning.
    """
    with McapLog(path) as log:
        log.whole_reads = verify
        yield from log.messages(list(topics) if topics else None, decode=decode)
        damage_warnings(log, stacklevel=3, verify=verify)
