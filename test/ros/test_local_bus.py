"""The in-process bus of composed nodes: delivery order, and the topics still seen from outside."""
import pytest

from repatt_ros.ros.wire.local_bus import LocalBus


def test_publish_queues_and_pump_delivers_in_order_without_recursion():
    bus, seen = LocalBus(), []
    depth = [0]

    def echo(raw):                       # answers each "ping" with a "pong", from inside the pump
        depth[0] += 1
        assert depth[0] == 1             # never called from inside another callback
        seen.append(("a", raw))
        bus.publish("/b", raw + b"!")
        bus.pump()                       # a no-op while the bus delivers
        depth[0] -= 1

    bus.subscribe("/a", echo)
    bus.subscribe("/b", lambda raw: seen.append(("b", raw)))
    bus.subscribe("/b", lambda raw: seen.append(("b2", raw)))
    bus.publish("/a", b"1")
    bus.publish("/a", b"2")
    bus.publish("/nobody", b"x")         # no subscriber: dropped, as DDS would
    assert seen == []                    # publish only queues
    bus.pump()
    assert seen == [("a", b"1"), ("a", b"2"), ("b", b"1!"), ("b2", b"1!"), ("b", b"2!"), ("b2", b"2!")]
    assert bus.delivered == 6
    assert bus.has_subscriber("/a") and not bus.has_subscriber("/nobody")


def test_a_failing_callback_leaves_the_bus_usable():
    bus, seen = LocalBus(), []
    bus.subscribe("/a", lambda raw: (_ for _ in ()).throw(ValueError(raw)))
    bus.subscribe("/b", seen.append)
    bus.publish("/a", b"bad")
    with pytest.raises(ValueError):
        bus.pump()
    bus.publish("/b", b"ok")
    bus.pump()
    assert seen == [b"ok"]


class _Pub:
    def __init__(self):
        self.subscribers, self.asked = 0, 0

    def get_subscription_count(self):
        self.asked += 1
        return self.subscribers


def test_outside_listeners_are_looked_up_now_and_then_not_per_message():
    from repatt_ros.ros.wire.local_bus import OutsideListeners
    pubs = {"a": _Pub(), "b": _Pub()}
    pubs["b"].subscribers = 1
    cached = OutsideListeners(pubs, refresh_s=3600.0)
    assert cached.listened() == {"b"}
    pubs["a"].subscribers = 2
    for _ in range(100):
        assert cached.listened() == {"b"}            # not asked again within refresh_s
    assert pubs["a"].asked == 1
    fresh = OutsideListeners(pubs, refresh_s=0.0)
    assert fresh.listened() == {"a", "b"}
    pubs["b"].subscribers = 0
    assert fresh.listened() == {"a"}
