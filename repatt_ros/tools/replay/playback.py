"""``repatt-replay play``: republish a log onto ROS topics, paced by its log time, with ``/clock``.

The messages go out as the recorded CDR bytes through publishers of the recorded types
(:func:`message_class`), in log-time order; ``/clock`` is played from the log or made
from the log time (:func:`repatt_ros.ros.wire.protocol.encode_clock`).
"""
from __future__ import annotations

import math
import os
import re
import time
from typing import Callable, Iterable, Iterator

from repatt_ros.common.messages import message_class as by_name
from repatt_ros.ros.wire.protocol import encode_clock, stamp_ns
from repatt_ros.ros.wire.topics import CLOCK_TOPIC, message_types
from repatt_ros.tools.replay.log import channels, messages, open_log, ReplayError


def message_class(datatype: str):
    """Return the rclpy message class of ``pkg/msg/Name`` (or ``pkg/Name``), imported with importlib."""
    try:
        return by_name(datatype)
    except ValueError:
        raise ReplayError(f"schema {datatype!r}: expected pkg/msg/Name") from None
    except (ImportError, AttributeError):
        pkg, name = datatype.split("/")[0], datatype.split("/")[-1]
        raise ReplayError(f"message type {datatype} is not installed (no {pkg}.msg.{name})") from None


def qos_profile(qos_yaml: str = "", depth: int = 1000):
    """Reliable keep-last ``depth`` QoS, transient-local when the recording offered it."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy  # lazy: rclpy
    durability = DurabilityPolicy.VOLATILE
    m = re.search(r"durability:\s*(\d+)", qos_yaml or "")
    if m and int(m.group(1)) == 1:
        durability = DurabilityPolicy.TRANSIENT_LOCAL
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=max(1, int(depth)),
                      reliability=ReliabilityPolicy.RELIABLE, durability=durability)


def paced(items: Iterable[tuple[str, int, bytes]], rate: float,
          now: Callable[[], float] = time.monotonic,
          sleep: Callable[[float], None] = time.sleep) -> Iterator[tuple[str, int, bytes]]:
    """Release ``items`` (topic, log_time_ns, data) at wall time start + (t - t_first) / rate.

    ``rate`` 0: as fast as possible.
    """
    if rate < 0 or math.isnan(rate) or math.isinf(rate):
        raise ReplayError(f"--rate: {rate!r} is not allowed; expected a number >= 0 (0: as fast "
                          "as possible)")
    start = first = None
    for item in items:
        t = item[1]
        if rate > 0:
            if first is None:
                start, first = now(), t
            delay = start + (t - first) * 1e-9 / rate - now()
            if delay > 0:
                sleep(delay)
        yield item


def play(path, rate: float = 1.0, topics: Iterable[str] | None = None, clock: bool = True,
         wait_for_subscribers: float = 1.0, depth: int = 1000, domain_id: int | None = None,
         ack_timeout: float = 30.0, verify: bool = False) -> dict:
    """Republish the log onto ROS topics (raw CDR through publishers of the recorded types).

    ``topics``: only these (default all); ``/clock`` is republished from the log when
    played, else (``clock``) generated from the log time, one message per new log
    time.  Before the first message it waits up to ``wait_for_subscribers`` s for every
    publisher (the generated ``/clock``'s too) to have a subscriber, and at the end up to
    ``ack_timeout`` s for the reliable deliveries (both return as soon as the condition
    holds).  DDS stays on loopback unless ``ROS_AUTOMATIC_DISCOVERY_RANGE`` is set.
    ``verify``: every chunk of the log checked whole at the end (its damage named).
    Returns ``{"messages", "clock", "topics", "duration_s"}``.
    """
    path = open_log(path)
    info = channels(path)
    if topics:
        topics = list(dict.fromkeys(topics))
        unknown = [t for t in topics if t not in info]
        if unknown:
            raise ReplayError(f"{path}: no topic {', '.join(unknown)} in the log")
    else:
        topics = sorted(info)
    types = {t: message_class(info[t].datatype) for t in topics}
    if rate < 0 or math.isnan(rate) or math.isinf(rate):
        raise ReplayError(f"--rate: {rate!r} is not allowed; expected a number >= 0 (0: as fast "
                          "as possible)")
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if domain_id is not None:
        os.environ["ROS_DOMAIN_ID"] = str(int(domain_id))
    import rclpy  # lazy: rclpy (play only), after the ROS_* variables are set

    context = rclpy.Context()
    rclpy.init(context=context)
    node = None
    sent = clocks = 0
    t_wall = time.monotonic()
    try:
        node = rclpy.create_node("repatt_replay", context=context)
        pubs = {t: node.create_publisher(types[t], t, qos_profile(info[t].qos_yaml, depth))
                for t in topics}
        clock_pub = None
        if clock and CLOCK_TOPIC not in pubs:
            clock_pub = node.create_publisher(message_types()[CLOCK_TOPIC], CLOCK_TOPIC,
                                              qos_profile("", depth))
        every = list(pubs.values()) + ([clock_pub] if clock_pub is not None else [])
        deadline = time.monotonic() + max(0.0, wait_for_subscribers)
        while time.monotonic() < deadline and any(p.get_subscription_count() < 1 for p in every):
            time.sleep(0.02)
        last_t = None
        for topic, t, data in paced(messages(path, topics=topics, decode=False, verify=verify), rate):
            if clock_pub is not None and t != last_t:
                clock_pub.publish(encode_clock(stamp_ns(t)))
                clocks += 1
            last_t = t
            pubs[topic].publish(bytes(data))
            sent += 1
        from rclpy.duration import Duration  # lazy: rclpy (play only)
        for p in every:
            if p.get_subscription_count() > 0:
                p.wait_for_all_acked(Duration(seconds=ack_timeout))
    finally:
        if node is not None:
            node.destroy_node()
        context.try_shutdown()
    return {"messages": sent, "clock": clocks, "topics": len(topics),
            "duration_s": time.monotonic() - t_wall}
