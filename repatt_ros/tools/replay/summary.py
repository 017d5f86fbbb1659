"""``repatt-replay summary``: topics, message counts, duration and delivered over time."""
from __future__ import annotations

from repatt_ros.ros import protocol as itf
from repatt_ros.tools.replay.log import channels, messages, open_log, summary_section


def summarize(path, rows: int = 8) -> dict:
    """Topics ``{name: {type, count}}``, ``messages``, ``duration_s``, ``delivered`` [[t_s, n], ...]
    (``rows`` evenly spaced times from the first to the last message, the latest count at
    each), ``truncated`` (no summary: read up to the last complete record), ``start_s``, ``end_s``."""
    path = open_log(path)
    info = channels(path)
    counts = dict.fromkeys(info, 0)
    series: list[tuple[int, int]] = []
    t0 = t1 = None
    for topic, t, data in messages(path, decode=False):
        counts[topic] = counts.get(topic, 0) + 1
        t0 = t if t0 is None else min(t0, t)
        t1 = t if t1 is None else max(t1, t)
        if topic == itf.DELIVERED_TOPIC and len(data) >= 8:
            series.append((t, itf.delivered_from_cdr(data)))
    return {
        "topics": {name: {"type": info[name].datatype if name in info else "", "count": counts[name]}
                   for name in sorted(counts)},
        "messages": sum(counts.values()),
        "duration_s": round((t1 - t0) * 1e-9, 9) if t0 is not None else 0.0,
        "start_s": round(t0 * 1e-9, 9) if t0 is not None else None,
        "end_s": round(t1 * 1e-9, 9) if t1 is not None else None,
        "delivered": _sampled(series, t0, t1, rows),
        "truncated": summary_section(path) is None,
    }


def _sampled(series: list[tuple[int, int]], t0, t1, rows: int) -> list:
    """[[t_s, n], ...] at ``rows`` evenly spaced times in [t0, t1] ns: the latest value of
    ``series`` ((t_ns, n), any order) at each (times before the first value are left out)."""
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
