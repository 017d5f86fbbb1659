"""Reading MCAP logs: one reader for every tool, indexed, validated, damage named.

:class:`McapLog` is the one way the project reads an MCAP file (``repatt-replay``,
``repatt-fit-sound``, the scripts, through :func:`repatt_ros.tools.mcap.log.read_messages`):

* with a summary section (validated by its CRC in the footer) the topics, types, counts
  and time range come from it without reading a message, and :meth:`McapLog.messages`
  decompresses only the chunks that hold the wanted topics and picks their messages out by
  the chunks' message indexes (``ros2 bag info`` / the mcap reader's way);
* every chunk read is validated (its record against the chunk index, decompression, its
  uncompressed CRC): a damaged chunk is left out and named in :attr:`McapLog.damaged`
  (:class:`Damage`: its log-time range from the chunk index, in ns);
* without a usable summary (a writer killed or out of disk space) the file is read as a
  stream of records up to the last complete one, chunks validated the same way, and
  :attr:`McapLog.notes` says how much was left unread.

:func:`damage_warnings` turns what a read found into :class:`DamagedLog` /
:class:`TruncatedLog` warnings.  Times are log times in ns (the world's sim time for
``repatt-swarm --record``).
"""
from __future__ import annotations

from dataclasses import dataclass
import heapq
import io
from pathlib import Path
import struct
from typing import Iterable, Iterator
import warnings
import zlib

MAGIC = b"\x89MCAP0\r\n"
_OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK, _OP_MESSAGE_INDEX = 0x03, 0x04, 0x05, 0x06, 0x07
_FOOTER = struct.Struct("<BQQQI")        # opcode, length, summary_start, summary_offset_start, crc
_MESSAGE = struct.Struct("<BQHIQQ")      # opcode, length, channel_id, sequence, log_time, publish_time
_CHUNK_HEAD = struct.Struct("<BQQQQI")   # opcode, length, start, end, uncompressed_size, crc


class TruncatedLog(UserWarning):
    """The log ends without its summary: read up to the last complete record."""


class DamagedLog(UserWarning):
    """A chunk of the log failed validation (CRC, decompression, framing) and was left out."""


@dataclass(frozen=True)
class Damage:
    """A chunk left out: log times ``start_ns`` .. ``end_ns`` (ns), at byte ``offset``."""

    start_ns: int
    end_ns: int
    offset: int
    reason: str

    def describe(self) -> str:
        """``log time A-B s (chunk at byte N): reason``."""
        return (f"log time {self.start_ns * 1e-9:.3f}-{self.end_ns * 1e-9:.3f} s "
                f"(chunk at byte {self.offset}): {self.reason}")

    def as_dict(self) -> dict:
        """Return ``{start_s, end_s, offset, reason}`` (s of log time) for ``--json``."""
        return {"start_s": round(self.start_ns * 1e-9, 9), "end_s": round(self.end_ns * 1e-9, 9),
                "offset": self.offset, "reason": self.reason}


class _Bad(Exception):
    """A chunk that does not validate (the message says why)."""


def _decompress(compression: str, data: bytes, size: int, crc: int) -> bytes:
    """Return the uncompressed records of a chunk, checked against ``size`` (bytes) and ``crc``."""
    try:
        if compression == "zstd":
            import zstandard
            out = zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
        elif compression == "lz4":
            import lz4.frame
            out = lz4.frame.decompress(data)
        elif compression == "":
            out = bytes(data)
        else:
            raise _Bad(f"unknown compression {compression!r}")
    except _Bad:
        raise
    except Exception as exc:  # noqa: BLE001 - zstd / lz4 errors: the data is damaged
        raise _Bad(f"{compression} decompression failed ({' '.join(str(exc).split()) or type(exc).__name__})")
    if len(out) != size:
        raise _Bad(f"uncompressed size {len(out)} instead of {size} bytes")
    if crc and zlib.crc32(out) != crc:
        raise _Bad("CRC mismatch")
    return out


def _scan(data: bytes, ids=None, defs: list | None = None) -> list[tuple[int, int, int, bytes]]:
    """Return the messages (log_time, position, channel_id, data) of uncompressed chunk records.

    ``ids``: only these channels; ``defs``: a list that gets the Schema and Channel records
    met (mcap's records); a record running past the end raises :class:`_Bad`.
    """
    out, pos, end = [], 0, len(data)
    while pos < end:
        if pos + 9 > end:
            raise _Bad("record framing")
        op, length = struct.unpack_from("<BQ", data, pos)
        stop = pos + 9 + length
        if stop > end:
            raise _Bad("record framing")
        if op == _OP_MESSAGE:
            _, _, cid, _, t, _ = _MESSAGE.unpack_from(data, pos)
            if ids is None or cid in ids:
                out.append((t, pos, cid, data[pos + _MESSAGE.size:stop]))
        elif defs is not None and op in (_OP_SCHEMA, _OP_CHANNEL):
            from mcap.data_stream import ReadDataStream
            from mcap.records import Channel, Schema
            kind = Schema if op == _OP_SCHEMA else Channel
            defs.append(kind.read(ReadDataStream(io.BytesIO(data[pos + 9:stop]))))
        pos = stop
    return out


