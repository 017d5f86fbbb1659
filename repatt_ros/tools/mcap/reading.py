"""Reading MCAP logs: one reader for every tool, checked, never misread, damage named.

:class:`McapLog` is the one way the project reads an MCAP file (``repatt-replay``,
``repatt-fit-sound``, the scripts, through :func:`repatt_ros.tools.mcap.log.read_messages`).
Nothing read from the file is used before it is checked against the bytes there
(:mod:`repatt_ros.tools.mcap.records`), and no message is yielded from data that did not
validate:

* a summary section is trusted when the footer is whole, its offsets lie inside the file,
  its CRC (in the footer) holds and every chunk index points into the data section: the
  topics, types, counts (its statistics) and time range come from it without reading a
  chunk, and :meth:`McapLog.messages` decompresses only the chunks that hold the wanted
  topics;
* every chunk read is validated: its record against its index, decompression bounded by
  the size it claims, its uncompressed CRC; its wanted messages are picked out by their
  message indexes (which no CRC covers), each entry checked against the validated chunk (a
  Message record of that channel and log time at that position, framed within the chunk,
  inside the chunk's time range); a chunk without a CRC, or one read whole, is checked
  whole (:func:`repatt_ros.tools.mcap.records.tile`: every record framed, every message
  index listing exactly its channel's messages).  A chunk whose indexes do not fit is
  scanned record by record instead; a damaged chunk is left out and named in
  :attr:`McapLog.damaged` (:class:`Damage`: its log-time range, its byte offset, why), a
  damaged message index in :attr:`McapLog.repaired` (its messages read from the chunk
  itself: nothing lost);
* :meth:`McapLog.verify` checks every chunk whole (``--verify`` of the verbs): all the
  damage there is, also in the chunks no read needed;
* without a usable summary (a writer killed, the summary or footer damaged, a summary
  without a CRC) the file is read as a stream of records: chunks validated and scanned
  record by record (once a chunk was met, a Message record outside the chunks, which no
  CRC covers, is damage: a flipped opcode can make one of a message index); where the
  record framing is broken the reader resynchronises at the next chunk that validates,
  naming the bytes skipped (log time between the chunks around them); a file that ends
  mid-record is read up to its last complete record, and :attr:`McapLog.notes` says how
  much was left unread.

:func:`damage_warnings` turns what a read found into :class:`DamagedLog` /
:class:`TruncatedLog` warnings, one per damaged region; once a read met damage, every
chunk is checked first, so that the damage named is all of it.  Times are log times in ns
(the world's sim time for ``repatt-swarm --record``), offsets bytes from the start of the
file.
"""
from __future__ import annotations

import bisect
import heapq
import io
import mmap
from pathlib import Path
import struct
from typing import Iterable, Iterator
import warnings
import zlib

from repatt_ros.tools.mcap import records as rec
from repatt_ros.tools.mcap.records import Bad, MAGIC  # noqa: F401 - MAGIC: re-exported
from repatt_ros.tools.mcap.streaming import Damage, StreamReading  # noqa: F401 - Damage: re-exported

_FOOTER = struct.Struct("<BQQQI")        # opcode, length, summary_start, summary_offset_start, crc
_CHUNK_INDEX = struct.Struct("<QQQQI")   # start, end, chunk offset, chunk length, offsets' bytes
_OP_CHUNK_INDEX, _OP_ATTACHMENT_INDEX, _OP_STATISTICS, _OP_METADATA_INDEX = 0x08, 0x0A, 0x0B, 0x0D
_OFFSET = struct.Struct("<HQ")           # a ChunkIndex's message index offset: channel id, offset


class TruncatedLog(UserWarning):
    """The log ends without its summary: read up to the last complete record."""


class DamagedLog(UserWarning):
    """A region of the log failed validation (CRC, decompression, framing) and was left out."""


