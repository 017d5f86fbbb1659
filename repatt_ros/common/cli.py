"""What every console script shares: one-line errors (exit 2), a quiet end on a closed stdout.

:class:`OneLineParser` is the argument parser of every command: bad input is one clear
line, exit status 2.  :func:`quiet_closed_stdout` wraps a command's ``main`` so that a
reader that goes away (``repatt-experiments list | head -1``) ends it quietly, as it ends
a Unix tool: no traceback, no error line, exit status 141 (128 + SIGPIPE, what a shell
reports for a tool killed by SIGPIPE).  A ``main`` that turns ``OSError`` into an error
line re-raises it first when :func:`stdout_closed` says it is the closed stdout::

    @quiet_closed_stdout
    def main(argv=None) -> int:
        ...
        except OSError as exc:
            if stdout_closed(exc):
                raise                  # the wrapper ends the command quietly
            print(f"{PROG}: error: {exc}", file=sys.stderr)
            return 2

A broken pipe of another stream (a child's stdin, a socket) is not the closed stdout: it
stays an error.  SIGPIPE itself stays ignored (Python's default), so a socket or a child's
pipe that closes never kills the process silently.
"""
from __future__ import annotations

import argparse
import functools
import os
import select
import sys

#: the exit status of a command whose stdout was closed under it (128 + SIGPIPE)
CLOSED_STDOUT_STATUS = 141


class OneLineParser(argparse.ArgumentParser):
    """``argparse.ArgumentParser`` whose errors print ``PROG: error: ...`` alone (no usage dump)."""

    def error(self, message):
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        sys.exit(2)


def _stdout_fd() -> int | None:
    """Return the file descriptor under ``sys.stdout``; None without one (a test's capture)."""
    try:
        return sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):
        return None


def stdout_closed(exc: BaseException | None = None) -> bool:
    """Return True when stdout's reader is gone (and ``exc``, if given, is a ``BrokenPipeError``).

    The pipe or socket under ``sys.stdout`` is polled: a write end whose reader closed
    reports an error (POLLERR) or a hang-up.  Without ``poll`` a ``BrokenPipeError`` counts
    as the closed stdout.
    """
    if exc is not None and not isinstance(exc, BrokenPipeError):
        return False
    fd = _stdout_fd()
    if fd is None:
        return False
    if not hasattr(select, "poll"):
        return exc is not None
    poller = select.poll()
    poller.register(fd, select.POLLOUT)
    return any(events & (select.POLLERR | select.POLLHUP) for _, events in poller.poll(0))


def _flush_stdout() -> None:
    if sys.stdout is not None:
        sys.stdout.flush()


def _drop_stdout() -> None:
    """Point stdout at /dev/null, so the interpreter's last flush of what is left passes quietly."""
    fd = _stdout_fd()
    if fd is not None:
        devnull = os.open(os.devnull, os.O_WRONLY)
        try:
            os.dup2(devnull, fd)
        finally:
            os.close(devnull)


def quiet_closed_stdout(main):
    """Wrap a console script's ``main``: a closed stdout ends it quietly, exit status 141.

    ``main``'s output is flushed before it returns (or exits, ``--help`` included), so a
    closed pipe is found here and not by the interpreter at exit ("Exception ignored ...").
    Any other ``BrokenPipeError`` propagates unchanged.
    """
    @functools.wraps(main)
    def run(*args, **kwargs):
        try:
            try:
                status = main(*args, **kwargs)
            except SystemExit:
                _flush_stdout()
                raise
            _flush_stdout()
            return status
        except BrokenPipeError as exc:
            if not stdout_closed(exc):
                raise
            _drop_stdout()
            return CLOSED_STDOUT_STATUS
    return run
