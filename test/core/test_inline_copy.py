"""numba's inliner copies a callee's scope once per inlined call (:func:`jit.install_inline_copy`).

A probe compiles (uncached) a function that inlines a many-block helper at three call
sites and records, for each inlined call, how many distinct ``ir.Scope`` objects the
callee's copied blocks hold: one with the hook (the whole scope copied once), one per
block without it (``REPATT_NUMBA_INLINE_COPY=plain``, numba's own per-block copies).
Either way the compiled function returns what the Python function returns, and no copy is
shared between two calls.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

numba = pytest.importorskip("numba")

PROBE = textwrap.dedent("""
    import json, sys
    from repatt_ros.core import jit
    from numba.core import inline_closurecall as icc

    seen = []   # per inlined call: (blocks, distinct scope objects, ids of those scopes)
    _scopes = icc._get_all_scopes

    def record(blocks):
        ids = {id(b.scope) for b in blocks.values()}
        seen.append((len(blocks), len(ids), sorted(ids)))
        return _scopes(blocks)

    icc._get_all_scopes = record

    @jit.njit(inline="always", cache=False)
    def helper(x, n):
        total = 0.0
        for i in range(n):
            if x > i:
                total += x - i
            elif x < -i:
                total -= x + i
            else:
                total += 0.5
        return total

    def outer(x, n):
        return helper(x, n) + 2.0 * helper(-x, n + 1) + helper(x * 0.5, 3)

    compiled = jit.njit(cache=False)(outer)
    args = [(3.5, 6), (-2.0, 4), (0.25, 0)]
    print(json.dumps({"installed": jit.inline_copy_installed(), "seen": seen,
                      "same": [compiled(*a) == outer(*a) for a in args],
                      "values": [compiled(*a) for a in args]}))
""")


def probe(plain: bool) -> dict:
    env = dict(os.environ)
    env.pop("REPATT_NO_JIT", None)
    if plain:
        env["REPATT_NUMBA_INLINE_COPY"] = "plain"
    else:
        env.pop("REPATT_NUMBA_INLINE_COPY", None)
    out = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def both():
    return probe(plain=False), probe(plain=True)


def test_hooked_by_default_and_not_with_plain(both):
    shared, plain = both
    assert shared["installed"] is True
    assert plain["installed"] is False


def test_one_scope_copy_per_inlined_call(both):
    shared, _ = both
    calls = shared["seen"]
    assert len(calls) == 3   # the three call sites of helper
    for blocks, scopes, _ids in calls:
        assert blocks >= 5 and scopes == 1


def test_numba_plain_copies_a_scope_per_block(both):
    _, plain = both
    calls = plain["seen"]
    assert len(calls) == 3
    for blocks, scopes, _ids in calls:
        assert blocks >= 5 and scopes == blocks


def test_no_copy_is_shared_between_calls(both):
    shared, _ = both
    ids = [set(i) for _b, _s, i in shared["seen"]]
    assert not (ids[0] & ids[1]) and not (ids[1] & ids[2]) and not (ids[0] & ids[2])


def test_compiled_values_are_the_python_values(both):
    shared, plain = both
    assert shared["same"] == [True, True, True]
    assert plain["same"] == [True, True, True]
    # hand-computed: helper(3.5, 6) = 3.5+2.5+1.5+0.5+0.5+0.5 = 9; helper(-3.5, 7) = 9 + 0.5;
    # helper(1.75, 3) = 1.75 + 0.75 + 0.5 = 3.0; 9 + 2 * 9.5 + 3.0 = 31
    assert shared["values"][0] == 31.0
    assert shared["values"] == plain["values"]


def test_compiled_callers_only_has_no_python_entry_and_computes_the_same():
    """jit.COMPILED_CALLERS_ONLY: no Python entry point is built; compiled callers get the same function."""
    from repatt_ros.core import jit
    if not jit.HAVE_NUMBA:
        pytest.skip("REPATT_NO_JIT: njit is the identity")

    def inner(a, k):
        return a[k] * 2.0 + 1.0

    inner_c = jit.njit(cache=False, **jit.COMPILED_CALLERS_ONLY)(inner)

    @jit.njit(cache=False)
    def outer(a):
        return inner_c(a, 0) + inner_c(a, 1)

    a = np.array([1.5, -4.0])
    assert outer(a) == (1.5 * 2.0 + 1.0) + (-4.0 * 2.0 + 1.0) == -3.0
    with pytest.raises(jit.CompiledCallersOnlyError, match="inner.*py_func"):
        inner_c(a, 0)   # no Python entry: only compiled code calls it (numba alone would crash)
    assert inner_c.py_func(a, 1) == -7.0
