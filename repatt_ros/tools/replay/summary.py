"""``repatt-replay summary``: topics, message counts, duration and delivered over time.

Like ``ros2 bag info``: topics, types, counts and the time range come from the MCAP
summary section without reading a message; only ``/world/delivered`` is read (its
chunks decompressed, its messages picked out by the message indexes), and every other
chunk is validated (CRC) so that a damaged one is named.  Without a summary section (a
writer killed or out of disk space) the log is read through up to its last complete record.
"""
from __future__ import annotations

from repatt_ros.ros.wire import protocol, topics
from repatt_ros.tools.mcap.reading import damage_warnings
from repatt_ros.tools.replay.log import open_reader


def summarize(path, rows: int = 8) -> dict:
    """Return topics, counts, duration and delivered over time of a log.

    Topics ``{name: {type, count}}``, ``messages``, ``duration_s``, ``delivered`` [[t_s, n], ...]
    (``rows`` evenly spaced times from the first to the last message, the latest count at
    each), ``truncated`` (no summary: read up to the last complete record), ``start_s``,
    ``end_s`` (s of log time) and ``damaged`` ([{start_s, end_s, offset, reason}]: chunks
    that failed validation, left out of the counts and the series; each also a
    :class:`repatt_ros.tools.mcap.reading.DamagedLog` warning) and ``repaired`` (damaged
    message indexes: nothing lost).
    """
    series: list[tuple[int, int]] = []
    with open_reader(path) as log:
        if log.indexed:
            for _, t, data in log.messages([topics.DELIVERED_TOPIC]):
                if len(data) >= 8:
                    series.append((t, protocol.delivered_from_cdr(data)))
            damaged = log.verify()
            counts = log.counts()
            t0, t1 = log.time_range() or (None, None)
        else:
            counts, t0, t1 = {}, None, None
            for topic, t, data in log.messages():
                counts[topic] = counts.get(topic, 0) + 1
                t0 = t if t0 is None else min(t0, t)
                t1 = t if t1 is None else max(t1, t)
                if topic == topics.DELIVERED_TOPIC and len(data) >= 8:
                    series.append((t, protocol.delivered_from_cdr(data)))
            damaged = [log.damaged[k] for k in sorted(log.damaged)]
        types = {}
        for ch in log.channels.values():
            schema = log.schemas.get(ch.schema_id)
            types[ch.topic] = schema.name if schema is not None else ""
            counts.setdefault(ch.topic, 0)
        damage_warnings(log, stacklevel=2)
        damaged = log.verify()
        repaired = [log.repaired[k].as_dict() for k in sorted(log.repaired)]
        truncated = not log.indexed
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
    }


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
