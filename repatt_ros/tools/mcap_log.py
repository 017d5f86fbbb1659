"""MCAP logs of ROS 2 messages: writing (profile ros2, CDR, ros2msg schemas) and reading back.

:class:`McapRecorder` writes rclpy message objects (or their CDR bytes) into a
chunked, indexed, zstd-compressed MCAP file: profile ``ros2``, message encoding
``cdr`` (the bytes rclpy puts on the wire), schema encoding ``ros2msg`` (the full
message definition with its dependencies, as ``ros2 bag`` writes it) and channel
metadata ``offered_qos_profiles``.  Such files open with the ``mcap`` reader plus
``mcap-ros2-support``, with ``rosbags.highlevel.AnyReader`` and in Foxglove.

:func:`read_messages` reads a log back in log-time order; a file cut short (the
writer was killed) has no summary, so it is read as a stream up to the last
complete record, and the warning says how much was left unread.
"""
from __future__ import annotations

import os
import re
import sys
import warnings
from pathlib import Path

from mcap.writer import CompressionType, Writer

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


class McapRecorder:
    """Write ROS 2 messages into an MCAP file (context manager)."""

    def __init__(self, path, chunk_size: int = 1 << 20, compression: str = "zstd"):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "wb")
        comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
                "none": CompressionType.NONE}[compression]
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=comp)
        self._writer.start(profile="ros2", library="repatt_ros")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self.count = 0

    def channel(self, topic: str, datatype: str, qos_yaml: str = DEFAULT_QOS_YAML) -> int:
        """Channel id of ``topic`` (registered with its schema on first use)."""
        if topic not in self._channels:
            if datatype not in self._schemas:
                self._schemas[datatype] = self._writer.register_schema(
                    name=datatype, encoding="ros2msg", data=message_definition(datatype).encode())
            self._channels[topic] = self._writer.register_channel(
                topic=topic, message_encoding="cdr", schema_id=self._schemas[datatype],
                metadata={"offered_qos_profiles": qos_yaml})
        return self._channels[topic]

    def write(self, topic: str, msg, log_time_ns: int, publish_time_ns: int | None = None) -> None:
        """Record an rclpy message object at ``log_time_ns`` (ns, usually the sim clock)."""
        from rclpy.serialization import serialize_message
        self.write_raw(topic, datatype_of(msg), serialize_message(msg), log_time_ns, publish_time_ns)

    def write_raw(self, topic, datatype, cdr: bytes, log_time_ns, publish_time_ns=None):
        """Record CDR bytes (as a raw rclpy subscription delivers them)."""
        ch = self.channel(topic, datatype)
        self._writer.add_message(ch, log_time=int(log_time_ns), data=cdr,
                                 publish_time=int(log_time_ns if publish_time_ns is None
                                                  else publish_time_ns))
        self.count += 1

    def metadata(self, name: str, values: dict) -> None:
        """A metadata record (string keys and values; others are JSON-encoded)."""
        import json
        self._writer.add_metadata(name, {str(k): v if isinstance(v, str) else json.dumps(v)
                                         for k, v in values.items()})

    def close(self) -> None:
        if self._file.closed:
            return
        self._writer.finish()
        self._file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class TruncatedLog(UserWarning):
    """The log ends without its summary: read up to the last complete record."""


def read_messages(path, topics=None, decode=True):
    """Messages of an MCAP log as (topic, log_time_ns, message) in file order.

    ``decode``: rclpy-free decoding by mcap-ros2-support (objects with the fields as
    attributes); ``False`` gives the CDR bytes.  A truncated file is read as a stream
    up to its last complete record, with a :class:`TruncatedLog` warning.
    """
    from mcap.exceptions import McapError
    from mcap.reader import make_reader
    from mcap.stream_reader import StreamReader
    from mcap.records import Channel, Message, Schema

    factory = None
    if decode:
        from mcap_ros2.decoder import DecoderFactory
        factory = DecoderFactory()
    wanted = set(topics) if topics else None
    size = Path(path).stat().st_size
    with open(path, "rb") as f:
        try:
            reader = make_reader(f, decoder_factories=[factory] if factory else [])
            if reader.get_summary() is None:
                raise McapError("no summary")
            it = reader.iter_decoded_messages(topics=topics, log_time_order=True) if decode \
                else reader.iter_messages(topics=topics, log_time_order=True)
            for item in it:
                channel, message = item[1], item[2]
                yield channel.topic, message.log_time, (item[3] if decode else message.data)
            return
        except (McapError, ValueError, EOFError, KeyError):
            pass
    # no usable summary: stream the records
    schemas, channels, decoders = {}, {}, {}
    read_to = 0
    with open(path, "rb") as f:
        stream = StreamReader(f)
        try:
            for record in stream.records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    ch = channels[record.channel_id]
                    if wanted is None or ch.topic in wanted:
                        if decode:
                            if ch.id not in decoders:
                                decoders[ch.id] = factory.decoder_for(ch.message_encoding,
                                                                      schemas[ch.schema_id])
                            yield ch.topic, record.log_time, decoders[ch.id](record.data)
                        else:
                            yield ch.topic, record.log_time, record.data
                read_to = f.tell()
        except Exception as exc:  # noqa: BLE001 - any damage at the cut ends the stream
            lost = max(0, size - read_to)
            warnings.warn(f"{path}: log is truncated ({type(exc).__name__}); read up to byte "
                          f"{read_to} of {size}, about {lost} bytes after the last complete "
                          "chunk are lost", TruncatedLog, stacklevel=2)
            return
        warnings.warn(f"{path}: log has no summary (writer did not finish); all complete "
                      "records were read", TruncatedLog, stacklevel=2)

