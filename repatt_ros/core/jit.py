"""``njit``: numba's nopython JIT when numba is importable, else the plain function.

The controller core is written in the subset of Python and numpy that numba
compiles, so the fast engine runs it compiled while a robot without numba (or
``REPATT_NO_JIT=1``) runs the very same source as ordinary Python.
"""
from __future__ import annotations

import hashlib
import os
from pathlib import Path


def _source_digest() -> str:
    """Hash of every Python source of repatt_ros and sim_world.

    numba's on-disk cache notices changes to a function's own file only, not to the
    functions it inlines from other files; keying the cache folder on all sources
    makes any edit recompile everything, so a stale kernel is never run.
    """
    h = hashlib.sha256()
    root = Path(__file__).resolve().parents[2]
    for pkg in ("repatt_ros", "sim_world"):
        for path in sorted((root / pkg).rglob("*.py")):
            h.update(path.relative_to(root).as_posix().encode())
            h.update(path.read_bytes())
    return h.hexdigest()[:16]


def cache_dir() -> Path:
    """Folder of the compiled kernels: $REPATT_NUMBA_CACHE, else ~/.cache/repatt_ros/numba."""
    base = os.environ.get("REPATT_NUMBA_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "repatt_ros", "numba")
    return Path(base) / _source_digest()


try:  # pragma: no cover - depends on the install
    if os.environ.get("REPATT_NO_JIT", "") not in ("", "0"):
        raise ImportError("disabled by REPATT_NO_JIT")
    import numba
    from numba import njit as _numba_njit
    numba.config.CACHE_DIR = str(cache_dir())
    HAVE_NUMBA = True
except ImportError:  # pragma: no cover
    _numba_njit = None
    HAVE_NUMBA = False


def njit(*args, **kwargs):
    """Compile with numba (bare, or with options such as ``cache=True``); the identity without numba."""
    if _numba_njit is None:
        if args and callable(args[0]):
            return args[0]
        return lambda fn: fn
    kwargs.setdefault("cache", True)
    if args and callable(args[0]):
        return _numba_njit(**kwargs)(args[0])
    return _numba_njit(*args, **kwargs)


def typed_list(items) -> list:
    """Return ``items`` as a numba typed List (a plain list without numba).

    Compiled code takes a typed List as one object; a tuple or reflected list is
    unboxed item by item at every call.  Objects such as numpy Generators are shared,
    not copied.
    """
    items = list(items)
    if _numba_njit is None:
        return items
    from numba.typed import List
    out = List()
    for x in items:
        out.append(x)
    return out


def item_or_self(x, i):
    """Return ``x[i]`` when ``x`` is a list (plain or :func:`typed_list`), else ``x`` itself.

    Compiled, the choice is made from ``x``'s type at compile time: no test in the loop.
    """
    return x[i] if hasattr(x, "__getitem__") else x


overload = None   # numba.extending.overload, or None without numba
types = None      # numba.types, or None without numba

if _numba_njit is not None:  # pragma: no branch - depends on the install
    from numba import types as _types
    from numba.extending import overload as _overload
    overload, types = _overload, _types

    @_overload(item_or_self, inline="always")
    def _item_or_self_compiled(x, i):
        if isinstance(x, _types.ListType):
            return lambda x, i: x[i]
        return lambda x, i: x
