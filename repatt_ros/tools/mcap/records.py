"""MCAP records checked against the bytes there: chunks, message indexes, the summary's pointers.

The low level of :class:`repatt_ros.tools.mcap.reading.McapLog`.  Nothing read from a file
is used before it is checked against what the file holds:

* :func:`parse_chunk`: a Chunk record's header (lengths within the record, a known
  compression, sizes within :data:`MAX_CHUNK_BYTES`); :func:`chunk_records`: its data
  decompressed with the output bounded by the size it claims (zstd and lz4 as streams: the
  memory grows with the bytes actually produced), the uncompressed CRC checked (when the
  log has CRCs) and the records framed (:func:`scan_records`);
* :func:`message_index`: a MessageIndex record's entries, each checked against the
  validated chunk (a Message record of that channel and log time at that position);
* :func:`find_chunk`: the next position at or after an offset where a Chunk record that
  validates starts (the resynchronisation after damage that broke the record framing);
* :func:`checked_metadata`: the ``crc32`` key the project's recorder adds to each
  metadata record (a record without one is taken as it is);
* the vectorised checks (numpy, imported on first use; no Python loop per record), for a
  chunk read whole: :func:`index_entries` (the
  entries of many MessageIndex records at once, each record's header checked),
  :func:`check_entries` (each entry a Message record of its channel and log time at its
  position, framed within the chunk) and :func:`tile` (the entries of every message index
  of a chunk frame the whole chunk: every record starts where the one before it ends, the
  records between messages are schemas and channels; the framing of :func:`scan_records`
  and the check of every message index against it, at numpy speed).

Every function raises :class:`Bad` (its message: why) or returns checked values; offsets
and sizes are bytes, times ns.
"""
from __future__ import annotations

import io
import json
import struct
import zlib

MAGIC = b"\x89MCAP0\r\n"
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK, OP_MESSAGE_INDEX = range(1, 8)
OP_METADATA, OP_DATA_END = 0x0C, 0x0F
#: the opcodes the MCAP specification defines (0x01 .. 0x10)
KNOWN_OPS = frozenset(range(0x01, 0x11))
#: a chunk claiming more uncompressed bytes than this is damaged (the writers here use 1 MiB)
MAX_CHUNK_BYTES = 1 << 30
#: bytes decompressed per piece (zstd and lz4 streams)
PIECE = 1 << 20
#: a zstd chunk claiming at most this many bytes is decompressed in one call (the output
#: bounded by the claim and by the frame's own content size), a larger one as a stream
ONE_SHOT_MAX = 64 << 20
COMPRESSIONS = ("", "zstd", "lz4")

_HEAD = struct.Struct("<BQ")                # opcode, record length
_MESSAGE = struct.Struct("<BQHIQQ")         # opcode, length, channel_id, sequence, log_time, publish_time
_CHUNK = struct.Struct("<BQQQQI")           # opcode, length, start, end, uncompressed_size, crc
_U32, _U64 = struct.Struct("<I"), struct.Struct("<Q")
#: bytes of a Message record before its data
MESSAGE_HEAD = _MESSAGE.size


class Bad(Exception):
    """Bytes that do not hold what they claim (the message says why)."""


class Chunk:
    """A Chunk record's header as read at ``offset``: its fields and where its data lies."""

    __slots__ = ("offset", "length", "start", "end", "size", "crc", "compression",
                 "data_at", "data_len")

    def __init__(self, offset, length, start, end, size, crc, compression, data_at, data_len):
        self.offset, self.length, self.start, self.end = offset, length, start, end
        self.size, self.crc, self.compression = size, crc, compression
        self.data_at, self.data_len = data_at, data_len

    @property
    def stop(self) -> int:
        """Byte offset just past the record."""
        return self.offset + 9 + self.length


def parse_chunk(buf, offset: int, limit: int) -> Chunk:
    """Return the header of the Chunk record at ``offset`` of ``buf`` (bytes / mmap).

    ``limit``: the record must end at or before this offset.  Raises :class:`Bad`.
    """
    if offset < 0 or offset + _CHUNK.size + 4 > limit:
        raise Bad("chunk cut short")
    op, length, start, end, size, crc = _CHUNK.unpack_from(buf, offset)
    if op != OP_CHUNK:
        raise Bad("not a chunk record")
    stop = offset + 9 + length
    if length > limit or stop > limit:
        raise Bad("chunk length runs past the data")
    if start > end:
        raise Bad("chunk time range reversed")
    if size > MAX_CHUNK_BYTES:
        raise Bad(f"chunk claims {size} uncompressed bytes")
    pos = offset + _CHUNK.size
    (n,) = _U32.unpack_from(buf, pos)
    if n > 8 or pos + 4 + n + 8 > stop:
        raise Bad("chunk compression field damaged")
    compression = bytes(buf[pos + 4:pos + 4 + n]).decode("ascii", "replace")
    if compression not in COMPRESSIONS:
        raise Bad(f"unknown compression {compression!r}")
    pos += 4 + n
    (data_len,) = _U64.unpack_from(buf, pos)
    if pos + 8 + data_len != stop:
        raise Bad("chunk data length does not match the record")
    if compression == "" and data_len != size:
        raise Bad("uncompressed chunk of the wrong size")
    return Chunk(offset, length, start, end, size, crc, compression, pos + 8, data_len)


