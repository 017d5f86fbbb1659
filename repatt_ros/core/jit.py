"""``njit``: numba's nopython JIT when numba is importable, else the plain function.

The controller core is written in the subset of Python and numpy that numba
compiles, so the fast engine runs it compiled while a robot without numba (or
``REPATT_NO_JIT=1``) runs the very same source as ordinary Python.

The compiled kernels are cached on disk (``cache=True``) in :func:`cache_dir`: a folder
of :func:`cache_base` (``$REPATT_NUMBA_CACHE``, else ``$XDG_CACHE_HOME/repatt_ros/numba``,
else ``~/.cache/repatt_ros/numba``) named by :func:`kernel_source_digest`.  numba's own
cache notices an edit of a kernel's own file only, not of the functions it calls or
inlines from other files, so the folder is keyed on every file compiled code can come
from (:func:`kernel_sources`, found by parsing the code, never from a list that could go
stale): an edit there compiles afresh into a new folder, an edit anywhere else (a tool,
a report, a test helper, a docstring outside the kernels) keeps the compiled kernels.
Stale folders are pruned at import (:func:`prune_cache`, the newest :data:`CACHE_KEEP`
stay).  This module only reads the sources of :mod:`sim_world`, it never imports them.

With numba loaded, :func:`install_inline_copy` makes numba's IR inliner copy a callee's
scope once per inlined call instead of once per block (a quarter of a cold compile; the
same compiled code, see the comment there).
"""
from __future__ import annotations

import copy
import hashlib
import os
from pathlib import Path
import re

#: the project's packages: the folders searched for kernel modules and followed by imports
PACKAGES = ("repatt_ros", "sim_world")
#: the module of :func:`njit`; a module importing one of :data:`_COMPILING` from it holds compiled code
JIT_MODULE = "repatt_ros.core.jit"
_COMPILING = frozenset({"njit", "overload", "jit", "generated_jit", "vectorize", "guvectorize", "cfunc"})
#: the real tree: the folder holding the installed (or source) ``repatt_ros`` and ``sim_world``
ROOT = Path(__file__).resolve().parents[2]
#: how many digest folders :func:`prune_cache` keeps under the cache base (the current one included)
CACHE_KEEP = 3
#: the file of :func:`cache_base` remembering :func:`kernel_sources` per tree (see there)
MEMO_NAME = "kernel_sources.json"
_MEMO_TREES = 8
_DIGEST_NAME = re.compile(r"[0-9a-f]{16}")
#: a file that may import this module or numba: an import statement naming ``jit`` or ``numba``
#: (parenthesised or continued lines included); only such files are parsed to find the kernel modules
_MAY_IMPORT_JIT = re.compile(rb"(?m)^[ \t]*(?:from|import)[ \t]+(?:[^\n()\\]|\\\n|\([^)]*\))*?(?:jit|numba)")


def _module_of(rel: Path) -> list[str]:
    """Return the dotted name (as parts) of the module of file ``rel`` (relative to the root)."""
    parts = list(rel.with_suffix("").parts)
    return parts[:-1] if parts[-1] == "__init__" else parts


def _module_file(root: Path, parts: list[str]) -> Path | None:
    """Return the file of module ``parts`` under ``root`` (``a/b.py`` or ``a/b/__init__.py``), or None."""
    if not parts or parts[0] not in PACKAGES:
        return None
    base = root.joinpath(*parts)
    for path in (base.with_name(base.name + ".py"), base / "__init__.py"):
        if path.is_file():
            return path
    return None


def _imports(body: list, inside: object | None, out: list) -> None:
    """Append ``(import node, outermost function holding it or None)`` for every import in ``body``.

    Only statements are visited (an import is a statement), which is much cheaper than
    :func:`ast.walk` over every expression.
    """
    import ast  # lazy: start-up, only with numba (the cache key); REPATT_NO_JIT never loads it
    for node in body:
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            out.append((node, inside))
            continue
        fn = inside if inside is not None or not isinstance(
            node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)) else node
        for field in ("body", "orelse", "finalbody", "handlers", "cases"):
            sub = getattr(node, field, None)
            if isinstance(sub, list):
                _imports(sub, fn, out)