class McapLog:
    """An MCAP file opened for reading (context manager; see the module docstring).

    Attributes: ``summary`` (mcap's Summary or None), ``channels`` {id: Channel},
    ``schemas`` {id: Schema} (from the summary; without one, filled as the stream is
    read), ``damaged`` {chunk offset: :class:`Damage`}, ``notes`` (what was not read and why).
    """

    def __init__(self, path):
        self.path = Path(path)
        self._f = open(self.path, "rb")
        self.size = self._f.seek(0, 2)
        self.damaged: dict[int, Damage] = {}
        self.notes: list[str] = []
        self._checked: set[int] = set()
        self._decoders: dict = {}
        self.summary = self._read_summary()
        self.channels = dict(self.summary.channels) if self.summary is not None else {}
        self.schemas = dict(self.summary.schemas) if self.summary is not None else {}

    # --- the summary section ----------------------------------------------
    def _read_summary(self):
        """Return the summary section when the footer points to one whose CRC holds, else None.

        ``summary_problem`` says why there is none.
        """
        self.summary_problem = None
        if self.size < len(MAGIC) * 2 + _FOOTER.size:
            self.summary_problem = "too short for a footer"
            return None
        self._f.seek(self.size - len(MAGIC) - _FOOTER.size)
        tail = self._f.read(_FOOTER.size + len(MAGIC))
        op, length, start, _, crc = _FOOTER.unpack_from(tail)
        if tail[_FOOTER.size:] != MAGIC or op != 0x02 or length != 20:
            self.summary_problem = "no footer (the writer did not finish)"
            return None
        if start == 0 or start >= self.size:
            self.summary_problem = "no summary section"
            return None
        if crc:
            self._f.seek(start)
            body = self._f.read(self.size - len(MAGIC) - 4 - start)
            if zlib.crc32(body) != crc:
                self.summary_problem = "summary section damaged (CRC mismatch)"
                return None
        try:
            from mcap.reader import SeekingReader
            self._f.seek(0)
            summary = SeekingReader(self._f).get_summary()
        except Exception as exc:  # noqa: BLE001 - any damage: no usable summary
            self.summary_problem = f"summary section unreadable ({type(exc).__name__})"
            return None
        if summary is not None and summary.statistics is not None \
                and summary.statistics.message_count and not summary.chunk_indexes:
            self.summary_problem = "summary section has no chunk index"
            return None
        return summary

    @property
    def indexed(self) -> bool:
        """Return True when the summary section is usable (reads seek by its chunk indexes)."""
        return self.summary is not None

    def counts(self) -> dict[str, int]:
        """Return the messages per topic from the summary's statistics.

        Less those of the damaged chunks found so far (their message indexes); requires
        :attr:`indexed`.
        """
        stats = self.summary.statistics
        per_id = dict(stats.channel_message_counts) if stats is not None else {}
        for ci in self.summary.chunk_indexes:
            if ci.chunk_start_offset in self.damaged:
                for cid, n in self._index_counts(ci).items():
                    per_id[cid] = max(0, per_id.get(cid, 0) - n)
        out: dict[str, int] = {}
        for cid, ch in self.channels.items():
            out[ch.topic] = out.get(ch.topic, 0) + per_id.get(cid, 0)
        return out

    def time_range(self) -> tuple[int, int] | None:
        """(first, last) log time in ns from the summary's statistics (None: no message)."""
        stats = self.summary.statistics if self.summary is not None else None
        if stats is None or not stats.message_count:
            return None
        return stats.message_start_time, stats.message_end_time

    # --- chunks ------------------------------------------------------------
    def _damage(self, offset: int, start: int, end: int, reason: str) -> None:
        self.damaged.setdefault(offset, Damage(int(start), int(end), int(offset), reason))

    def _chunk(self, ci) -> bytes | None:
        """Return the validated uncompressed records of the chunk of index ``ci``, or None (damaged)."""
        off = ci.chunk_start_offset
        if off in self.damaged:
            return None
        try:
            self._f.seek(off)
            raw = self._f.read(ci.chunk_length)
            if len(raw) != ci.chunk_length or len(raw) < _CHUNK_HEAD.size + 4:
                raise _Bad("chunk cut short")
            op, length, start, end, size, crc = _CHUNK_HEAD.unpack_from(raw)
            if op != _OP_CHUNK or 9 + length != ci.chunk_length or size != ci.uncompressed_size \
                    or (start, end) != (ci.message_start_time, ci.message_end_time):
                raise _Bad("chunk record does not match its index")
            pos = _CHUNK_HEAD.size
            (n,) = struct.unpack_from("<I", raw, pos)
            compression = raw[pos + 4:pos + 4 + n].decode("utf-8", "replace")
            pos += 4 + n
            (n,) = struct.unpack_from("<Q", raw, pos)
            if compression != ci.compression or n != ci.compressed_size or pos + 8 + n != len(raw):
                raise _Bad("chunk record does not match its index")
            data = _decompress(compression, raw[pos + 8:], size, crc)
        except (_Bad, struct.error) as exc:
            self._damage(off, ci.message_start_time, ci.message_end_time,
                         str(exc) if isinstance(exc, _Bad) else "chunk framing")
            return None
        self._checked.add(off)
        return data

    def _index_entries(self, ci, cid: int):
        """Return the (log_time, offset) pairs of channel ``cid`` in the chunk (message index), or None."""
        at = ci.message_index_offsets.get(cid)
        if at is None:
            return []
        self._f.seek(at)
        head = self._f.read(15)
        if len(head) < 15:
            return None
        op, _, ch, n = struct.unpack("<BQHI", head)
        if op != _OP_MESSAGE_INDEX or ch != cid or n % 16 or n > ci.uncompressed_size * 2:
            return None
        body = self._f.read(n)
        if len(body) != n:
            return None
        return list(struct.iter_unpack("<QQ", body))

    def _index_counts(self, ci) -> dict[int, int]:
        out = {}
        for cid in ci.message_index_offsets:
            entries = self._index_entries(ci, cid)
            out[cid] = len(entries) if entries else 0
        return out

    def _chunk_messages(self, ci, ids) -> list[tuple[int, int, int, bytes]]:
        """Return the messages (log_time, position, channel_id, data) of channels ``ids`` in a chunk.

        ``ids`` None: all.  Picked out by the chunk's message indexes (a whole scan when they
        do not fit the chunk).
        """
        data = self._chunk(ci)
        if data is None:
            return []
        if ids is None or not ci.message_index_offsets:
            picked = None
        else:
            picked = []
            for cid in ids & ci.message_index_offsets.keys():
                entries = self._index_entries(ci, cid)
                if entries is None:
                    picked = None
                    break
                for t, pos in entries:
                    try:
                        op, length, ch, _, lt, _ = _MESSAGE.unpack_from(data, pos)
                    except struct.error:
                        op = None
                    if op != _OP_MESSAGE or ch != cid or lt != t or pos + 9 + length > len(data):
                        picked = None
                        break
                    picked.append((t, pos, cid, data[pos + _MESSAGE.size:pos + 9 + length]))
                if picked is None:
                    break
        if picked is None:
            try:
                picked = _scan(data, ids)
            except _Bad as exc:
                self._damage(ci.chunk_start_offset, ci.message_start_time, ci.message_end_time,
                             str(exc))
                return []
        picked.sort(key=lambda m: (m[0], m[1]))
        return picked

    def verify(self) -> list[Damage]:
        """Validate every chunk not read yet; the damage found (sorted by offset)."""
        if self.summary is not None:
            for ci in self.summary.chunk_indexes:
                if ci.chunk_start_offset not in self._checked:
                    self._chunk(ci)
        return [self.damaged[k] for k in sorted(self.damaged)]

    # --- messages -------------------------------------------------------------
    def _decoded(self, cid: int, data: bytes):
        dec = self._decoders.get(cid)
        if dec is None:
            from mcap_ros2.decoder import DecoderFactory
            ch = self.channels[cid]
            dec = self._decoders[cid] = DecoderFactory().decoder_for(
                ch.message_encoding, self.schemas.get(ch.schema_id))
        return dec(data)

    def messages(self, topics: Iterable[str] | None = None, decode: bool = False,
                 until_damage: bool = False) -> Iterator[tuple[str, int, object]]:
        """(topic, log_time_ns, CDR bytes or decoded message) of ``topics`` (None: all).

        Indexed: in log-time order, from the chunks holding the topics only.  Otherwise in
        file order up to the last complete record (:attr:`notes` says what was left).
        Damaged chunks are left out (:attr:`damaged`); ``until_damage``: stop before the
        first message at or after the start of the first damaged chunk met (what follows a
        gap cannot be paired with what precedes it).  ``decode``: rclpy-free objects
        (mcap-ros2-support) with the fields of the recorded type as attributes.
        """
        wanted = None if topics is None else set(topics)
        source = self._indexed(wanted) if self.summary is not None else self._streamed(wanted)
        for cid, t, data in source:
            if until_damage and self.damaged and t >= min(d.start_ns for d in self.damaged.values()):
                return
            yield self.channels[cid].topic, t, (self._decoded(cid, data) if decode else data)

    def damage_cut(self) -> int | None:
        """Log time (ns) of the start of the earliest damaged chunk found, or None."""
        return min((d.start_ns for d in self.damaged.values()), default=None)

    def _indexed(self, wanted) -> Iterator[tuple[int, int, bytes]]:
        ids = None if wanted is None else {cid for cid, ch in self.channels.items()
                                           if ch.topic in wanted}
        chunks = [ci for ci in self.summary.chunk_indexes
                  if ids is None or not ci.message_index_offsets
                  or ids & ci.message_index_offsets.keys()]
        chunks.sort(key=lambda ci: (ci.message_start_time, ci.chunk_start_offset))
        heap: list = []
        k = 0
        while k < len(chunks) or heap:
            while k < len(chunks) and (not heap or chunks[k].message_start_time <= heap[0][0]):
                off = chunks[k].chunk_start_offset
                for t, pos, cid, data in self._chunk_messages(chunks[k], ids):
                    heapq.heappush(heap, (t, off, pos, cid, data))
                k += 1
            if heap:
                t, _, _, cid, data = heapq.heappop(heap)
                yield cid, t, data

    def _streamed(self, wanted) -> Iterator[tuple[int, int, bytes]]:
        """Read the records from the start of the file up to the last complete one.

        Schemas, channels and messages, in and out of chunks.
        """
        from mcap.records import Channel, Chunk, Message, Schema
        from mcap.stream_reader import StreamReader
        self._f.seek(0)
        read_to = 0
        stream = StreamReader(self._f, skip_magic=False, emit_chunks=True)
        try:
            for record in stream.records:
                if isinstance(record, Chunk):
                    yield from self._stream_chunk(record, read_to, wanted)
                elif isinstance(record, Schema):
                    self.schemas[record.id] = record
                elif isinstance(record, Channel):
                    self.channels[record.id] = record
                elif isinstance(record, Message) and self._wants(record.channel_id, wanted):
                    yield record.channel_id, record.log_time, record.data
                read_to = self._f.tell()
        except Exception as exc:  # noqa: BLE001 - any damage at the cut ends the stream
            lost = max(0, self.size - read_to)
            if not lost:        # the file ends at a record boundary (cut back after a failed write)
                self.notes.append("log has no summary (writer did not finish); all complete "
                                  "records were read")
                return
            self.notes.append(f"log is truncated ({type(exc).__name__}); read up to byte "
                              f"{read_to} of {self.size}, about {lost} bytes after the last "
                              "complete chunk are lost")
            return
        self.notes.append("log has no summary (writer did not finish); all complete records "
                          "were read")

    def _wants(self, cid: int, wanted) -> bool:
        ch = self.channels.get(cid)
        return ch is not None and (wanted is None or ch.topic in wanted)

    def _stream_chunk(self, chunk, offset: int, wanted):
        """Yield the messages of a streamed chunk, validated (its schemas and channels registered)."""
        from mcap.records import Schema
        defs: list = []
        try:
            data = _decompress(chunk.compression, chunk.data, chunk.uncompressed_size,
                               chunk.uncompressed_crc)
            found = _scan(data, None, defs)
        except Exception as exc:  # noqa: BLE001 - CRC, decompression or framing
            self._damage(offset, chunk.message_start_time, chunk.message_end_time,
                         str(exc) if isinstance(exc, _Bad) else "chunk framing")
            return
        for record in defs:
            (self.schemas if isinstance(record, Schema) else self.channels)[record.id] = record
        for t, _, cid, payload in found:
            if self._wants(cid, wanted):
                yield cid, t, payload

    # --- file -------------------------------------------------------------------
    def close(self) -> None:
        self._f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def damage_warnings(log: McapLog, stacklevel: int = 2) -> None:
    """Warn once per damaged chunk (:class:`DamagedLog`) and per note (:class:`TruncatedLog`)."""
    for d in sorted(log.damaged.values(), key=lambda d: d.offset):
        warnings.warn(f"{log.path}: damaged chunk left out: {d.describe()}", DamagedLog,
                      stacklevel=stacklevel + 1)
    for note in log.notes:
        warnings.warn(f"{log.path}: {note}", TruncatedLog, stacklevel=stacklevel + 1)