def decompress(compression: str, data: bytes, size: int) -> bytes:
    """Return ``data`` decompressed: exactly ``size`` bytes, never more held in memory than that + a piece."""
    try:
        if compression == "":
            out = bytes(data)
        elif compression == "zstd" and size <= ONE_SHOT_MAX:
            import zstandard  # lazy: optional dependency (zstandard, with mcap)
            claimed = zstandard.frame_content_size(data)
            if claimed not in (-1, size):
                raise Bad(f"uncompressed size {claimed} instead of {size} bytes")
            out = _zstd(zstandard).decompress(data, max_output_size=size)
        elif compression == "zstd":
            import zstandard  # lazy: optional dependency (zstandard, with mcap)
            parts, got = [], 0
            with zstandard.ZstdDecompressor().stream_reader(io.BytesIO(data)) as reader:
                while got <= size:
                    piece = reader.read(min(PIECE, size + 1 - got))
                    if not piece:
                        break
                    parts.append(piece)
                    got += len(piece)
            out = b"".join(parts)
        elif compression == "lz4":
            import lz4.frame  # lazy: optional dependency (lz4, with mcap)
            dec = lz4.frame.LZ4FrameDecompressor()
            parts, got, feed = [], 0, data
            while got <= size:
                piece = dec.decompress(feed, max_length=min(PIECE, size + 1 - got))
                feed = b""
                if not piece:
                    break
                parts.append(piece)
                got += len(piece)
                if dec.eof:
                    break
            out = b"".join(parts)
        else:
            raise Bad(f"unknown compression {compression!r}")
    except Bad:
        raise
    except Exception as exc:  # noqa: BLE001 - zstd / lz4 errors: the data is damaged
        raise Bad(f"{compression} decompression failed "
                  f"({' '.join(str(exc).split())[:80] or type(exc).__name__})") from None
    if len(out) != size:
        raise Bad(f"uncompressed size {len(out)}{'+' if len(out) > size else ''} instead of {size} bytes")
    return out


_ZSTD: list = []


def _zstd(zstandard):
    """Return the process's one ZstdDecompressor (made on first use)."""
    if not _ZSTD:
        _ZSTD.append(zstandard.ZstdDecompressor())
    return _ZSTD[0]


def scan_records(data: bytes, ids=None, defs: list | None = None) -> list[tuple[int, int, int, bytes]]:
    """Return the messages (log_time, position, channel_id, data) of uncompressed chunk records.

    Every record must frame exactly (a record running past the end, one too short for its
    fields or an opcode a chunk may not hold raises :class:`Bad`).  ``ids``: only these
    channels; ``defs``: a list that gets the Schema and Channel records met (mcap's records).
    """
    out, pos, end = [], 0, len(data)
    while pos < end:
        if pos + 9 > end:
            raise Bad("record framing")
        op, length = _HEAD.unpack_from(data, pos)
        stop = pos + 9 + length
        if length > end or stop > end:
            raise Bad("record framing")
        if op == OP_MESSAGE:
            if stop < pos + _MESSAGE.size:
                raise Bad("message record too short")
            _, _, cid, _, t, _ = _MESSAGE.unpack_from(data, pos)
            if ids is None or cid in ids:
                out.append((t, pos, cid, data[pos + _MESSAGE.size:stop]))
        elif op in (OP_SCHEMA, OP_CHANNEL):
            if defs is not None:
                defs.append(read_definition(op, data[pos + 9:stop]))
        else:
            raise Bad(f"record 0x{op:02x} inside a chunk")
        pos = stop
    return out


def read_definition(op: int, body: bytes):
    """Return the Schema / Channel record of ``body`` (mcap's records); raises :class:`Bad`."""
    from mcap.data_stream import ReadDataStream  # lazy: optional dependency (mcap)
    from mcap.records import Channel, Schema
    kind = Schema if op == OP_SCHEMA else Channel
    stream = ReadDataStream(io.BytesIO(body))
    try:
        record = kind.read(stream)
    except Exception as exc:  # noqa: BLE001 - a damaged definition
        raise Bad(f"{kind.__name__.lower()} record damaged ({type(exc).__name__})") from None
    if stream.count != len(body):
        raise Bad(f"{kind.__name__.lower()} record length mismatch")
    return record