def _scan(root: Path, rel: Path, data: bytes) -> tuple[bool, set[Path]]:
    """Return (is a kernel module, the project files it imports where compiled code can see them).

    A kernel module imports a compiling name (:data:`_COMPILING`) from :data:`JIT_MODULE` (or
    the module itself), or imports numba, anywhere in the file.  The imports followed are
    those of the module's namespace (at top level or nested in ``if``/``try``/``with``/
    ``class``) and those inside a function whose source names a compiling decorator (a
    factory of ``@njit`` closures, an ``@overload`` implementation); an import local to an
    ordinary function binds a name compiled code never resolves (numba reads a kernel's
    module globals and closure cells), and following those would pull the log readers
    of ``repatt_ros/tools/sound_fit/fit.py``'s plain functions into the key.
    """
    import ast  # lazy: start-up, only with numba (the cache key); REPATT_NO_JIT never loads it
    here = _module_of(rel)
    package = here if rel.name == "__init__.py" else here[:-1]
    kernel = False
    aliases = set(_COMPILING)
    found: list[tuple[list[list[str]], object | None]] = []   # (candidate modules, function)
    nodes: list = []
    _imports(ast.parse(data, str(rel)).body, None, nodes)
    for node, fn in nodes:
        if isinstance(node, ast.Import):
            mods = [a.name.split(".") for a in node.names]
            kernel |= any(a.name in (JIT_MODULE, "numba") or a.name.startswith("numba.") for a in node.names)
        else:
            mod = package[:len(package) - node.level + 1] if node.level else []
            mod = mod + (node.module.split(".") if node.module else [])
            name = ".".join(mod)
            kernel |= name == "numba" or name.startswith("numba.")
            if name == JIT_MODULE:
                for a in node.names:
                    if a.name in _COMPILING:
                        kernel = True
                        aliases.add(a.asname or a.name)
            kernel |= name + ".jit" == JIT_MODULE and any(a.name == "jit" for a in node.names)
            mods = [mod] + [mod + [a.name] for a in node.names if a.name != "*"]
        found.append((mods, fn))
    lines = data.splitlines()
    words = re.compile(rb"\b(?:" + b"|".join(re.escape(a.encode()) for a in sorted(aliases)) + rb")\b")
    files = set()
    for mods, fn in found:
        if fn is not None:
            first = min([fn.lineno] + [d.lineno for d in getattr(fn, "decorator_list", ())])
            if not words.search(b"\n".join(lines[first - 1:fn.end_lineno])):
                continue
        for mod in mods:
            path = _module_file(root, mod)
            if path is not None:
                files.add(path)
    return kernel, files


def _read_memo(memo: Path) -> dict:
    import json  # lazy: start-up, only with numba (the cache key's memo)
    try:
        trees = json.loads(memo.read_text())["trees"]
        return trees if isinstance(trees, dict) else {}
    except (OSError, ValueError, KeyError, TypeError):
        return {}


def _write_memo(memo: Path, key: str, files: list[str]) -> None:
    import json  # lazy: start-up, only with numba (the cache key's memo)
    trees = {k: v for k, v in _read_memo(memo).items() if k != key}
    trees[key] = files
    trees = dict(list(trees.items())[-_MEMO_TREES:])
    tmp = memo.with_name(f"{memo.name}.{os.getpid()}.tmp")
    try:
        memo.parent.mkdir(parents=True, exist_ok=True)
        tmp.write_text(json.dumps({"trees": trees}, indent=1))
        os.replace(tmp, memo)
    except OSError:
        try:
            tmp.unlink()
        except OSError:
            pass


