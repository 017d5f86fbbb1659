"""Reading MCAP logs: one reader for every tool, checked, never misread, damage named.

:class:`McapLog` is the one way the project reads an MCAP file (``repatt-replay``,
``repatt-fit-sound``, the scripts, through :func:`repatt_ros.tools.mcap.log.read_messages`).
Nothing read from the file is used before it is checked against the bytes there
(:mod:`repatt_ros.tools.mcap.records`), and no message is yielded from data that did not
validate:

* with a summary section whose CRC (in the footer) holds and whose chunk indexes point
  into the data section, the topics, types and time range come from it, and
  :meth:`McapLog.messages` decompresses only the chunks that hold the wanted topics;
* every chunk read is validated (its record against its index, decompression bounded by
  the size it claims, its uncompressed CRC, the framing of every record in it): a damaged
  chunk is left out and named in :attr:`McapLog.damaged` (:class:`Damage`: its log-time
  range, its byte offset, why);
* the messages of a chunk are taken from the validated chunk itself; its message indexes
  (which no CRC covers) are checked against it by :meth:`McapLog.verify`, and a damaged
  one is named in :attr:`McapLog.repaired` (nothing lost);
* without a usable summary (a writer killed, the summary or footer damaged, a summary
  without a CRC) the file is read as a stream of records: chunks validated the same way;
  where the record framing is broken the reader resynchronises at the next chunk that
  validates, naming the bytes skipped (log time between the chunks around them); a file
  that ends mid-record is read up to its last complete record, and :attr:`McapLog.notes`
  says how much was left unread.

:func:`damage_warnings` turns what a read found into :class:`DamagedLog` /
:class:`TruncatedLog` warnings, one per damaged region.  Times are log times in ns (the
world's sim time for ``repatt-swarm --record``), offsets bytes from the start of the file.
"""
from __future__ import annotations

from dataclasses import dataclass
import heapq
import mmap
from pathlib import Path
import struct
from typing import Iterable, Iterator
import warnings
import zlib

from repatt_ros.tools.mcap import records as rec
from repatt_ros.tools.mcap.records import Bad, MAGIC  # noqa: F401 - MAGIC: re-exported

_FOOTER = struct.Struct("<BQQQI")        # opcode, length, summary_start, summary_offset_start, crc


class TruncatedLog(UserWarning):
    """The log ends without its summary: read up to the last complete record."""


class DamagedLog(UserWarning):
    """A region of the log failed validation (CRC, decompression, framing) and was left out."""


@dataclass(frozen=True)
class Damage:
    """A damaged region: log times ``start_ns`` .. ``end_ns`` (ns; None: the log's end), at byte ``offset``.

    ``lost``: the messages there were left out (a chunk, or bytes skipped to the next chunk);
    False: a message index, its chunk's messages read from the chunk itself.
    """

    start_ns: int
    end_ns: int | None
    offset: int
    reason: str
    lost: bool = True

    def describe(self) -> str:
        """``log time A-B s (chunk at byte N): reason``."""
        end = "end" if self.end_ns is None else f"{self.end_ns * 1e-9:.3f}"
        what = "chunk" if self.lost else "message index"
        return (f"log time {self.start_ns * 1e-9:.3f}-{end} s ({what} at byte {self.offset}): "
                f"{self.reason}")

    def as_dict(self) -> dict:
        """Return ``{start_s, end_s, offset, reason, lost}`` for ``--json`` (s; end_s None: the end)."""
        return {"start_s": round(self.start_ns * 1e-9, 9),
                "end_s": None if self.end_ns is None else round(self.end_ns * 1e-9, 9),
                "offset": self.offset, "reason": self.reason, "lost": self.lost}


