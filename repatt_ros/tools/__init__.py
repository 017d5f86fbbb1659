"""Command-line tools on top of the core and the ROS layer.

``repatt-swarm``, ``repatt-replay``, the MCAP log, ``repatt-mic``, ``repatt-fit-sound``, the CLI parser.
"""
