"""``repatt-replay summary``: topics, message counts, duration and delivered over time.

Like ``ros2 bag info``: topics, types, counts (its statistics) and the time range come
from the MCAP summary section, trusted when its CRC and offsets check out
(:mod:`repatt_ros.tools.mcap.reading`); of ``/world/delivered`` only the messages of the
``rows`` times sampled are read, found through the channel's message indexes, so only
their chunks are decompressed (and validated).  When that meets damage, or with
``verify``, every chunk is checked whole (:meth:`repatt_ros.tools.mcap.reading.McapLog.verify`)
and the counts are those of the readable chunks.  Without a summary section (a writer
killed or out of disk space) the log is read through up to its last complete record.
"""
from __future__ import annotations

from repatt_ros.ros.wire import cdr, topics
from repatt_ros.tools.mcap.reading import damage_warnings
from repatt_ros.tools.replay.log import open_reader


def summarize(path, rows: int = 8, verify: bool = False) -> dict:
    """Return topics, counts, duration and delivered over time of a log.

    Topics ``{name: {type, count}}``, ``messages``, ``duration_s``, ``delivered`` [[t_s, n], ...]
    (``rows`` evenly spaced times from the first to the last message, the latest count at
    each), ``truncated`` (no summary: read up to the last complete record), ``start_s``,
    ``end_s`` (s of log time) and ``damaged`` ([{start_s, end_s, offset, reason}]: chunks
    that failed validation, left out of the counts and the series; each also a
    :class:`repatt_ros.tools.mcap.reading.DamagedLog` warning), ``repaired`` (damaged
    message indexes: nothing lost), ``verified`` (every chunk was checked whole: ``verify``,
    damage met, or a log read as a stream; False: the summary section was trusted) and
    ``chunks_read`` (chunks decompressed).
    """
    series: list[tuple[int, int]] = []
    with open_reader(path) as log:
        log.whole_reads = verify
        if log.indexed:
            t0, t1 = log.time_range() or (None, None)
            trusted = None if verify else _trusted(log, t0, t1, rows)
            if trusted is not None:
                series, counts = trusted
            else:
                for _, t, data in log.messages([topics.DELIVERED_TOPIC]):
                    if _count(data) is not None:
                        series.append((t, _count(data)))
                counts = log.counts()
        else:
            counts, t0, t1 = {}, None, None
            for topic, t, data in log.messages():
                counts[topic] = counts.get(topic, 0) + 1
                t0 = t if t0 is None else min(t0, t)
                t1 = t if t1 is None else max(t1, t)
                if topic == topics.DELIVERED_TOPIC and _count(data) is not None:
                    series.append((t, _count(data)))
        types = {}
        for ch in log.channels.values():
            schema = log.schemas.get(ch.schema_id)
            types[ch.topic] = schema.name if schema is not None else ""
            counts.setdefault(ch.topic, 0)
        damage_warnings(log, stacklevel=2, verify=verify)
        damaged = [log.damaged[k] for k in sorted(log.damaged)]
        repaired = [log.repaired[k].as_dict() for k in sorted(log.repaired)]
        truncated = not log.indexed
        verified = log.verified or truncated
        chunks_read = log.chunks_read
    return {
        "topics": {name: {"type": types.get(name, ""), "count": counts[name]}
                   for name in sorted(counts)},
        "messages": sum(counts.values()),
        "duration_s": round((t1 - t0) * 1e-9, 9) if t0 is not None else 0.0,
        "start_s": round(t0 * 1e-9, 9) if t0 is not None else None,
        "end_s": round(t1 * 1e-9, 9) if t1 is not None else None,
        "delivered": _sampled(series, t0, t1, rows),
        "truncated": truncated,
        "damaged": [d.as_dict() for d in damaged],
        "repaired": repaired,
        "verified": verified,
        "chunks_read": chunks_read,
    }


def _trusted(log, t0, t1, rows: int):
    """Return (delivered series, counts) from the trusted summary section, or None (read it all then).

    The counts are the statistics'; the series holds, for each of the ``rows`` times
    :func:`_sampled` samples, the latest ``/world/delivered`` message by then (found through
    the channel's message indexes: :meth:`repatt_ros.tools.mcap.reading.McapLog.sample_chunks`),
    with the other messages of the chunks read, which :func:`_sampled` then picks the same
    values from as from the whole series.  None when an index does not check out, a chunk
    read is damaged or a message read holds no count.
    """
    counts = log.stated_counts()
    if counts is None:
        return None
    ids = [cid for cid, ch in log.channels.items() if ch.topic == topics.DELIVERED_TOPIC]
    if t0 is None or not ids:
        return [], counts
    if len(ids) > 1:
        return None
    n = max(1, int(rows))
    times = [t0 + (t1 - t0) * k / (n - 1) for k in range(n)] if n > 1 else [t1]
    chunks = log.sample_chunks(ids[0], [tk + 0.5 for tk in times])
    if chunks is None:
        return None
    got = []
    for ci in chunks:
        msgs = log.chunk_messages(ci, ids)
        if msgs is None or log.repaired or any(_count(data) is None for _, _, _, data in msgs):
            return None
        got += [(t, ci.chunk_start_offset, pos, data) for t, pos, _, data in msgs]
    got.sort(key=lambda m: m[:3])
    return [(t, _count(data)) for t, _, _, data in got], counts


def _count(data: bytes) -> int | None:
    """Return the count of a ``/world/delivered`` message (std_msgs/Int32 CDR bytes); None: not one."""
    if len(data) < 8:
        return None
    try:
        return cdr.read_int32(data)
    except cdr.CdrError:
        return None


def _sampled(series: list[tuple[int, int]], t0, t1, rows: int) -> list:
    """Return [[t_s, n], ...] at ``rows`` evenly spaced times in [t0, t1] ns.

    The latest value of ``series`` ((t_ns, n), any order) at each (times before the first
    value are left out).
    """
    delivered = []
    if series and t0 is not None:
        series = sorted(series, key=lambda s: s[0])
        n = max(1, int(rows))
        times = [t0 + (t1 - t0) * k / (n - 1) for k in range(n)] if n > 1 else [t1]
        j, value = 0, None
        for tk in times:
            while j < len(series) and series[j][0] <= tk + 0.5:
                value = series[j][1]
                j += 1
            if value is not None:
                delivered.append([round(tk * 1e-9, 9), value])
    return delivered