def _read_chunk_index(buf, at: int, stop: int):
    """Return the ChunkIndex record (mcap's) whose body is ``buf[at:stop]``; raises :class:`Bad`."""
    from mcap.records import ChunkIndex  # lazy: optional dependency (mcap)
    if at + _CHUNK_INDEX.size > stop:
        raise Bad("chunk index cut short")
    t0, t1, offset, length, n = _CHUNK_INDEX.unpack_from(buf, at)
    pos = at + _CHUNK_INDEX.size
    if n % _OFFSET.size or pos + n + 8 + 4 > stop:
        raise Bad("chunk index offsets damaged")
    offsets = dict(_OFFSET.iter_unpack(buf[pos:pos + n]))
    pos += n
    (index_length,) = struct.unpack_from("<Q", buf, pos)
    (k,) = struct.unpack_from("<I", buf, pos + 8)
    pos += 12
    if pos + k + 16 > stop:
        raise Bad("chunk index compression damaged")
    compression = bytes(buf[pos:pos + k]).decode()
    compressed, uncompressed = struct.unpack_from("<QQ", buf, pos + k)
    return ChunkIndex(message_start_time=t0, message_end_time=t1, chunk_start_offset=offset,
                      chunk_length=length, message_index_offsets=offsets,
                      message_index_length=index_length, compression=compression,
                      compressed_size=compressed, uncompressed_size=uncompressed)


def read_summary_records(buf, start: int, end: int):
    """Return the Summary (mcap's) of the summary section ``buf[start:end]`` (the footer at ``end``).

    Chunk indexes parsed here (their message index offsets unpacked at C speed), the other
    records by mcap; records of other opcodes are skipped.  Raises :class:`Bad` or mcap's errors.
    """
    from mcap.data_stream import ReadDataStream  # lazy: optional dependency (mcap)
    from mcap.records import AttachmentIndex, Channel, MetadataIndex, Schema, Statistics
    from mcap.summary import Summary
    kinds = {rec.OP_SCHEMA: Schema, rec.OP_CHANNEL: Channel, _OP_STATISTICS: Statistics,
             _OP_ATTACHMENT_INDEX: AttachmentIndex, _OP_METADATA_INDEX: MetadataIndex}
    summary = Summary()
    pos = start
    while pos < end:
        if pos + 9 > end:
            raise Bad("summary record framing")
        op, length = struct.unpack_from("<BQ", buf, pos)
        stop = pos + 9 + length
        if length > end or stop > end:
            raise Bad("summary record framing")
        if op == _OP_CHUNK_INDEX:
            summary.chunk_indexes.append(_read_chunk_index(buf, pos + 9, stop))
        elif op in kinds:
            r = kinds[op].read(ReadDataStream(io.BytesIO(buf[pos + 9:stop])))
            if op == rec.OP_SCHEMA:
                summary.schemas[r.id] = r
            elif op == rec.OP_CHANNEL:
                summary.channels[r.id] = r
            elif op == _OP_STATISTICS:
                summary.statistics = r
            elif op == _OP_ATTACHMENT_INDEX:
                summary.attachment_indexes.append(r)
            else:
                summary.metadata_indexes.append(r)
        pos = stop
    return summary


