"""The log read as a stream of records, where its summary section cannot be trusted (:class:`StreamReading`).

A base of :class:`repatt_ros.tools.mcap.reading.McapLog` (apart for the size of the modules):
the record-by-record walk from the magic to the end, its definitions, the chunks it takes, the
resynchronisation after broken framing and the notes of a truncated end; and
:class:`Damage`, a damaged region as every reader names it.
"""
from __future__ import annotations

from dataclasses import dataclass
import struct
from typing import Iterator

from repatt_ros.tools.mcap import records as rec
from repatt_ros.tools.mcap.records import Bad, MAGIC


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


class StreamReading:
    """The streaming half of :class:`repatt_ros.tools.mcap.reading.McapLog` (on the log's state)."""

    def _streamed(self, wanted) -> Iterator[tuple[int, int, bytes]]:
        """Read the records from the start of the file to the data's end (or the last complete one).

        Schemas, channels and messages, in and out of chunks; chunks validated; broken
        framing skipped to the next chunk that validates (the bytes skipped named).
        """
        buf, size = self.buf, self.size
        self._stream_defs: set[tuple[int, int]] = set()     # (opcode, id) defined inside a chunk
        self.require_crc = False
        self._stream_chunked = False          # a chunk met: messages outside chunks are not taken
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
                if self._stream_chunked:     # a chunked writer puts every message in a chunk: no
                    found = self._resync(pos, "message record outside the chunks (no CRC covers it)",
                                         wanted, prev_end)       # CRC covers this one (a flipped opcode?)
                    if found is None:
                        break
                    pos, prev_end = found[0], found[1]
                    yield from found[2]
                    continue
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
        self._stream_chunked = True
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
