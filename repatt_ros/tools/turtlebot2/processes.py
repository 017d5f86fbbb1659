"""``repatt-turtlebot2``'s child processes: named, their output prefixed, stopped in stages.

:class:`PrefixedChildren` extends :class:`repatt_ros.tools.swarm.processes.Children`
(the same ``procs`` of (name, Popen, log file), :meth:`dead` and die-with-parent start):
every child's stdout and stderr go through one pipe that a thread reads line by line,
writing ``[name] line`` to this process's stdout and the plain line to ``<logdir>/<name>.log``
(and every prefixed line to ``<logdir>/output.log``).  Each child is the leader of its own
process group, so Ctrl-C at the terminal reaches only this process, which then stops the
children group by group: SIGINT, then SIGTERM after the grace period, then SIGKILL.
"""
from __future__ import annotations

import os
from pathlib import Path
import signal
import subprocess
import sys
import threading
import time

from repatt_ros.common.processes import die_with_parent
from repatt_ros.tools.swarm.processes import Children, STOP_TIMEOUT_S

#: s a process gets after SIGTERM (which followed an unanswered SIGINT) before SIGKILL
TERM_TIMEOUT_S = 3.0
#: environment of every child: unbuffered Python, line-buffered ROS logging, no colours
CHILD_ENV = {"PYTHONUNBUFFERED": "1", "RCUTILS_LOGGING_BUFFERED_STREAM": "1",
             "RCUTILS_COLORIZED_OUTPUT": "0"}


class PrefixedChildren(Children):
    """Child processes whose output lines are prefixed with their name (``[controller] ...``).

    ``logdir``: the folder of the per-process logs and ``output.log`` (created);
    ``out``: where the prefixed lines go (default this process's stdout).
    """

    def __init__(self, logdir, out=None):
        self.procs: list[tuple[str, subprocess.Popen, Path]] = []
        self.logdir = Path(logdir)
        self.logdir.mkdir(parents=True, exist_ok=True)
        self.out = out or sys.stdout
        self._lock = threading.Lock()
        self._combined = open(self.logdir / "output.log", "a", encoding="utf-8")
        self._threads: list[threading.Thread] = []
        self._seen: dict[str, dict[str, threading.Event]] = {}
        self.argv: dict[str, list[str]] = {}

    def say(self, name: str, line: str) -> None:
        """Write ``[name] line`` to the output and to output.log."""
        text = f"[{name}] {line}\n"
        with self._lock:
            self.out.write(text)
            self.out.flush()
            self._combined.write(text)
            self._combined.flush()

    def start(self, name: str, argv: list[str], watch: tuple[str, ...] = ()) -> None:
        """Start ``argv`` as ``name``.

        :meth:`seen` tells whether a line containing one of the ``watch`` strings came yet.
        """
        log = self.logdir / f"{name}.log"
        env = {**os.environ, **CHILD_ENV}
        proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, env=env, process_group=0,
                                preexec_fn=die_with_parent)
        self.procs.append((name, proc, log))
        self.argv[name] = list(argv)
        self._seen[name] = {w: threading.Event() for w in watch}
        thread = threading.Thread(target=self._pump, args=(name, proc, log), daemon=True)
        thread.start()
        self._threads.append(thread)

    def _pump(self, name: str, proc: subprocess.Popen, log: Path) -> None:
        with open(log, "w", encoding="utf-8") as f:
            for raw in proc.stdout:
                line = raw.decode("utf-8", errors="replace").rstrip("\r\n")
                f.write(line + "\n")
                f.flush()
                self.say(name, line)
                for text, event in self._seen[name].items():
                    if text in line:
                        event.set()

    def seen(self, name: str, text: str) -> bool:
        """Return True once ``name`` printed a line containing ``text`` (one of its ``watch``)."""
        return self._seen[name][text].is_set()

    def wait_seen(self, name: str, text: str, timeout: float, stop=lambda: False) -> bool:
        """Wait until :meth:`seen` (True), ``name`` exited, ``stop()`` or ``timeout`` s (False)."""
        proc = next(p for n, p, _ in self.procs if n == name)
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if self._seen[name][text].wait(0.1):
                return True
            if proc.poll() is not None or stop():
                return False
        return False

    def running(self) -> list[str]:
        return [name for name, proc, _ in self.procs if proc.poll() is None]

    def exit_codes(self) -> dict[str, int | None]:
        return {name: proc.poll() for name, proc, _ in self.procs}

    def pids(self) -> dict[str, int]:
        return {name: proc.pid for name, proc, _ in self.procs}

    def stop_some(self, names, timeout: float = STOP_TIMEOUT_S) -> None:
        """Stop the children ``names`` (their process groups).

        SIGINT, then SIGTERM after ``timeout`` s, then SIGKILL after :data:`TERM_TIMEOUT_S` s; wait for each.
        """
        chosen = [(n, p) for n, p, _ in self.procs if n in names]
        for sig, wait_s in ((signal.SIGINT, timeout), (signal.SIGTERM, TERM_TIMEOUT_S),
                            (signal.SIGKILL, None)):
            alive = [(n, p) for n, p in chosen if p.poll() is None]
            if not alive:
                break
            if sig != signal.SIGINT:
                self.say("turtlebot2", f"{', '.join(n for n, _ in alive)}: still running; "
                         f"sending {signal.Signals(sig).name}")
            for _, p in alive:
                _signal_group(p, sig)
            end = time.monotonic() + (wait_s if wait_s is not None else TERM_TIMEOUT_S)
            for _, p in alive:
                try:
                    p.wait(timeout=max(0.0, end - time.monotonic()))
                except subprocess.TimeoutExpired:
                    pass
        for _, p in chosen:     # what is left of a group (a grandchild): gone with its leader
            _signal_group(p, signal.SIGKILL)

    def stop(self, timeout: float = STOP_TIMEOUT_S) -> None:
        """Stop every child (all at once), then let the output threads finish."""
        self.stop_some([n for n, _, _ in self.procs], timeout)
        self.close()

    def close(self) -> None:
        for t in self._threads:
            t.join(timeout=5.0)
        with self._lock:
            self._combined.close()


def _signal_group(proc: subprocess.Popen, sig) -> None:
    """Send ``sig`` to the process group ``proc`` leads (no error if it is gone)."""
    try:
        os.killpg(proc.pid, sig)
    except (ProcessLookupError, PermissionError):
        pass
