"""The world's ``cmd_vel`` watchdog: a robot whose controller went quiet is held (no rclpy).

Used by :class:`repatt_ros.ros.world_node.WorldNode`; times in control steps of ``dt`` s.
"""
from __future__ import annotations

import math


class CmdVelWatchdog:
    """Free-running: which robots' last ``cmd_vel`` is too old, counted in world steps.

    A ``cmd_vel`` heard at step k drives the steps k .. k + ``timeout_steps`` - 1
    (``timeout_steps`` = ceil(``timeout_s`` / ``dt``), ``timeout_s`` and ``dt`` in s; 0
    s: never expires).  :attr:`stops` and :attr:`resumes` list (robot, step, step of the
    last cmd_vel before it) of every stop and every first cmd_vel after one.
    """

    def __init__(self, n: int, timeout_s: float, dt: float):
        self.timeout_s = float(timeout_s)
        self.timeout_steps = math.ceil(self.timeout_s / dt - 1e-9) if self.timeout_s > 0 else 0
        self.last: list[int | None] = [None] * n     # step of each robot's last cmd_vel
        self.stopped: set[int] = set()
        self.stops: list[tuple[int, int, int]] = []
        self.resumes: list[tuple[int, int, int]] = []

    def heard(self, i: int, step: int) -> bool:
        """Note robot ``i``'s cmd_vel that arrived at world step ``step``; True if it was stopped."""
        previous, self.last[i] = self.last[i], step
        if i not in self.stopped:
            return False
        self.stopped.discard(i)
        self.resumes.append((i, step, previous))
        return True

    def expired(self, step: int) -> list[int]:
        """Return the robots to stop at world step ``step`` (they are then stopped).

        Those whose last cmd_vel is ``timeout_steps`` or more steps old and not stopped yet.
        """
        if not self.timeout_steps:
            return []
        out = [i for i, k in enumerate(self.last) if k is not None and i not in self.stopped
               and step - k >= self.timeout_steps]
        for i in out:
            self.stopped.add(i)
            self.stops.append((i, step, self.last[i]))
        return out
