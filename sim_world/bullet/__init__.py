"""The pybullet world: Turtlebot2 / Kobuki bodies, wheels, bumpers, targets (:mod:`.world`).

pybullet prints ``pybullet build time: ...`` from C when it is imported (to stderr in the
wheel of requirements.txt, to stdout in some builds), into every command that loads the
world (``world_node --help`` included).  The package imports it here, before any of its
modules, through :func:`quiet_import`, which keeps a native library's banner off the
terminal; ``import pybullet`` in the modules then finds it loaded.
"""
from __future__ import annotations

import ctypes
import importlib
import os
import sys


def _flush_c_stdio() -> None:
    """Flush the C library's stdio buffers (a banner printed into a pipe waits there until exit)."""
    try:
        ctypes.CDLL(None).fflush(None)
    except (AttributeError, OSError, TypeError):    # no C library to reach (not POSIX)
        pass


def _flush_python_stdio() -> None:
    for stream in (sys.stdout, sys.stderr):
        if stream is not None:
            try:
                stream.flush()
            except (OSError, ValueError):
                pass


def quiet_import(name: str):
    """Import module ``name`` with file descriptors 1 and 2 on /dev/null; return the module.

    What the import itself prints, from Python or from C, to stdout or stderr, is dropped;
    both descriptors are restored afterwards, also when the import fails (its exception
    propagates and is shown as usual).  A module already imported is returned as it is.
    """
    if name in sys.modules:
        return sys.modules[name]
    _flush_python_stdio()
    _flush_c_stdio()
    saved = {fd: os.dup(fd) for fd in (1, 2)}
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        try:
            for fd in saved:
                os.dup2(devnull, fd)
        finally:
            os.close(devnull)
        try:
            return importlib.import_module(name)
        finally:
            _flush_python_stdio()
            _flush_c_stdio()
    finally:
        for fd, copy in saved.items():
            os.dup2(copy, fd)
            os.close(copy)


pybullet = quiet_import("pybullet")
