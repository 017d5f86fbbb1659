"""``repatt-swarm --live [PORT]``: the running swarm over the Foxglove WebSocket protocol.

A `foxglove-sdk <https://pypi.org/project/foxglove-sdk>`_ WebSocket server on
``127.0.0.1:PORT`` (:data:`LIVE_HOST`, default port :data:`LIVE_PORT`; 0: a free one)
in the swarm's own process.  Its channels are named after the ROS topics and carry the
ROS 2 messages themselves, as ``foxglove_bridge`` serves them: message encoding ``cdr``,
schema encoding ``ros2msg`` (the full definition, :func:`repatt_ros.tools.mcap.log.message_definition`):

* every visualization_msgs/MarkerArray topic the world node publishes (``/world/markers``:
  arena, nest, sources, targets, robots in the frame ``world``; ``/world/arena_markers``,
  the static ones, latched), the CDR bytes forwarded as received from a raw subscription
  with the publisher's own QoS (so a transient-local topic's one message is had too);
* ``/robot_<i>/state`` (std_msgs/String) of every robot: the state the world last took
  from that topic (the world node's command row);
* ``/world/delivered`` (std_msgs/Int32): the targets delivered so far.

Clients may offer either name of the protocol, ``foxglove.sdk.v1`` (foxglove-sdk 0.30's,
which its server alone accepts) or ``foxglove.websocket.v1`` (the first name, which older
clients offer): the SDK server listens on a private loopback port and
:class:`repatt_ros.tools.live.shim.HandshakeShim` on the public one accepts both and relays
every message unchanged (docs/live_view.md says why and which clients were tried).  It has the
``time`` capability: the server time is the simulated time (ns), and so is every
message's log time.

Cost: nothing per step but one callback per markers message (every ``markers_period``
s of sim time).  A wall-clock timer of this process's executor sends the latest
of each channel every :data:`LIVE_PERIOD_S` s (the marker bytes as received, the states
and the count serialised then), so the live view costs a few serialisations a fifth of a
second whatever the run's speed (bench/ros_swarm.py ``--live`` measures it).
"""
from __future__ import annotations

import sys

from repatt_ros.core.policy import STATE_NAMES
from repatt_ros.ros.wire import protocol, topics

#: the only address the server listens on (local viewers only)
LIVE_HOST = "127.0.0.1"
#: the default port of ``--live`` (Foxglove's default connection string ws://localhost:8765)
LIVE_PORT = 8765
#: s of wall time between two updates of the live channels (5 Hz)
LIVE_PERIOD_S = 0.2
#: ``pkg/msg/Name`` of the marker topics the view forwards
MARKER_TYPE = "visualization_msgs/msg/MarkerArray"


class LiveViewError(RuntimeError):
    """The server could not start (e.g. the port is taken); the message says why."""


def _ros_channel(foxglove, context, topic: str, datatype: str):
    """Return a foxglove Channel on ``topic`` for CDR bytes of ``datatype`` (``pkg/msg/Name``)."""
    from repatt_ros.tools.mcap.log import message_definition  # lazy: optional dependency (mcap)
    schema = foxglove.Schema(name=datatype, encoding="ros2msg",
                             data=message_definition(datatype).encode())
    return foxglove.Channel(topic, schema=schema, message_encoding="cdr", context=context)


def marker_publishers(world_node) -> list:
    """Return the world node's publishers of visualization_msgs/MarkerArray (any number)."""
    from visualization_msgs.msg import MarkerArray  # lazy: ROS message package, only in a ROS run
    return [p for p in world_node.publishers if p.msg_type is MarkerArray]


class LiveView:
    """A Foxglove WebSocket server on ``port`` showing the swarm of ``world_node``.

    ``world_node``: the :class:`repatt_ros.ros.world_node.WorldNode` of this process.
    :attr:`node` (its raw marker subscriptions and its wall-clock timer) must be spun by
    the swarm's executor; :attr:`port` is the port listened on; :meth:`close` stops it.
    """

    def __init__(self, world_node, port: int = LIVE_PORT, period: float = LIVE_PERIOD_S):
        import foxglove  # lazy: only with --live: optional foxglove-sdk and rclpy, asyncio (25 ms)
        import rclpy
        from foxglove.websocket import Capability

        from repatt_ros.tools.live.shim import HandshakeShim, ShimError
        self.world_node = world_node
        self.context = foxglove.Context()
        try:
            self.server = foxglove.start_server(name="repatt-swarm", host=LIVE_HOST, port=0,
                                                capabilities=[Capability.Time], context=self.context)
        except Exception as exc:  # noqa: BLE001 - the SDK raises its own error types
            raise LiveViewError(f"--live: cannot start the Foxglove server: {exc}") from None
        try:
            self.shim = HandshakeShim(LIVE_HOST, port, f"ws://{LIVE_HOST}:{int(self.server.port)}")
        except ShimError as exc:
            self.server.stop()
            raise LiveViewError(f"--live: cannot serve on {LIVE_HOST}:{port}: {exc}") from None
        self.port = int(self.shim.port)
        self.node = rclpy.create_node("repatt_live_view")      # wall clock: the timer paces the view
        self.latest: dict[str, bytes] = {}                     # marker topic -> latest CDR bytes
        self.markers = {}
        for pub in marker_publishers(world_node):
            topic = pub.topic_name
            self.markers[topic] = _ros_channel(foxglove, self.context, topic, MARKER_TYPE)
            self.node.create_subscription(pub.msg_type, topic,
                                          lambda raw, t=topic: self.latest.__setitem__(t, raw),
                                          pub.qos_profile, raw=True)
        n = world_node.world.n_robots
        self.states = [_ros_channel(foxglove, self.context, topics.robot_topic(i, topics.STATE),
                                    topics.TYPE_NAMES[topics.STATE]) for i in range(n)]
        self.delivered = _ros_channel(foxglove, self.context, topics.DELIVERED_TOPIC,
                                      topics.WORLD_TYPE_NAMES[topics.DELIVERED_TOPIC])
        self._state_msg = protocol.encode_state(STATE_NAMES[0])
        self.timer = self.node.create_timer(period, self.tick)

    @property
    def url(self) -> str:
        return f"ws://localhost:{self.port}"

    def tick(self) -> None:
        """Send the latest markers, every robot's state and the delivered count.

        Each is stamped with the simulated time (ns), which the server also broadcasts.
        """
        from rclpy.serialization import serialize_message  # lazy: rclpy, only in a ROS run
        wn = self.world_node
        t_ns = int(round(wn.world.time * 1e9))
        self.server.broadcast_time(t_ns)
        for topic, raw in list(self.latest.items()):
            self.markers[topic].log(raw, log_time=t_ns)
        msg = self._state_msg
        for i, channel in enumerate(self.states):
            msg.data = STATE_NAMES[int(wn.cmd.state[i])]
            channel.log(serialize_message(msg), log_time=t_ns)
        self.delivered.log(serialize_message(protocol.encode_delivered(wn.world.delivered)), log_time=t_ns)

    def close(self) -> None:
        """Stop the timer and the server (the node is destroyed with the swarm's nodes)."""
        self.timer.cancel()
        self.shim.close()
        self.server.stop()


def start_live_view(world_node, port: int) -> LiveView:
    """Start the live view of ``world_node`` on ``port`` (0: a free port); say where on stderr.

    Raises :class:`LiveViewError` naming the port when the server cannot listen there.
    """
    view = LiveView(world_node, port)
    sys.stderr.write(f"repatt-swarm: live view on {view.url} (Foxglove: Open connection -> "
                     "Foxglove WebSocket)\n")
    sys.stderr.flush()
    return view