class McapLog(StreamReading):
    """An MCAP file opened for reading (context manager; see the module docstring).

    Attributes: ``summary`` (mcap's Summary or None; ``summary_problem`` says why not),
    ``channels`` {id: Channel}, ``schemas`` {id: Schema} (from the summary; without one,
    filled as the stream is read), ``damaged`` {offset: :class:`Damage`} (messages lost),
    ``repaired`` {offset: :class:`Damage`} (message indexes; nothing lost), ``notes`` (what
    was not read and why), ``chunks_read`` (chunks decompressed), ``verified`` (every chunk
    checked whole: :meth:`verify`).
    """

    def __init__(self, path):
        self.path = Path(path)
        self._f = open(self.path, "rb")
        self.size = self._f.seek(0, 2)
        self.buf = mmap.mmap(self._f.fileno(), 0, access=mmap.ACCESS_READ) if self.size else b""
        self._fv = None                                  # records.views of the file, made on first use
        self.damaged: dict[int, Damage] = {}
        self.repaired: dict[int, Damage] = {}
        self.notes: list[str] = []
        self._checked: dict[int, dict[int, int]] = {}    # chunk offset -> {channel: messages}: checked whole
        self._decoders: dict = {}
        self._by_topic: dict | None = None              # topic -> channel id, for decoded()
        self._streamed_all = False
        self._stream_chunked = False
        self._indexes_checked: set[int] = set()          # chunks checked whole (framing, every index)
        self.chunks_read = 0
        self.verified = False
        #: every chunk read is checked whole (set by a verb under ``--verify``: :meth:`verify` then
        #: reads no chunk twice)
        self.whole_reads = False
        #: offsets of the damage that is bytes skipped to the next valid chunk (a stream read)
        self.regions: set[int] = set()
        self._pending = None
        self._footer_ok = False
        self.require_crc = False
        self.summary = self._read_summary()
        self.channels = dict(self.summary.channels) if self.summary is not None else {}
        self.schemas = dict(self.summary.schemas) if self.summary is not None else {}

    # --- the summary section ----------------------------------------------
    def _read_summary(self):
        """Return the summary section when it is usable (see the module docstring), else None."""
        self.summary_problem = None
        foot = self.size - len(MAGIC) - _FOOTER.size
        if foot < len(MAGIC):
            self.summary_problem = "too short for a footer"
            return None
        op, length, start, offsets, crc = _FOOTER.unpack_from(self.buf, foot)
        if self.buf[foot + _FOOTER.size:] != MAGIC or op != rec.OP_FOOTER or length != 20:
            self.summary_problem = f"no footer at byte {foot} (the writer did not finish, or damaged)"
            return None
        self._footer_ok = True
        if start == 0:
            self.summary_problem = "no summary section"
            return None
        if not len(MAGIC) < start <= foot or not (offsets == 0 or start <= offsets <= foot):
            self.summary_problem = f"footer at byte {foot} damaged (summary offsets outside the file)"
            return None
        if not crc:
            self.summary_problem = "summary section without a CRC (read as a stream)"
            return None
        if zlib.crc32(self.buf[start:foot + 1 + 8 + 8 + 8]) != crc:
            self.summary_problem = f"summary section at byte {start} damaged (CRC mismatch)"
            return None
        try:
            summary = read_summary_records(self.buf, start, foot)
        except Exception as exc:  # noqa: BLE001 - any damage: no usable summary
            self.summary_problem = f"summary section at byte {start} unreadable ({type(exc).__name__})"
            return None
        if summary.statistics is not None and summary.statistics.message_count \
                and not summary.chunk_indexes:
            self.summary_problem = "summary section has no chunk index (messages outside chunks)"
            return None
        crcs = False
        for ci in summary.chunk_indexes:
            stop = ci.chunk_start_offset + ci.chunk_length
            at = ci.message_index_offsets.values()
            if ci.chunk_start_offset < len(MAGIC) or stop > start \
                    or ci.uncompressed_size > rec.MAX_CHUNK_BYTES \
                    or (at and not stop <= min(at) <= max(at) < start):
                self.summary_problem = "summary section's chunk index points outside the data"
                return None
            if not crcs:
                try:
                    crcs = rec.parse_chunk(self.buf, ci.chunk_start_offset, stop).crc != 0
                except (Bad, struct.error):
                    pass
        self.require_crc = crcs          # a writer gives every chunk a CRC or none
        self.data_end = start
        return summary

    @property
    def indexed(self) -> bool:
        """Return True when the summary section is usable (reads seek by its chunk indexes)."""
        return self.summary is not None

    def counts(self) -> dict[str, int]:
        """Return the readable messages per topic (every chunk checked whole; requires :attr:`indexed`)."""
        self.verify()
        per_id: dict[int, int] = {}
        for got in self._checked.values():
            for cid, n in got.items():
                per_id[cid] = per_id.get(cid, 0) + n
        out: dict[str, int] = {}
        for cid, ch in self.channels.items():
            out[ch.topic] = out.get(ch.topic, 0) + per_id.get(cid, 0)
        return out

    def stated_counts(self) -> dict[str, int] | None:
        """Return the messages per topic the summary's statistics state (None: no statistics).

        Trusted as the summary section is (its CRC holds); no chunk is read.
        """
        stats = self.summary.statistics if self.summary is not None else None
        if stats is None:
            return None
        out: dict[str, int] = {}
        for cid, ch in self.channels.items():
            out[ch.topic] = out.get(ch.topic, 0) + int(stats.channel_message_counts.get(cid, 0))
        return out

    def time_range(self) -> tuple[int, int] | None:
        """(first, last) log time in ns from the summary's statistics (None: no message)."""
        stats = self.summary.statistics if self.summary is not None else None
        if stats is None or not stats.message_count:
            return None
        return stats.message_start_time, stats.message_end_time

    def metadata_records(self) -> list[tuple[str, dict]]:
        """Return the (name, values) of the metadata records the summary's metadata index lists.

        Each record read where its index entry says (inside the data section, opcode 0x0C,
        its body read whole by mcap).  Raises :class:`Bad` (read the file as a stream then).
        """
        from mcap.data_stream import ReadDataStream  # lazy: optional dependency (mcap)
        from mcap.records import Metadata
        out = []
        for mi in self.summary.metadata_indexes:
            stop = mi.offset + mi.length
            if mi.offset < len(MAGIC) or mi.length < 9 or stop > self.data_end:
                raise Bad("metadata index points outside the data")
            op, length = struct.unpack_from("<BQ", self.buf, mi.offset)
            if op != rec.OP_METADATA or 9 + length != mi.length:
                raise Bad("metadata index does not match its record")
            body = self.buf[mi.offset + 9:stop]
            stream = ReadDataStream(io.BytesIO(body))
            try:
                r = Metadata.read(stream)
            except Exception as exc:  # noqa: BLE001 - a damaged record
                raise Bad(f"metadata record damaged ({type(exc).__name__})") from None
            if stream.count != len(body) or r.name != mi.name:
                raise Bad("metadata record length mismatch")
            out.append((r.name, dict(r.metadata)))
        return out

    # --- chunks ------------------------------------------------------------
    def _damage(self, offset: int, start: int, end, reason: str, lost: bool = True) -> None:
        (self.damaged if lost else self.repaired).setdefault(
            offset, Damage(int(start), None if end is None else int(end), int(offset), reason, lost))

    def _views(self) -> tuple:
        if self._fv is None:
            self._fv = rec.views(self.buf)
        return self._fv

    def _load(self, ci):
        """Return (Chunk, uncompressed records) of the chunk of index ``ci``, validated; None: damaged.

        The record against its index, decompression bounded by the size claimed, the CRC.
        """
        off = ci.chunk_start_offset
        try:
            stop = off + ci.chunk_length
            ch = rec.parse_chunk(self.buf, off, stop)
            if ch.stop != stop or ch.size != ci.uncompressed_size \
                    or (ch.start, ch.end) != (ci.message_start_time, ci.message_end_time) \
                    or ch.compression != ci.compression or ch.data_len != ci.compressed_size:
                raise Bad("chunk record does not match its index")
            if ch.crc == 0 and self.require_crc:
                raise Bad("chunk CRC missing")
            self.chunks_read += 1
            data = rec.decompress(ch.compression, self.buf[ch.data_at:ch.data_at + ch.data_len], ch.size)
            if ch.crc and zlib.crc32(data) != ch.crc:
                raise Bad("CRC mismatch")
        except (Bad, struct.error) as exc:
            self._damage(off, ci.message_start_time, ci.message_end_time,
                         str(exc) if isinstance(exc, Bad) else "chunk framing")
            return None
        return ch, data

    def index_entries(self, ci, cids=None) -> tuple:
        """Return (log_time, position, channel_id) arrays of the message index entries of chunk ``ci``.

        Of channels ``cids`` (None: every channel it indexes), each record's header checked
        (:func:`repatt_ros.tools.mcap.records.index_entries`); the entries are not checked
        against the chunk.  Raises :class:`Bad`.
        """
        offsets = ci.message_index_offsets
        keys = list(offsets) if cids is None else [c for c in cids if c in offsets]
        return rec.index_entries(self._views(), [offsets[c] for c in keys], keys, self.data_end)

    def _chunk(self, ci, ids=None, whole: bool = False) -> list | None:
        """Return the messages (log_time, position, channel_id, data) of channels ``ids`` of a chunk.

        ``ids`` None: every channel.  The chunk validated (:meth:`_load`); its messages picked
        out by their message indexes, each entry checked against it; the chunk checked whole
        (:func:`repatt_ros.tools.mcap.records.tile`) when ``whole``, when every channel is
        wanted and when it has no CRC.  Indexes that do not fit: the chunk is scanned record by
        record and the damaged index named.  In position order; None: the chunk is damaged.
        """
        off = ci.chunk_start_offset
        if off in self.damaged:
            return None
        got = self._load(ci)
        if got is None:
            return None
        ch, data = got
        whole = whole or self.whole_reads or ids is None or ch.crc == 0
        try:
            if whole:
                return self._tiled(ci, ch, data, ids)
            found = []
            offsets = ci.message_index_offsets
            for cid in sorted(ids & offsets.keys()):
                last = -1
                for t, pos, payload in rec.message_index(self.buf, offsets[cid], self.data_end, cid, data):
                    if not ch.start <= t <= ch.end:
                        raise Bad("message time outside the chunk's range")
                    if pos <= last:
                        raise Bad("message index entries out of order")
                    last = pos
                    found.append((t, pos, cid, payload))
            found.sort(key=lambda m: m[1])
            return found
        except (Bad, struct.error):
            found = self._scan(ci, ch, data)
            if found is None:
                return None
            return found if ids is None else [m for m in found if m[2] in ids]

    def _tiled(self, ci, ch, data: bytes, ids) -> list:
        """Check a validated chunk whole by its message indexes (:func:`repatt_ros.tools.mcap.records.tile`).

        Returns the messages of channels ``ids`` (None: all) in position order; raises
        :class:`Bad` when the indexes do not frame the chunk.
        """
        import numpy as np  # lazy: start-up, numpy only for the chunks checked whole
        dv = rec.views(data)
        try:
            t, pos, cid = self.index_entries(ci)
            t, pos, cid, stop = rec.tile(data, dv, t, pos, cid, ch.start, ch.end)
        finally:
            del dv
        self._whole(ci.chunk_start_offset, cid)
        if ids is not None:
            keep = np.isin(cid, np.fromiter(ids, np.int64, len(ids)))
            t, pos, cid, stop = t[keep], pos[keep], cid[keep], stop[keep]
        at = (pos + rec.MESSAGE_HEAD).tolist()
        return [(a, b, c, data[p:s]) for a, b, c, p, s in
                zip(t.tolist(), pos.tolist(), cid.tolist(), at, stop.tolist())]

    def chunk_messages(self, ci, ids=None) -> list | None:
        """Return the messages (log_time, position, channel_id, data) of channels ``ids`` in chunk ``ci``.

        Validated as every read is (:meth:`_chunk`); None: the chunk is damaged (named).
        """
        return self._chunk(ci, None if ids is None else set(ids))

    def _whole(self, off: int, cid) -> None:
        """Note chunk ``off`` checked whole: its messages per channel (``cid``: theirs, an array)."""
        import numpy as np  # lazy: start-up, numpy only for the chunks checked whole
        n = np.bincount(cid) if len(cid) else np.zeros(0, np.int64)
        ids = np.flatnonzero(n)
        self._checked[off] = dict(zip(ids.tolist(), n[ids].tolist()))
        self._indexes_checked.add(off)

    def _scan(self, ci, ch, data: bytes) -> list | None:
        """Scan a validated chunk record by record (its indexes did not fit); None: its framing is damaged.

        Each message index is then checked against the records found; a damaged one is named.
        """
        off = ci.chunk_start_offset
        try:
            found = rec.scan_records(data)
            for t, _, _, _ in found:
                if not ch.start <= t <= ch.end:
                    raise Bad("message time outside the chunk's range")
        except (Bad, struct.error) as exc:
            self._damage(off, ci.message_start_time, ci.message_end_time,
                         str(exc) if isinstance(exc, Bad) else "record framing")
            return None
        self._check_indexes(ci, data, found)
        got: dict[int, int] = {}
        for _, _, cid, _ in found:
            got[cid] = got.get(cid, 0) + 1
        self._checked[off] = got
        self._indexes_checked.add(off)
        return found

    def _check_indexes(self, ci, data: bytes, found) -> None:
        """Check the chunk's message indexes against its validated records; name a damaged one."""
        where: dict[int, list[int]] = {}
        for _, pos, cid, _ in found:
            where.setdefault(cid, []).append(pos)
        for cid, at in sorted(ci.message_index_offsets.items(), key=lambda kv: kv[1]):
            try:
                entries = rec.message_index(self.buf, at, self.data_end, cid, data)
                if sorted(pos for _, pos, _ in entries) != sorted(where.get(cid, [])):
                    raise Bad("message index does not list the chunk's messages")
            except (Bad, struct.error) as exc:
                self._damage(at, ci.message_start_time, ci.message_end_time,
                             f"{exc if isinstance(exc, Bad) else 'framing'}; its messages were "
                             "read from the validated chunk", lost=False)

    def verify(self) -> list[Damage]:
        """Check every chunk and message index not checked whole yet; the lost-data damage found (by offset).

        Every chunk decompressed, its CRC checked, its records framed and every message index
        checked against them (:func:`repatt_ros.tools.mcap.records.tile`); without a summary,
        the whole stream read.
        """
        if self.summary is not None:
            for ci in self.summary.chunk_indexes:
                off = ci.chunk_start_offset
                if off in self.damaged or off in self._indexes_checked:
                    continue
                self._chunk(ci, ids=frozenset(), whole=True)
        elif not self._streamed_all:
            for _ in self._streamed(frozenset()):
                pass
        self.verified = True
        return [self.damaged[k] for k in sorted(self.damaged)]

    def sample_chunks(self, cid: int, times) -> list | None:
        """Return the chunk indexes holding, for each of ``times`` (ns), the last message of ``cid`` by then.

        From the channel's message indexes alone (each record's header checked, each entry's
        log time inside its chunk's range; the entries are checked against their chunks when
        these are read).  Ties of log time go to the later chunk, then the later position, as
        :meth:`messages` orders them.  None: an index does not check out (read the channel
        whole then).
        """
        entries = []
        for k, ci in enumerate(self.summary.chunk_indexes):
            at = ci.message_index_offsets.get(cid)
            if at is None:
                continue
            try:
                if at + 15 > self.data_end:
                    raise Bad("message index cut short")
                op, length, ch, n = struct.unpack_from("<BQHI", self.buf, at)
                if op != rec.OP_MESSAGE_INDEX or ch != cid or n % 16 or length != 6 + n \
                        or at + 15 + n > self.data_end:
                    raise Bad("message index damaged")
            except (Bad, struct.error):
                return None
            for t, pos in struct.iter_unpack("<QQ", self.buf[at + 15:at + 15 + n]):
                if not ci.message_start_time <= t <= ci.message_end_time:
                    return None
                entries.append((t, ci.chunk_start_offset, pos, k))
        entries.sort()
        keys = [e[0] for e in entries]
        picked = {entries[j][3] for j in (bisect.bisect_right(keys, tk) - 1 for tk in times) if j >= 0}
        return [self.summary.chunk_indexes[k] for k in sorted(picked)]

    # --- messages -------------------------------------------------------------
    def _decoded(self, cid: int, data: bytes):
        dec = self._decoders.get(cid)
        if dec is None:
            from mcap_ros2.decoder import DecoderFactory  # lazy: optional dependency (mcap_ros2)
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
        first message at or after the start of the first damaged region met (what follows a
        gap cannot be paired with what precedes it).  ``decode``: rclpy-free objects
        (mcap-ros2-support) with the fields of the recorded type as attributes; a message
        its schema cannot decode is left out and named.
        """
        wanted = None if topics is None else set(topics)
        source = self._indexed(wanted) if self.summary is not None else self._streamed(wanted)
        for cid, t, data in source:
            if until_damage and self.damaged and t >= self.damage_cut():
                return
            if decode:
                data = self._decoded_or_named(cid, t, data)
                if data is None:
                    continue
            yield self.channels[cid].topic, t, data

    def decoded(self, topic: str, log_time_ns: int, data: bytes):
        """Return a message of ``topic`` (its CDR bytes, as :meth:`messages` yields them) decoded.

        None when its schema cannot decode it (named, as :meth:`messages` names it).
        """
        if self._by_topic is None or len(self._by_topic) != len(self.channels):
            self._by_topic = {ch.topic: c for c, ch in self.channels.items()}
        return self._decoded_or_named(self._by_topic[topic], log_time_ns, data)

    def _decoded_or_named(self, cid: int, t: int, data: bytes):
        try:
            return self._decoded(cid, data)
        except Exception as exc:  # noqa: BLE001 - a schema that does not fit: named
            self._damage(-1 - cid, t, t, f"a message on {self.channels[cid].topic} does not "
                         f"decode with its schema ({type(exc).__name__})")
            return None

    def damage_cut(self) -> int | None:
        """Log time (ns) of the start of the earliest lost-data damage found, or None."""
        return min((d.start_ns for d in self.damaged.values()), default=None)

    def chunks_of(self, wanted) -> list:
        """Return the chunk indexes holding any of the topics ``wanted`` (None: all), by start time."""
        ids = self._ids(wanted)
        chunks = [ci for ci in self.summary.chunk_indexes
                  if ids is None or not ci.message_index_offsets
                  or ids & ci.message_index_offsets.keys()]
        chunks.sort(key=lambda ci: (ci.message_start_time, ci.chunk_start_offset))
        return chunks

    def _ids(self, wanted):
        return None if wanted is None else {cid for cid, ch in self.channels.items()
                                            if ch.topic in wanted}

    def _indexed(self, wanted, chunks=None) -> Iterator[tuple[int, int, bytes]]:
        ids = self._ids(wanted)
        chunks = self.chunks_of(wanted) if chunks is None else chunks
        heap: list = []
        k = 0
        while k < len(chunks) or heap:
            while k < len(chunks) and (not heap or chunks[k].message_start_time <= heap[0][0]):
                off = chunks[k].chunk_start_offset
                got = self._chunk(chunks[k], ids)
                for t, pos, cid, data in (got if got is not None else ()):
                    if cid in self.channels:
                        heapq.heappush(heap, (t, off, pos, cid, data))
                k += 1
            if heap:
                t, _, _, cid, data = heapq.heappop(heap)
                yield cid, t, data

    # --- without a summary: the records as a stream ------------------------------------
    def close(self) -> None:
        self._fv = None                  # numpy's views of the file, before the map is closed
        if isinstance(self.buf, mmap.mmap):
            self.buf.close()
        self._f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def damage_warnings(log: McapLog, stacklevel: int = 2, verify: bool = False) -> None:
    """Warn once per damaged region (:class:`DamagedLog`) and per note (:class:`TruncatedLog`).

    Once the reads met damage (or with ``verify``) every chunk and message index is checked
    first (:meth:`McapLog.verify`), so that a verb names every damaged region, not only those
    holding the topics it read; a read that met none trusts the summary section for the rest.
    A log without a usable summary is read to its end first.
    """
    if verify or log.damaged or log.repaired or not log.indexed:
        log.verify()                     # (a stream read that stopped early: read to its end)
    for d in sorted(log.damaged.values(), key=lambda d: d.offset):
        what = "damaged region left out" if d.offset in log.regions else "damaged chunk left out"
        warnings.warn(f"{log.path}: {what}: {d.describe()}", DamagedLog, stacklevel=stacklevel + 1)
    for d in sorted(log.repaired.values(), key=lambda d: d.offset):
        warnings.warn(f"{log.path}: damaged message index (nothing lost): {d.describe()}",
                      DamagedLog, stacklevel=stacklevel + 1)
    for note in log.notes:
        warnings.warn(f"{log.path}: {note}", TruncatedLog, stacklevel=stacklevel + 1)