def kernel_sources(root: Path | str | None = None, memo: Path | str | None = None) -> list[str]:
    """Return the files compiled code can come from, relative to ``root`` (posix paths, sorted).

    Found from the code, not from a list: parsed with :mod:`ast` (nothing is imported, so
    the core never loads :mod:`sim_world`), starting from the kernel modules (those that
    import ``njit``/``overload`` from :data:`JIT_MODULE`, or numba) of the packages of
    :data:`PACKAGES` under ``root`` and following their project imports (:func:`_scan`,
    resolved to files under ``root``) transitively.  ``root`` is the folder holding the
    packages (default :data:`ROOT`: the tree this file is in, a source tree or an install's
    site-packages); a package missing there is skipped.  Only files with an import naming
    ``jit`` or ``numba`` are parsed to find the kernel modules.

    Parsing the closure takes some 20-35 ms, at every import of this module, so with
    ``memo`` (a JSON file) the answer is remembered per tree: under a hash of the path and
    bytes of every ``.py`` of the packages (about 3 ms to compute), so any edit anywhere
    parses afresh and a memo can never answer for another tree.  A memo that cannot be
    read or written is ignored.
    """
    root = Path(root) if root is not None else ROOT
    sources = [(path, path.read_bytes()) for pkg in PACKAGES for path in sorted((root / pkg).rglob("*.py"))]
    key = None
    if memo is not None:
        memo = Path(memo)
        h = hashlib.sha256()
        for path, data in sources:
            h.update(path.relative_to(root).as_posix().encode() + b"\0" + data + b"\0")
        key = h.hexdigest()
        files = _read_memo(memo).get(key)
        if isinstance(files, list) and all(isinstance(f, str) and (root / f).is_file() for f in files):
            return files
    scans: dict[Path, set[Path]] = {}
    todo = []
    for path, data in sources:
        if _MAY_IMPORT_JIT.search(data):
            kernel, scans[path] = _scan(root, path.relative_to(root), data)
            if kernel:
                todo.append(path)
    seen: set[Path] = set()
    while todo:
        path = todo.pop()
        if path in seen:
            continue
        seen.add(path)
        if path not in scans:
            scans[path] = _scan(root, path.relative_to(root), path.read_bytes())[1]
        todo.extend(scans[path] - seen)
    files = sorted(p.relative_to(root).as_posix() for p in seen)
    if key is not None:
        _write_memo(memo, key, files)
    return files


def kernel_source_digest(root: Path | str | None = None, memo: Path | str | None = None) -> str:
    """Return the hash (16 hex digits) of the relative path and bytes of each file of :func:`kernel_sources`.

    numba's on-disk cache checks the stamp of a kernel's own file only; keyed on every
    file compiled code can come from, an edit there is never served a stale kernel, while
    an edit elsewhere reuses the compiled kernels.  numba itself names its cache files by
    the Python version and refuses an index written by another numba.  ``root`` and
    ``memo``: see :func:`kernel_sources`.
    """
    root = Path(root) if root is not None else ROOT
    h = hashlib.sha256()
    for rel in kernel_sources(root, memo):
        h.update(rel.encode() + b"\0" + (root / rel).read_bytes() + b"\0")
    return h.hexdigest()[:16]


_DIGEST: str | None = None


