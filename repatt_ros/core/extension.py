"""The controller's extension point: a variant's own state and its two decision hooks.

A variant made of existing behaviours is flags (:mod:`repatt_ros.core.variants`); a variant
with behaviour of its own (a plugin's, see :mod:`repatt_ros.core.plugins`) adds an
:class:`Extension`: a state of its own and up to two hooks that
:func:`repatt_ros.core.policy.controller_step` calls at fixed places of a robot's step.

The state (:class:`ExtState`, the ``ext`` field of ``ControllerState``) is

* ``memory``: the plugin's own NamedTuple of numpy arrays with the robot index first
  (``[n_robots, ...]``); its class names the plugin: the hooks are looked up by it;
* ``options``: the plugin's parameters (a NamedTuple of numbers, from its params section);
* ``rng``: the plugin's own random stream (a numpy Generator, or one per robot as
  :func:`repatt_ros.core.streams.robot_streams` makes them): draw with
  ``rng_at(ext.rng, i)``.  It is seeded apart from the controller's stream
  (:func:`plugin_seed`), so a plugin's draws never move the built-in draws.

The hooks, both optional, each compiled by numba with the step (the call is resolved at
compile time from the memory's class, and inlined: a built-in run, whose memory is
:class:`NoMemory`, compiles to the very code it had before the hooks existed):

``search(ext, i, x, y, heading, rotating, goal, p) -> (handled, v, w, rotating, goal)``
    called when robot ``i`` stays in SEARCHING this step (no target in view, no homing),
    after its readings entered the filter and before the random walk's turn decision.
    ``handled`` True: the robot drives ``v`` m/s, turns ``w`` rad/s, and the random walk
    takes no decision (no draw) this step; False: the random walk goes on as usual.
    ``rotating`` / ``goal`` (rad) are the random walk's rotation in progress, returned
    (possibly changed).
``after(ext, i, x, y, heading, mode, carried, n_seen, pickup, finish, deposit, p) -> None``
    called at the end of robot ``i``'s step with what the step decided (the state now,
    the requests made: pick-up, finished pick-up, deposit); it updates the memory.

``x``, ``y``, ``heading``: the robot's pose (world frame, nest at the origin, m, rad);
``p``: the CoreParams.  Hooks must compile with numba (``repatt_ros.core.jit.njit``);
without numba (``REPATT_NO_JIT=1``) they run as plain Python, the same source.
"""
from __future__ import annotations

from dataclasses import dataclass
import hashlib
from typing import Any, Callable, NamedTuple

from repatt_ros.core.jit import overload


class NoMemory(NamedTuple):
    """The memory of a built-in variant: nothing (its hooks do nothing)."""


class ExtState(NamedTuple):
    """A variant's own state: ``memory`` (per robot), ``options`` (numbers), ``rng`` (its stream)."""

    memory: Any
    options: Any
    rng: Any


#: the ``ext`` of every built-in run
NO_EXTENSION = ExtState(NoMemory(), (), 0)


@dataclass(frozen=True)
class Extension:
    """What a variant adds to the controller: its memory, how to make it, its hooks.

    ``memory_type``: the NamedTuple class of the memory (unique per extension: the hooks
    are found by it).  ``make_memory(n)``: a fresh memory for ``n`` robots (arrays with
    the robot index first).  ``options_type``: the NamedTuple class of the options,
    built from the plugin's params section (field names = its keys).  ``search``,
    ``after``: the hooks (numba-compiled functions), or None.  ``draws``: the hooks draw
    from ``ext.rng`` (a stream of their own is made; otherwise none).
    """

    memory_type: type
    make_memory: Callable[[int], Any]
    options_type: type | None = None
    search: Callable | None = None
    after: Callable | None = None
    draws: bool = False


#: memory class -> Extension (the hooks' look-up, at compile time)
_BY_MEMORY: dict[type, Extension] = {}


