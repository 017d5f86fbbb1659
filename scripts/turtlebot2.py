#!/usr/bin/env python3
"""Run one Turtlebot2 experiment, or its rehearsal with ``--sim`` (the ``repatt-turtlebot2`` entry point).

From a source checkout: the checkout goes first on the path of this process and of every
process it starts, so the nodes run from the same tree.
"""
import os
from pathlib import Path
import sys

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH")) if p)

from repatt_ros.tools.turtlebot2 import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
