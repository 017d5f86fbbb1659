"""``python -m repatt_ros.tools.swarm``: the same as ``repatt-swarm``."""
import sys

from repatt_ros.tools.swarm.cli import main

sys.exit(main())
