"""A line on stderr, before numba compiles kernels that are not in the cache yet.

The first run after an install or an update (any edit of a kernel's sources: see
:func:`repatt_ros.core.jit.kernel_sources`) compiles the engine's kernels, 20 s on a quiet
machine here and over a minute on a loaded one; without a word that looks like a hang.
:func:`announce` says so at once, on stderr (never on stdout, so ``--json`` stays one
object), once per process and kind of kernels, and only when none of them is cached.

Kept out of :mod:`repatt_ros.core.jit` on purpose: the jit module is one of the kernels'
sources, so an edit there would itself recompile every kernel.
"""
from __future__ import annotations

from pathlib import Path
import sys

from repatt_ros.core import jit

#: kinds of kernels already announced in this process
_SAID: set[str] = set()


def cached(prefix: str, folder: Path | str | None = None) -> bool:
    """Tell whether ``folder`` (default: the kernel cache) holds a compiled index of ``prefix``.

    numba writes the cache of a source file ``pkg/mod.py`` under a subfolder named
    ``pkg_<hash>`` of :func:`repatt_ros.core.jit.cache_dir`, one ``*.nbi`` index per kernel;
    ``prefix`` is that folder's name before the hash (``engine``, ``core``, ``sound_fit``).
    """
    folder = Path(folder) if folder is not None else jit.cache_dir()
    try:
        return any(p.suffix == ".nbi" for d in folder.glob(prefix + "_*") if d.is_dir()
                   for p in d.iterdir())
    except OSError:
        return False


def announce(prefix: str, what: str, about: str, folder: Path | str | None = None,
             stream=None) -> bool:
    """Write "compiling WHAT, once per install or update: about ABOUT" when it will compile.

    Only with numba, only when no kernel of ``prefix`` is cached (:func:`cached`), once per
    ``what`` per process.  Return whether the line was written.
    """
    if (not jit.HAVE_NUMBA and folder is None) or what in _SAID or cached(prefix, folder):
        return False
    _SAID.add(what)
    out = stream or sys.stderr
    out.write(f"compiling {what}, once per install or update: about {about} "
              f"(cache: {folder or jit.cache_dir()})\n")
    out.flush()
    return True


def announce_uncached(what: str, about: str, stream=None) -> bool:
    """Write "compiling WHAT (a plugin's: in each process, not cached): about ABOUT", once per ``what``.

    A plugin variant's kernels are compiled apart from the cache
    (:func:`repatt_ros.core.policy.step_function`), so every process that runs one pays it.
    Only with numba.  Return whether the line was written.
    """
    if not jit.HAVE_NUMBA or what in _SAID:
        return False
    _SAID.add(what)
    out = stream or sys.stderr
    out.write(f"compiling {what} (a plugin's: in each process, not cached): about {about}\n")
    out.flush()
    return True
