"""``python -m repatt_ros.tools.turtlebot2``: the same as ``repatt-turtlebot2``."""
import sys

from repatt_ros.tools.turtlebot2.cli import main

sys.exit(main())