class McapLog:
    """An MCAP file opened for reading (context manager; see the module docstring).

    Attributes: ``summary`` (mcap's Summary or None; ``summary_problem`` says why not),
    ``channels`` {id: Channel}, ``schemas`` {id: Schema} (from the summary; without one,
    filled as the stream is read), ``damaged`` {offset: :class:`Damage`} (messages lost),
    ``repaired`` {offset: :class:`Damage`} (message indexes; nothing lost), ``notes`` (what
    was not read and why).
    """

    def __init__(self, path):
        self.path = Path(path)
        self._f = open(self.path, "rb")
        self.size = self._f.seek(0, 2)
        self.buf = mmap.mmap(self._f.fileno(), 0, access=mmap.ACCESS_READ) if self.size else b""
        self.damaged: dict[int, Damage] = {}
        self.repaired: dict[int, Damage] = {}
        self.notes: list[str] = []
        self._checked: dict[int, dict[int, int]] = {}    # chunk offset -> {channel: messages}
        self._decoders: dict = {}
        self._streamed_all = False
        self._indexes_checked: set[int] = set()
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
            from mcap.reader import SeekingReader  # lazy: optional dependency (mcap)
            self._f.seek(0)
            summary = SeekingReader(self._f).get_summary()
        except Exception as exc:  # noqa: BLE001 - any damage: no usable summary
            self.summary_problem = f"summary section at byte {start} unreadable ({type(exc).__name__})"
            return None
        if summary is None:
            self.summary_problem = "no summary section"
            return None
        if summary.statistics is not None and summary.statistics.message_count \
                and not summary.chunk_indexes:
            self.summary_problem = "summary section has no chunk index (messages outside chunks)"
            return None
        crcs = False
        for ci in summary.chunk_indexes:
            stop = ci.chunk_start_offset + ci.chunk_length
            if ci.chunk_start_offset < len(MAGIC) or stop > start \
                    or ci.uncompressed_size > rec.MAX_CHUNK_BYTES \
                    or any(not stop <= at < start for at in ci.message_index_offsets.values()):
                self.summary_problem = "summary section's chunk index points outside the data"
                return None
            try:
                crcs = crcs or rec.parse_chunk(self.buf, ci.chunk_start_offset, stop).crc != 0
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
        """Return the readable messages per topic (every chunk validated; requires :attr:`indexed`)."""
        self.verify()
        per_id: dict[int, int] = {}
        for got in self._checked.values():
            for cid, n in got.items():
                per_id[cid] = per_id.get(cid, 0) + n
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
    def _damage(self, offset: int, start: int, end, reason: str, lost: bool = True) -> None:
        (self.damaged if lost else self.repaired).setdefault(
            offset, Damage(int(start), None if end is None else int(end), int(offset), reason, lost))

    def _chunk(self, ci):
        """Return (uncompressed records, messages) of the chunk of index ``ci``, validated; None: damaged."""
        off = ci.chunk_start_offset
        if off in self.damaged:
            return None
        try:
            stop = off + ci.chunk_length
            ch = rec.parse_chunk(self.buf, off, stop)
            if ch.stop != stop or ch.size != ci.uncompressed_size \
                    or (ch.start, ch.end) != (ci.message_start_time, ci.message_end_time) \
                    or ch.compression != ci.compression or ch.data_len != ci.compressed_size:
                raise Bad("chunk record does not match its index")
            data, found = rec.chunk_records(self.buf, ch, self.require_crc)
        except (Bad, struct.error) as exc:
            self._damage(off, ci.message_start_time, ci.message_end_time,
                         str(exc) if isinstance(exc, Bad) else "chunk framing")
            return None
        got: dict[int, int] = {}
        for _, _, cid, _ in found:
            got[cid] = got.get(cid, 0) + 1
        self._checked[off] = got
        return data, found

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
        """Validate every chunk and message index not checked yet; the lost-data damage found (by offset)."""
        if self.summary is not None:
            for ci in self.summary.chunk_indexes:
                off = ci.chunk_start_offset
                if off in self.damaged or off in self._indexes_checked:
                    continue
                got = self._chunk(ci)
                if got is not None:
                    self._check_indexes(ci, *got)
                self._indexes_checked.add(off)
        elif not self._streamed_all:
            for _ in self._streamed(frozenset()):
                pass
        return [self.damaged[k] for k in sorted(self.damaged)]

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
                try:
                    data = self._decoded(cid, data)
                except Exception as exc:  # noqa: BLE001 - a schema that does not fit: named
                    self._damage(-1 - cid, t, t, f"a message on {self.channels[cid].topic} does not "
                                 f"decode with its schema ({type(exc).__name__})")
                    continue
            yield self.channels[cid].topic, t, data

    def damage_cut(self) -> int | None:
        """Log time (ns) of the start of the earliest lost-data damage found, or None."""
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
                got = self._chunk(chunks[k])
                for t, pos, cid, data in (got[1] if got is not None else ()):
                    if (ids is None or cid in ids) and cid in self.channels:
                        heapq.heappush(heap, (t, off, pos, cid, data))
                k += 1
            if heap:
                t, _, _, cid, data = heapq.heappop(heap)
                yield cid, t, data

    # --- without a summary: the records as a stream ------------------------------------
    def _streamed(self, wanted) -> Iterator[tuple[int, int, bytes]]:
        """Read the records from the start of the file to the data's end (or the last complete one).

        Schemas, channels and messages, in and out of chunks; chunks validated; broken
        framing skipped to the next chunk that validates (the bytes skipped named).
        """
        buf, size = self.buf, self.size
        self._stream_defs: set[tuple[int, int]] = set()     # (opcode, id) defined inside a chunk
        self.require_crc = False
        self.notes = []
        if buf[:len(MAGIC)] != MAGIC:
            self.notes.append("not an MCAP file (no magic)")
            self._streamed_all = True
            return
        pos, prev_end = len(MAGIC), None
        self._pending = None                  # (offset, reason) of bytes skipped, until the next chunk
        while pos < size:
            if pos + 9 > size:
                break
            op, length = struct.unpack_from("<BQ", buf, pos)
            stop = pos + 9 + length
            if op not in rec.KNOWN_OPS or length > size or stop > size:
                found = self._resync(pos, "record framing broken", wanted, prev_end)
                if found is None:
                    break
                pos, prev_end = found[0], found[1]
                yield from found[2]
                continue
            if op == rec.OP_CHUNK:
                try:
                    ch = rec.parse_chunk(buf, pos, size)
                    defs: list = []
                    _, msgs = rec.chunk_records(buf, ch, self.require_crc, None, defs)
                except (Bad, struct.error) as exc:
                    found = self._resync(pos, f"chunk damaged ({exc if isinstance(exc, Bad) else 'framing'})",
                                         wanted, prev_end)
                    if found is None:
                        break
                    pos, prev_end = found[0], found[1]
                    yield from found[2]
                    continue
                yield from self._took_chunk(ch, defs, msgs, wanted, prev_end)
                pos, prev_end = ch.stop, ch.end
                continue
            if op in (rec.OP_DATA_END, rec.OP_FOOTER):
                self._finish_stream(pos, prev_end, complete=True)
                return
            if op in (rec.OP_SCHEMA, rec.OP_CHANNEL):
                try:
                    d = rec.read_definition(op, buf[pos + 9:stop])
                except Bad as exc:
                    found = self._resync(pos, str(exc), wanted, prev_end)
                    if found is None:
                        break
                    pos, prev_end = found[0], found[1]
                    yield from found[2]
                    continue
                self._define(op, d, in_chunk=False)
            elif op == rec.OP_MESSAGE and length >= 22:
                _, _, cid, _, t, _ = struct.unpack_from("<BQHIQQ", buf, pos)
                if self._wants(cid, wanted):
                    yield cid, t, bytes(buf[pos + 31:stop])
            pos = stop
        self._finish_stream(pos, prev_end, complete=False)

    def _define(self, op: int, d, in_chunk: bool) -> None:
        """Register a Schema / Channel; one met inside a (validated) chunk wins over a top-level one."""
        key = (op, d.id)
        if not in_chunk and key in self._stream_defs:
            return
        if in_chunk:
            self._stream_defs.add(key)
        (self.schemas if op == rec.OP_SCHEMA else self.channels)[d.id] = d

    def _took_chunk(self, ch, defs, msgs, wanted, prev_end):
        """Register a validated streamed chunk: its definitions, the pending damage; yield its messages."""
        if ch.crc:
            self.require_crc = True       # a writer gives every chunk a CRC or none
        if self._pending is not None:
            off, reason = self._pending
            self._pending = None
            self._damage(off, prev_end if prev_end is not None else 0, ch.start, reason)
        from mcap.records import Schema  # lazy: optional dependency (mcap)
        for d in defs:
            self._define(rec.OP_SCHEMA if isinstance(d, Schema) else rec.OP_CHANNEL, d, in_chunk=True)
        for t, _, cid, payload in msgs:
            if self._wants(cid, wanted):
                yield cid, t, payload

    def _resync(self, bad: int, reason: str, wanted, prev_end=None):
        """Skip from the broken record at ``bad`` to the next chunk that validates.

        Returns (position after it, its end time, its messages) or None (none left: the rest
        is lost).  The bytes skipped are named once (log time from the end of the last good
        chunk to the start of the next).
        """
        if self._pending is None:
            self.regions.add(bad)
            self._pending = (bad, reason)
            self._damage_at_cut = prev_end if prev_end is not None else 0
            self.damaged.setdefault(bad, Damage(int(self._damage_at_cut), None, bad, reason))
        found = rec.find_chunk(self.buf, bad + 1, self.size, self.require_crc)
        if found is None:
            return None
        ch, _, defs, msgs = found
        if self.damaged.get(bad) is not None and self.damaged[bad].end_ns is None:
            del self.damaged[bad]          # named again with its end, by _took_chunk
        return ch.stop, ch.end, list(self._took_chunk(ch, defs, msgs, wanted, prev_end))

    def _finish_stream(self, pos: int, prev_end, complete: bool) -> None:
        """Note how the stream ended: at the data's end, or cut (what was left unread)."""
        self._streamed_all = True
        if self._pending is not None:      # bytes skipped and no chunk after them
            off, reason = self._pending
            self._pending = None
            if self._footer_ok:            # the file is whole: damage up to its summary
                return
            self.damaged.pop(off, None)
            self.notes.append(f"log is truncated ({reason} at byte {off}); read up to there, the "
                              f"last {self.size - off} bytes are lost (log time "
                              f"{(prev_end or 0) * 1e-9:.3f} s on)")
            return
        if complete:
            self.notes.append(f"log read as a stream ({self.summary_problem or 'no summary'}); "
                              "all its records were read")
        elif pos >= self.size:
            self.notes.append("log has no summary (writer did not finish); all complete records "
                              "were read")
        else:
            self.notes.append(f"log is truncated; read up to byte {pos} of {self.size}, the last "
                              f"{self.size - pos} bytes (after the last complete record) are lost")

    def _wants(self, cid: int, wanted) -> bool:
        ch = self.channels.get(cid)
        return ch is not None and (wanted is None or ch.topic in wanted)

    # --- file -------------------------------------------------------------------
    def close(self) -> None:
        if isinstance(self.buf, mmap.mmap):
            self.buf.close()
        self._f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def damage_warnings(log: McapLog, stacklevel: int = 2) -> None:
    """Warn once per damaged region (:class:`DamagedLog`) and per note (:class:`TruncatedLog`).

    Every chunk and message index is validated first (:meth:`McapLog.verify`), so that a
    verb names every damaged region, not only those holding the topics it read.
    """
    log.verify()
    for d in sorted(log.damaged.values(), key=lambda d: d.offset):
        what = "damaged region left out" if d.offset in log.regions else "damaged chunk left out"
        warnings.warn(f"{log.path}: {what}: {d.describe()}", DamagedLog, stacklevel=stacklevel + 1)
    for d in sorted(log.repaired.values(), key=lambda d: d.offset):
        warnings.warn(f"{log.path}: damaged message index (nothing lost): {d.describe()}",
                      DamagedLog, stacklevel=stacklevel + 1)
    for note in log.notes:
        warnings.warn(f"{log.path}: {note}", TruncatedLog, stacklevel=stacklevel + 1)
