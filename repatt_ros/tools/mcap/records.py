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
  metadata record (a record without one is taken as it is).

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
COMPRESSIONS = ("", "zstd", "lz4")

_HEAD = struct.Struct("<BQ")                # opcode, record length
_MESSAGE = struct.Struct("<BQHIQQ")         # opcode, length, channel_id, sequence, log_time, publish_time
_CHUNK = struct.Struct("<BQQQQI")           # opcode, length, start, end, uncompressed_size, crc
_U32, _U64 = struct.Struct("<I"), struct.Struct("<Q")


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