def register_extension(ext: Extension) -> None:
    """Make ``ext``'s hooks reachable from its memory class (done when its variant is registered)."""
    if not (isinstance(ext.memory_type, type) and issubclass(ext.memory_type, tuple)):
        raise TypeError("Extension.memory_type must be a NamedTuple class")
    _BY_MEMORY[ext.memory_type] = ext


def plugin_seed(seed: int, name: str) -> list[int]:
    """Return the seed of variant ``name``'s own stream for a run (or robot stream) seeded ``seed``.

    ``[seed, a number from the name]``: apart from the controller's ``default_rng(seed)``
    and from every other plugin's.
    """
    tag = int.from_bytes(hashlib.sha256(("repatt-plugin:" + name).encode()).digest()[:4], "little")
    return [int(seed), tag] if not isinstance(seed, (list, tuple)) else [*map(int, seed), tag]


def make_ext_state(ext: Extension | None, name: str, n: int, options: dict, seed) -> ExtState:
    """Return the ``ext`` of ``n`` robots of variant ``name`` (NO_EXTENSION for a built-in).

    ``options``: the variant's params section as a dict; ``seed``: the run's seed (an int)
    or a robot's seed list (``[seed, robot_id]``): the stream is drawn from
    :func:`plugin_seed`.
    """
    if ext is None:
        return NO_EXTENSION
    import numpy as np  # lazy: start-up (numpy is loaded by then anyway; kept out of the core's import)
    opts = ext.options_type(**options) if ext.options_type is not None else ()
    rng = np.random.default_rng(plugin_seed(seed, name)) if ext.draws else 0
    return ExtState(ext.make_memory(n), opts, rng)


def _hook_of(memory_cls, which: str):
    ext = _BY_MEMORY.get(memory_cls)
    return None if ext is None else getattr(ext, which)


def search_hook(ext, i, x, y, heading, rotating, goal, p):
    """Call the ``search`` hook of ``ext``'s variant; ``(False, 0, 0, rotating, goal)`` when it has none."""
    fn = _hook_of(type(ext.memory), "search")
    if fn is None:
        return False, 0.0, 0.0, rotating, goal
    return fn(ext, i, x, y, heading, rotating, goal, p)


def after_hook(ext, i, x, y, heading, mode, carried, n_seen, pickup, finish, deposit, p):
    """Call the ``after`` hook of ``ext``'s variant (nothing when it has none)."""
    fn = _hook_of(type(ext.memory), "after")
    if fn is not None:
        fn(ext, i, x, y, heading, mode, carried, n_seen, pickup, finish, deposit, p)


def _memory_class(ext_type):
    """Return the memory class of a numba ExtState type (its first field's NamedTuple class)."""
    mem = ext_type.types[0] if hasattr(ext_type, "types") else None
    return getattr(mem, "instance_class", None)


if overload is not None:  # pragma: no branch - depends on the install
    @overload(search_hook, inline="always")
    def _search_hook_compiled(ext, i, x, y, heading, rotating, goal, p):
        fn = _hook_of(_memory_class(ext), "search")
        if fn is None:
            return lambda ext, i, x, y, heading, rotating, goal, p: (False, 0.0, 0.0, rotating, goal)
        return lambda ext, i, x, y, heading, rotating, goal, p: fn(ext, i, x, y, heading, rotating, goal, p)

    @overload(after_hook, inline="always")
    def _after_hook_compiled(ext, i, x, y, heading, mode, carried, n_seen, pickup, finish, deposit, p):
        fn = _hook_of(_memory_class(ext), "after")
        if fn is None:
            return lambda ext, i, x, y, heading, mode, carried, n_seen, pickup, finish, deposit, p: None

        def call(ext, i, x, y, heading, mode, carried, n_seen, pickup, finish, deposit, p):
            fn(ext, i, x, y, heading, mode, carried, n_seen, pickup, finish, deposit, p)
        return call


def is_builtin(ext: ExtState) -> bool:
    """Return True for a built-in run's ``ext`` (the cached kernels run it; a plugin's compile apart)."""
    return type(ext.memory) is NoMemory