def chunk_records(buf, chunk: Chunk, require_crc: bool, ids=None, defs=None):
    """Return (uncompressed bytes, messages of :func:`scan_records`) of a chunk, validated.

    ``require_crc``: a chunk whose CRC field is 0 (no CRC) is refused (the log's other
    chunks have one).  Raises :class:`Bad`.
    """
    if chunk.crc == 0 and require_crc:
        raise Bad("chunk CRC missing")
    data = decompress(chunk.compression, buf[chunk.data_at:chunk.data_at + chunk.data_len], chunk.size)
    if chunk.crc and zlib.crc32(data) != chunk.crc:
        raise Bad("CRC mismatch")
    found = scan_records(data, ids, defs)
    for t, _, _, _ in found:
        if not chunk.start <= t <= chunk.end:
            raise Bad("message time outside the chunk's range")
    return data, found


def message_index(buf, offset: int, limit: int, cid: int, data: bytes) -> list[tuple[int, int, bytes]]:
    """Return the (log_time, position, message data) of channel ``cid`` the MessageIndex at ``offset`` lists.

    Each entry checked against ``data``, the validated uncompressed chunk (a Message record of
    ``cid`` at that log time at that position, framed within the chunk).  Raises :class:`Bad`.
    """
    if offset < 0 or offset + 15 > limit:
        raise Bad("message index cut short")
    op, length, ch, n = struct.unpack_from("<BQHI", buf, offset)
    if op != OP_MESSAGE_INDEX or ch != cid:
        raise Bad("not the channel's message index")
    if n % 16 or length != 6 + n or offset + 15 + n > limit:
        raise Bad("message index length damaged")
    out = []
    body = bytes(buf[offset + 15:offset + 15 + n])
    for t, pos in struct.iter_unpack("<QQ", body):
        if pos + _MESSAGE.size > len(data):
            raise Bad("message index entry outside the chunk")
        mop, mlen, mch, _, mt, _ = _MESSAGE.unpack_from(data, pos)
        stop = pos + 9 + mlen
        if mop != OP_MESSAGE or mch != cid or mt != t or mlen > len(data) or stop > len(data) \
                or stop < pos + _MESSAGE.size:
            raise Bad("message index entry does not match the chunk")
        out.append((t, pos, data[pos + _MESSAGE.size:stop]))
    return out


def find_chunk(buf, start: int, limit: int, require_crc: bool):
    """Return (Chunk, data, definitions, messages) of the first valid chunk at or after ``start``.

    Or None (data: uncompressed).  Candidates are the bytes 0x06 whose header parses (:func:`parse_chunk`) and
    whose data validates (:func:`chunk_records`); a candidate without a CRC is taken only when
    ``require_crc`` is false.
    """
    at = start
    while True:
        at = buf.find(b"\x06", at, limit)
        if at < 0:
            return None
        try:
            ch = parse_chunk(buf, at, limit)
            defs: list = []
            data, found = chunk_records(buf, ch, require_crc, None, defs)
            return ch, data, defs, found
        except (Bad, struct.error):
            at += 1


def metadata_crc(values: dict) -> str:
    """Return the ``crc32`` value for a metadata record's ``values`` (str -> str, the key itself left out)."""
    body = json.dumps({k: v for k, v in sorted(values.items()) if k != "crc32"}, sort_keys=True)
    return f"{zlib.crc32(body.encode()):08x}"


def checked_metadata(values: dict) -> dict:
    """Return ``values`` without its ``crc32`` key after checking it (raises :class:`Bad` on a mismatch).

    A record without the key (other writers, older logs) is returned as it is.
    """
    crc = values.get("crc32")
    if crc is None:
        return dict(values)
    if metadata_crc(values) != crc:
        raise Bad("metadata record damaged (crc32 mismatch)")
    return {k: v for k, v in values.items() if k != "crc32"}


# --- vectorised checks (numpy) ---------------------------------------------------------
def views(buf) -> tuple:
    """Return (u8, u16, u32, u64) read-only views of ``buf``: element k reads the bytes from offset k.

    Little-endian, unaligned (a stride of one byte); gathering from them (``u64[idx]``) copies,
    so that only these views hold the buffer.
    """
    import numpy as np  # lazy: start-up, numpy only for the chunks checked whole
    n = len(buf)

    def view(dtype, size):
        if n < size:
            return np.zeros(0, dtype)
        return np.ndarray((n - size + 1,), dtype=dtype, buffer=buf, offset=0, strides=(1,))
    return view(np.uint8, 1), view("<u2", 2), view("<u4", 4), view("<u8", 8)


