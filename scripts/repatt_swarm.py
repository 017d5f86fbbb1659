#!/usr/bin/env python3
"""Start a Rep-Att swarm on ROS 2 + pybullet (the same as the ``repatt-swarm`` entry point)."""
import sys

from repatt_ros.tools.swarm.cli import main

if __name__ == "__main__":
    sys.exit(main())
