"""A line on stderr, before numba compiles kernels that are not in the cache yet.

The first run after an install or an update (any edit of a kernel's sources: see
:func:`repatt_ros.core.jit.kernel_sources`) compiles the engine's kernels, 20 s on a quiet
machine here and over a minute on a loaded one; without a word that looks like a hang.
:func:`announce` says so at once, on stderr (never on stdout, so ``--json`` stays one
object), once per process and kind of kernels, and only when none of them is cached.

Kept out of :mod:`repatt_ros.core.jit` on purpose: the jit module is one of the kernels'
sources, so an edit there would itself recompile every kernel.  This module imports names
from it, none that compiles, so it is no kernel source itself (:func:`jit.kernel_sources`).

:func:`announce_call` says the same for any one compiled function about to be called
(the controller of a ROS node or of ``repatt-replay check``, the composed controllers, the
pybullet world's microphones, the sound fit): it asks numba whether that call will compile,
in memory or from the kernel cache's index for exactly those argument types.
"""
from __future__ import annotations

from pathlib import Path
import sys

from repatt_ros.core.jit import cache_dir, HAVE_NUMBA  # names only: no compiling name, so not a kernel source

#: kinds of kernels already announced in this process
_SAID: set[str] = set()
#: set by :func:`quiet`: a caller that says what it compiles itself (``sim_world.warm_kernels``)
_QUIET = False


def quiet() -> None:
    """Write no compile line in this process from now on (the caller says it in its own words)."""
    global _QUIET
    _QUIET = True


def cached(prefix: str, folder: Path | str | None = None) -> bool:
    """Tell whether ``folder`` (default: the kernel cache) holds a compiled index of ``prefix``.

    numba writes the cache of a source file ``pkg/mod.py`` under a subfolder named
    ``pkg_<hash>`` of :func:`repatt_ros.core.jit.cache_dir`, one ``*.nbi`` index per kernel;
    ``prefix`` is that folder's name before the hash (``engine``, ``core``, ``sound_fit``).
    """
    folder = Path(folder) if folder is not None else cache_dir()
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
    if _QUIET or (not HAVE_NUMBA and folder is None) or what in _SAID or cached(prefix, folder):
        return False
    _SAID.add(what)
    return _say(f"compiling {what}, once per install or update: about {about} "
                f"(cache: {folder or cache_dir()})", stream)


def announce_uncached(what: str, about: str, stream=None) -> bool:
    """Write "compiling WHAT (a plugin's: in each process, not cached): about ABOUT", once per ``what``.

    A plugin variant's kernels are compiled apart from the cache
    (:func:`repatt_ros.core.policy.step_function`), so every process that runs one pays it.
    Only with numba.  Return whether the line was written.
    """
    if _QUIET or not HAVE_NUMBA or what in _SAID:
        return False
    _SAID.add(what)
    return _say(_uncached_line(what, about), stream)


def _uncached_line(what: str, about: str) -> str:
    return f"compiling {what} (a plugin's: in each process, not cached): about {about}"


def _say(line: str, stream) -> bool:
    """Write ``line`` to ``stream`` (default stderr) at once; return True."""
    out = stream or sys.stderr
    out.write(line + "\n")
    out.flush()
    return True


def will_compile(fn, args) -> bool:
    """Tell whether calling numba dispatcher ``fn`` with ``args`` will compile.

    False when ``fn`` is not compiled code (no numba) or already holds, in this process or
    in its on-disk cache index, a version for the types of ``args`` on this CPU.  Reads the
    index as numba's own cache lookup does (its key: argument types, an argument left to its
    default typed ``Omitted(default)``, the code generator's CPU and the function's
    bytecode); where that cannot be read, it says whether ``fn`` holds no compiled version
    at all.
    """
    if not HAVE_NUMBA or not hasattr(fn, "overloads"):
        return False
    try:
        import inspect  # lazy: only when numba compiles
        # numba is loaded (fn is its dispatcher); no import statement of numba here, as one
        # would make this module a kernel source (jit.kernel_sources) and key the cache on it
        OmittedArg = sys.modules["numba.core.dispatcher"].OmittedArg
        params = list(inspect.signature(fn.py_func).parameters.values())[len(args):]
        # an argument left to its default is typed as numba's dispatcher types it: Omitted(default)
        args = tuple(args) + tuple(OmittedArg(q.default) for q in params if q.default is not q.empty)
        sig = tuple(fn.typeof_pyval(a) for a in args)
        if sig in fn.overloads:
            return False
        cache = fn._cache
        index_file = getattr(cache, "_cache_file", None)
        if index_file is None:         # not cached on disk (cache=False): compiled in each process
            return True
        key = cache._index_key(sig, fn.targetctx.codegen())
        return key not in index_file._load_index()
    except Exception:  # noqa: BLE001 - numba's internals moved: the coarse answer
        return not fn.overloads


def announce_call(fn, args, what: str, about: str, stream=None) -> bool:
    """Write "compiling WHAT, once per install or update: about ABOUT" when ``fn(*args)`` will compile.

    Asked once per ``what`` per process (later calls return False at once, so a caller may
    ask on every call); the line goes to stderr; see :func:`will_compile`.  A function
    compiled apart from the cache (a plugin variant's) is said to be so, as
    :func:`announce_uncached` does.  Return whether the line was written.
    """
    if _QUIET or what in _SAID:        # asked once per process: later calls cost a set lookup
        return False
    _SAID.add(what)
    if not will_compile(fn, args):
        return False
    if getattr(getattr(fn, "_cache", None), "_cache_file", None) is None:
        return _say(_uncached_line(what, about), stream)
    return _say(f"compiling {what}, once per install or update: about {about} (cache: {cache_dir()})", stream)
