"""``repatt-swarm``'s run loop: spin until the goal, the time cap, a failure or a signal.

The loop spins the executor (the world, composed controllers, the recorder), stops at
the T90 goal or the time cap (simulated s), checks the controller processes and the
progress bar every :data:`CHECK_PERIOD_S` of wall time, and afterwards lets the last
messages reach the recorder (:func:`flush`).
"""
from __future__ import annotations

import json
import os
from pathlib import Path
import sys
import time

from tqdm import tqdm

from repatt_ros.tools.swarm.processes import StopFlag
from repatt_ros.tools.swarm.summary import TIME_DIGITS

#: s of wall time one executor spin waits for work in the run loop
SPIN_TIMEOUT_S = 0.05
#: s of wall time between checks of the controller processes and progress-bar refreshes
CHECK_PERIOD_S = 0.5
#: s of simulated time within which the time cap counts as reached (float steps)
TIME_CAP_SLACK_S = 1e-9
#: s of wall time the executor keeps spinning after the last step when recording
FLUSH_S = 0.3
#: s of wall time one executor spin waits for work while flushing
FLUSH_SPIN_TIMEOUT_S = 0.02
#: s, the smallest wall time a real-time factor is divided by
MIN_WALL_S = 1e-9


class ControllerDied(RuntimeError):
    """A controller process exited during the run; the message names it."""


class Interrupted(KeyboardInterrupt):
    """SIGINT / SIGTERM during the run (:class:`StopFlag`).

    ``t_start``: ``perf_counter`` at the world's first step, 0.0 if it never started.
    """

    def __init__(self, t_start: float):
        super().__init__()
        self.t_start = t_start


class Progress:
    """The progress bar on stderr (delivered / goal, sim time, real-time factor).

    Or nothing when ``enabled`` is false.  With ``status_file`` every :meth:`update` also
    replaces that file with one JSON object (:meth:`status`; a sweep's progress bar reads it
    while the run runs: :mod:`repatt_ros.tools.experiments.runner`).
    """

    def __init__(self, enabled: bool, goal: int | None, starting: str, status_file=None,
                 time_cap: float | None = None):
        self.bar = None
        self.goal, self.time_cap = goal, time_cap
        self.status_file = None if status_file is None else Path(status_file)
        if enabled:
            self.bar = tqdm(total=goal or 0, desc="delivered", unit="target", file=sys.stderr)
            self.bar.set_postfix_str(starting)

    def status(self, delivered: int, sim_time: float, run_wall: float | None) -> dict:
        """Return ``{started, sim_time, delivered, goal, time_cap, wall_s}`` (s: simulated, wall)."""
        return {"started": run_wall is not None, "sim_time": round(float(sim_time), 6),
                "delivered": int(delivered), "goal": self.goal, "time_cap": self.time_cap,
                "wall_s": None if run_wall is None else round(run_wall, 3)}

    def update(self, delivered: int, sim_time: float, run_wall: float | None) -> None:
        """``sim_time`` s simulated in ``run_wall`` s of wall time (None: not started)."""
        if self.status_file is not None:     # whole or not at all: a temporary file, renamed
            tmp = self.status_file.with_name(self.status_file.name + ".tmp")
            tmp.write_text(json.dumps(self.status(delivered, sim_time, run_wall)))
            os.replace(tmp, self.status_file)
        if self.bar is None:
            return
        self.bar.n = delivered
        if run_wall is not None:
            self._postfix(sim_time, run_wall)
        self.bar.refresh()

    def _postfix(self, sim_time: float, run_wall: float) -> None:
        self.bar.set_postfix_str(f"sim {sim_time:.1f} s, "
                                 f"{sim_time / max(run_wall, MIN_WALL_S):.2f}x real time", refresh=False)

    def write(self, line: str) -> None:
        """Print ``line`` on stderr (above the progress bar when there is one)."""
        if self.bar is not None:
            self.bar.write(line, file=sys.stderr)
        else:
            sys.stderr.write(line + "\n")

    def close(self, delivered: int | None = None, sim_time: float | None = None,
              run_wall: float | None = None) -> None:
        """Close the bar at ``delivered``; with ``sim_time`` and ``run_wall`` (> 0) its postfix says them."""
        if self.bar is None:
            return
        if delivered is not None:
            self.bar.n = delivered
        if sim_time is not None and run_wall:
            self._postfix(sim_time, run_wall)
        self.bar.close()


def run_loop(executor, world_node, children, goal: int | None, time_cap: float,
             progress: Progress) -> tuple[float | None, float]:
    """Spin until ``goal`` targets are delivered, ``time_cap`` s are simulated or the world failed.

    Returns (T90 in simulated s or None, ``perf_counter`` at the world's first step or 0.0).

    Raises :class:`Interrupted` (a KeyboardInterrupt) on SIGINT / SIGTERM (:class:`StopFlag`) and
    :class:`ControllerDied` (after closing the progress bar) when a controller process exits
    (with ``children.respawn``: started again instead, one line on stderr).
    """
    w = world_node.world
    t90 = None
    last = t_start = 0.0
    while True:
        executor.spin_once(timeout_sec=SPIN_TIMEOUT_S)
        if StopFlag.signal is not None:
            raise Interrupted(t_start)
        now = time.perf_counter()
        if world_node.started and not t_start:
            t_start = now
        if goal is not None and t90 is None and w.delivered >= goal:
            t90 = round(w.time, TIME_DIGITS)
        if t90 is not None or w.time >= time_cap - TIME_CAP_SLACK_S or world_node.failed:
            return t90, t_start
        if now - last > CHECK_PERIOD_S:
            last = now
            if children.respawn:
                for line in children.respawn_dead(w.time):
                    progress.write(f"repatt-swarm: {line}")
            died = None if children.respawn else children.death_report(w.time)
            if died:
                progress.close()
                raise ControllerDied(died)
            progress.update(w.delivered, w.time, (now - t_start) if t_start else None)


def flush(executor, world_node, recording: bool) -> None:
    """Stop stepping the world and, when ``recording``.

    Spin :data:`FLUSH_S` more so the last messages reach the recorder.
    """
    world_node.done = True
    flush_end = time.perf_counter() + (FLUSH_S if recording else 0.0)
    while time.perf_counter() < flush_end:
        executor.spin_once(timeout_sec=FLUSH_SPIN_TIMEOUT_S)
