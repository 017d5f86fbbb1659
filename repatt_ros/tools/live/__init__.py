"""``repatt-swarm --live``: the running swarm over the Foxglove WebSocket protocol."""