def cache_base() -> Path:
    """Return the folder of the digest folders: $REPATT_NUMBA_CACHE, else ~/.cache/repatt_ros/numba.

    ``~/.cache`` is ``$XDG_CACHE_HOME`` where that is set.
    """
    return Path(os.environ.get("REPATT_NUMBA_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "repatt_ros", "numba"))


def cache_dir() -> Path:
    """Return the folder of the compiled kernels: :func:`cache_base` / :func:`kernel_source_digest`."""
    global _DIGEST
    if _DIGEST is None:
        _DIGEST = kernel_source_digest(memo=cache_base() / MEMO_NAME)
    return cache_base() / _DIGEST


def prune_cache(base: Path | str, current: Path | str, keep: int = CACHE_KEEP) -> list[Path]:
    """Delete the stale digest folders under ``base``; return those deleted.

    ``current`` (this tree's folder) is always kept and its mtime set to now, so that the
    newest are the most recently used; of the other folders named like a digest (16 hex
    digits; nothing else under ``base`` is touched) the ``keep - 1`` newest by mtime stay.
    Never fails: a missing ``base``, or a folder another process deletes (or writes) at
    the same time, is passed over.  A process still running on a deleted folder's tree
    compiles again where it needs to (numba re-creates the folder).
    """
    import shutil  # lazy: start-up, only with numba (pruning the cache)
    base, current = Path(base), Path(current)
    try:
        os.utime(current)
    except OSError:
        pass
    others = []
    try:
        with os.scandir(base) as entries:
            for entry in entries:
                if entry.name == current.name or not _DIGEST_NAME.fullmatch(entry.name):
                    continue
                try:
                    if entry.is_dir(follow_symlinks=False):
                        others.append((entry.stat(follow_symlinks=False).st_mtime, entry.name))
                except OSError:
                    pass
    except OSError:
        return []
    others.sort(reverse=True)
    deleted = []
    for _, name in others[max(keep - 1, 0):]:
        shutil.rmtree(base / name, ignore_errors=True)
        deleted.append(base / name)
    return deleted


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

if HAVE_NUMBA:  # pragma: no cover - depends on the install
    prune_cache(cache_base(), cache_dir())


# --- numba's IR inliner, cheaper: a callee's blocks copied with one shared memo per inlined call
#
# Why: ``InlineWorker.inline_ir`` (``numba/core/inline_closurecall.py``, numba 0.68) copies
# the callee's IR block by block, each with a ``copy.deepcopy`` of its own.  Every ``ir.Var``
# refers to the function's one ``ir.Scope``, which holds every variable of the function, so
# each block's copy copies the whole scope again: for the engine's ``advance`` (every helper
# inlined, some at many call sites) that was 2.1 million ``ir.Var`` copies and about a
# quarter of a cold compile (numba issue #8989 describes the same cost; open at the time
# of writing).
#
# What: while one ``inline_ir`` runs, the block copies made from one source scope share one
# ``deepcopy`` memo, so that scope (and each variable) is copied once per inlined call and
# the copied blocks share their scope, as the blocks of a function compiled from its source
# do.  Nothing else changes: the same statements, a fresh copy at every call (a memo never
# outlives its ``inline_ir`` call).  The compiled code computes the same: the engine's
# fingerprint (45 runs) and the ROS stack's (7 runs) are bit-identical with and without it
# (docs/performance.md, "Cold start and compile time").  ``REPATT_NUMBA_INLINE_COPY=plain``
# leaves numba as it is; where numba's inliner no longer has the expected shape (another
# numba), nothing is hooked.

#: the environment variable that, set to ``plain``, leaves numba's inliner as it is
INLINE_COPY_ENV = "REPATT_NUMBA_INLINE_COPY"
_memos: list = []   # one dict per running inline_ir: id(source scope) -> deepcopy memo
_inline_copy_installed = False


class _SharedMemoCopy:
    """Stands for the :mod:`copy` module inside numba's inliner module.

    ``deepcopy(block)`` of an ``ir.Block`` without a memo, while an ``inline_ir`` runs,
    uses the memo of that block's scope for this call; everything else is
    :func:`copy.deepcopy` (and every other name is the :mod:`copy` module's).
    """

    def __init__(self, block_type):
        self._block = block_type

    def deepcopy(self, x, memo=None, _nil=[]):  # noqa: B006 - copy.deepcopy's own signature
        """Copy ``x`` as :func:`copy.deepcopy` does, sharing the scope's memo inside ``inline_ir``."""
        if memo is None and _memos and isinstance(x, self._block):
            # the source IR (so its scope, whose id is the key) lives while inline_ir runs
            memo = _memos[-1].setdefault(id(x.scope), {})
        return copy.deepcopy(x, memo, _nil)

    def __getattr__(self, name):
        return getattr(copy, name)


def _with_shared_memos(inline_ir):
    def inline_ir_shared_copies(self, *args, **kwargs):
        _memos.append({})
        try:
            return inline_ir(self, *args, **kwargs)
        finally:
            _memos.pop()
    inline_ir_shared_copies.__wrapped__ = inline_ir
    inline_ir_shared_copies.__doc__ = inline_ir.__doc__
    return inline_ir_shared_copies


def inline_copy_installed() -> bool:
    """Return True when numba's inliner copies with shared memos (:func:`install_inline_copy` did it)."""
    return _inline_copy_installed


def install_inline_copy() -> bool:
    """Put the shared-memo copy into numba's inliner; return True when it is in place.

    Idempotent.  Does nothing (and returns False) with ``REPATT_NUMBA_INLINE_COPY=plain``,
    without numba, or where numba's inliner module does not look as expected: it must
    use the :mod:`copy` module by the name ``copy`` and have ``InlineWorker.inline_ir``.
    """
    global _inline_copy_installed
    if _inline_copy_installed:
        return True
    if os.environ.get(INLINE_COPY_ENV, "") == "plain" or _numba_njit is None:
        return False
    from numba.core import inline_closurecall as icc, ir  # lazy: optional dependency (numba)
    worker = getattr(icc, "InlineWorker", None)
    if getattr(icc, "copy", None) is not copy or not callable(getattr(worker, "inline_ir", None)):
        return False  # pragma: no cover - another numba
    icc.copy = _SharedMemoCopy(ir.Block)
    worker.inline_ir = _with_shared_memos(worker.inline_ir)
    _inline_copy_installed = True
    return True


install_inline_copy()


#: ``njit`` options of a function that only compiled code calls: numba builds no Python (nor C)
#: entry point for it.  That entry point unboxes every argument, field by field: for a
#: function taking the engine's World or a ControllerState (tuples of dozens of arrays) it
#: was a second or more of a cold compile each, for code that no run uses.  The compiled
#: function is the same; called from Python it raises :class:`CompiledCallersOnlyError`
#: (numba itself would crash the process): call ``fn.py_func`` there.
COMPILED_CALLERS_ONLY = {"no_cpython_wrapper": True, "no_cfunc_wrapper": True}


class CompiledCallersOnlyError(TypeError):
    """A function compiled with :data:`COMPILED_CALLERS_ONLY` was called from Python."""


_COMPILED_ONLY_CLASSES: dict = {}


def _compiled_callers_only(disp):
    """Return numba dispatcher ``disp`` made to refuse calls from Python (compiled callers are unchanged)."""
    base = type(disp)
    cls = _COMPILED_ONLY_CLASSES.get(base)
    if cls is None:
        def __call__(self, *args, **kwargs):
            raise CompiledCallersOnlyError(
                f"{self.py_func.__module__}.{self.py_func.__qualname__} is compiled for compiled callers "
                "only (jit.COMPILED_CALLERS_ONLY), no Python entry point: call its .py_func from Python")
        cls = _COMPILED_ONLY_CLASSES[base] = type("CompiledCallersOnly" + base.__name__, (base,),
                                                  {"__call__": __call__, "__module__": __name__})
    disp.__class__ = cls
    return disp


def njit(*args, **kwargs):
    """Compile with numba (bare, or with options such as ``cache=True``); the identity without numba.

    With :data:`COMPILED_CALLERS_ONLY`, the dispatcher refuses calls from Python with
    :class:`CompiledCallersOnlyError`.
    """
    if _numba_njit is None:
        if args and callable(args[0]):
            return args[0]
        return lambda fn: fn
    kwargs.setdefault("cache", True)
    finish = _compiled_callers_only if kwargs.get("no_cpython_wrapper") else (lambda disp: disp)
    if args and callable(args[0]):
        return finish(_numba_njit(**kwargs)(args[0]))
    decorate = _numba_njit(*args, **kwargs)
    return lambda fn: finish(decorate(fn))


def typed_list(items) -> list:
    """Return ``items`` as a numba typed List (a plain list without numba).

    Compiled code takes a typed List as one object; a tuple or reflected list is
    unboxed item by item at every call.  Objects such as numpy Generators are shared,
    not copied.
    """
    items = list(items)
    if _numba_njit is None:
        return items
    from numba.typed import List  # lazy: optional dependency (numba)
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
