#!/usr/bin/env python3
"""Run one Turtlebot2 experiment, or its rehearsal with ``--sim`` (the ``repatt-turtlebot2`` entry point).

Runs with the Python that has repatt_ros installed (``make setup``: .venv/bin/python).
"""
import sys

from repatt_ros.tools.turtlebot2 import main

if __name__ == "__main__":
    sys.exit(main())