def index_entries(fv: tuple, offsets, cids, limit: int) -> tuple:
    """Return (log_time, position, channel_id) arrays of the entries of MessageIndex records.

    ``fv``: :func:`views` of the file; ``offsets`` / ``cids``: each record's offset and the
    channel the chunk index gives it; every record must lie before ``limit`` with opcode
    0x07, that channel, and a length that frames its entries.  Raises :class:`Bad`.
    """
    import numpy as np  # lazy: start-up, numpy only for the chunks checked whole
    u8, u16, u32, u64 = fv
    offs = np.asarray(offsets, dtype=np.int64)
    cids = np.asarray(cids, dtype=np.int64)
    if not len(offs):
        empty = np.zeros(0, np.int64)
        return empty, empty, empty
    if offs.min() < 0 or offs.max() + 15 > limit:
        raise Bad("message index cut short")
    if (u8[offs] != OP_MESSAGE_INDEX).any() or (u16[offs + 9] != cids).any():
        raise Bad("not the channel's message index")
    n = u32[offs + 11].astype(np.int64)
    if (n % 16).any() or (u64[offs + 1] != (n + 6).astype(np.uint64)).any() \
            or (offs + 15 + n).max() > limit:
        raise Bad("message index length damaged")
    m = n // 16
    total = int(m.sum())
    first = np.cumsum(m) - m                            # the index of each record's first entry
    at = np.repeat(offs + 15 - 16 * first, m) + 16 * np.arange(total, dtype=np.int64)
    return (u64[at].astype(np.int64, copy=False), u64[at + 8].astype(np.int64, copy=False),
            np.repeat(cids, m))


def check_entries(dv: tuple, size: int, t, pos, cid, start: int, end: int):
    """Return the end offsets of the Message records the entries (``t``, ``pos``, ``cid``) point to.

    ``dv``: :func:`views` of the uncompressed chunk (``size`` bytes); each entry must point
    to a Message record of its channel and log time, framed within the chunk, its log time in
    [``start``, ``end``].  Raises :class:`Bad`.
    """
    import numpy as np  # lazy: start-up, numpy only for the chunks checked whole
    if not len(pos):
        return np.zeros(0, np.int64)
    u8, u16, _, u64 = dv
    if pos.min() < 0 or pos.max() + _MESSAGE.size > size:
        raise Bad("message index entry outside the chunk")
    length = u64[pos + 1]
    if (u8[pos] != OP_MESSAGE).any() or (u16[pos + 9] != cid).any() or (u64[pos + 15] != t).any() \
            or (length < _MESSAGE.size - 9).any() or (length > size).any():
        raise Bad("message index entry does not match the chunk")
    stop = pos + 9 + length.astype(np.int64)
    if stop.max() > size:
        raise Bad("message index entry does not match the chunk")
    if t.min() < start or t.max() > end:
        raise Bad("message time outside the chunk's range")
    return stop


def tile(data: bytes, dv: tuple, t, pos, cid, start: int, end: int, defs: list | None = None) -> tuple:
    """Check that the entries of every message index of a chunk frame the whole chunk.

    ``t``, ``pos``, ``cid``: the entries (:func:`index_entries`) of all the chunk's message
    indexes; each must match its record (:func:`check_entries`), no two the same record, and
    the records must follow one another from the chunk's first byte to its last, where a run
    between two messages holds Schema and Channel records only (walked record by record;
    ``defs`` gets them, mcap's records).  Equivalent to :func:`scan_records` plus the check
    that every message index lists exactly its channel's messages.  Returns (t, pos, cid,
    stop) in record order.  Raises :class:`Bad`.
    """
    import numpy as np  # lazy: start-up, numpy only for the chunks checked whole
    order = np.argsort(pos, kind="stable")
    t, pos, cid = t[order], pos[order], cid[order]
    size = len(data)
    stop = check_entries(dv, size, t, pos, cid, start, end)
    if len(pos) > 1 and (pos[1:] < stop[:-1]).any():
        raise Bad("message index entries overlap")
    begins = np.concatenate(([0], stop)) if len(pos) else np.zeros(1, np.int64)
    ends = np.concatenate((pos, [size]))
    for k in np.flatnonzero(begins != ends).tolist():
        _walk_definitions(data, int(begins[k]), int(ends[k]), defs)
    return t, pos, cid, stop


def _walk_definitions(data: bytes, pos: int, end: int, defs: list | None) -> None:
    """Check that bytes ``pos`` .. ``end`` of a chunk are Schema / Channel records, framed exactly."""
    if end < pos:
        raise Bad("record framing")
    while pos < end:
        if pos + 9 > end:
            raise Bad("record framing")
        op, length = _HEAD.unpack_from(data, pos)
        stop = pos + 9 + length
        if length > end or stop > end:
            raise Bad("record framing")
        if op == OP_MESSAGE:
            raise Bad("message index does not list the chunk's messages")
        if op not in (OP_SCHEMA, OP_CHANNEL):
            raise Bad(f"record 0x{op:02x} inside a chunk")
        if defs is not None:
            defs.append(read_definition(op, data[pos + 9:stop]))
        pos = stop
