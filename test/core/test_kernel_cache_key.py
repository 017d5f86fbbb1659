"""The numba cache folder is keyed on the kernels' own sources (issue 28 item 5).

:func:`repatt_ros.core.jit.kernel_source_digest` runs on a copy of the packages in
``tmp_path`` (the copy is only read, never imported): an edit outside the kernels'
closure keeps the digest, an edit inside changes it, and the closure is found from the
code.  :func:`repatt_ros.core.jit.prune_cache` keeps the newest folders and the current
one.
"""
from __future__ import annotations

import os
from pathlib import Path
import shutil
import subprocess
import sys

import pytest

from repatt_ros.core import jit

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def tree(tmp_path):
    """Return a copy of the two packages (as an install tree has them: no test/, docs or setup.py)."""
    root = tmp_path / "tree"
    for pkg in jit.PACKAGES:
        shutil.copytree(ROOT / pkg, root / pkg, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    return root


def edit(root: Path, rel: str, old: bytes | None = None, new: bytes = b"") -> None:
    """Replace ``old`` by ``new`` in ``root/rel``, or (``old`` None) change its last line."""
    path = root / rel
    data = path.read_bytes()
    if old is None:
        data = data.rstrip(b"\n") + b"  # edited\n"
    else:
        assert old in data, (rel, old)
        data = data.replace(old, new, 1)
    path.write_bytes(data)


def test_the_copy_reads_like_the_real_tree(tree):
    assert jit.kernel_sources(tree) == jit.kernel_sources()
    assert jit.kernel_source_digest(tree) == jit.kernel_source_digest()
    assert jit.cache_dir().name == jit.kernel_source_digest()


def test_the_closure_is_the_kernels_and_what_they_import(tree):
    files = jit.kernel_sources(tree)
    for rel in ("sim_world/engine/kernels.py", "sim_world/engine/targets.py", "sim_world/rules.py",
                "repatt_ros/core/policy.py", "repatt_ros/core/signals.py",
                "repatt_ros/core/gradient_filter.py", "repatt_ros/core/jit.py",
                # no njit of their own, imported by the kernel modules
                "repatt_ros/core/options.py", "repatt_ros/core/streams.py"):
        assert rel in files
    for rel in ("sim_world/cli.py", "sim_world/engine/simulation.py", "sim_world/warm_kernels.py",
                "repatt_ros/core/params.py", "repatt_ros/tools/mic_cli.py", "repatt_ros/__init__.py"):
        assert rel not in files
    # the one tool in it defines njit kernels of its own; the log readers its plain functions
    # import are not followed
    assert [f for f in files if f.startswith("repatt_ros/tools/")] == ["repatt_ros/tools/sound_fit/fit.py"]
    assert not [f for f in files if f.startswith("repatt_ros/ros/")]


@pytest.mark.parametrize("rel", ["repatt_ros/tools/mic_cli.py", "repatt_ros/tools/experiments/cli.py",
                                 "sim_world/cli.py", "sim_world/warm_kernels.py", "repatt_ros/core/params.py",
                                 "repatt_ros/__init__.py"])
def test_an_edit_outside_the_kernels_keeps_the_digest(tree, rel):
    before = jit.kernel_source_digest(tree)
    edit(tree, rel)
    assert jit.kernel_source_digest(tree) == before


@pytest.mark.parametrize("rel", ["repatt_ros/core/policy.py", "sim_world/engine/kernels.py",
                                 "repatt_ros/tools/sound_fit/fit.py", "repatt_ros/core/jit.py"])
def test_an_edit_of_a_kernel_module_changes_the_digest(tree, rel):
    before = jit.kernel_source_digest(tree)
    edit(tree, rel)
    assert jit.kernel_source_digest(tree) != before


@pytest.mark.parametrize("rel", ["repatt_ros/core/options.py", "repatt_ros/core/streams.py"])
def test_an_edit_of_a_module_only_the_kernels_import_changes_the_digest(tree, rel):
    assert b"njit" not in (tree / rel).read_bytes()
    before = jit.kernel_source_digest(tree)
    edit(tree, rel)
    assert jit.kernel_source_digest(tree) != before


def test_a_new_kernel_module_and_its_imports_are_found(tree):
    (tree / "sim_world" / "extra.py").write_text(
        '"""A new kernel module."""\n'
        "from repatt_ros.core.jit import (\n    njit as compile_me,\n)\n"
        "from repatt_ros.core import params\n"
        "from . import layouts\n\n\n"
        "@compile_me\ndef twice(x):\n    return 2 * x\n")
    files = jit.kernel_sources(tree)
    assert {"sim_world/extra.py", "repatt_ros/core/params.py", "sim_world/layouts.py"} <= set(files)
    before = jit.kernel_source_digest(tree)
    edit(tree, "sim_world/layouts.py")
    assert jit.kernel_source_digest(tree) != before


def test_function_local_imports_are_followed_only_where_compiled_code_is_built(tree):
    edit(tree, "sim_world/rules.py", b"from repatt_ros.core.jit import njit\n",
         b"from repatt_ros.core.jit import njit\n\n\n"
         b"def _plain():\n    from sim_world import cli\n    return cli\n\n\n"
         b"def _factory():\n    from sim_world.layouts import load_layout\n\n"
         b"    @njit\n    def k(x):\n        return load_layout(x)\n    return k\n")
    files = jit.kernel_sources(tree)
    assert "sim_world/layouts.py" in files
    assert "sim_world/cli.py" not in files


def test_a_missing_package_is_skipped(tree):
    shutil.rmtree(tree / "sim_world")
    files = jit.kernel_sources(tree)
    assert "repatt_ros/core/policy.py" in files
    assert not [f for f in files if f.startswith("sim_world/")]


def test_the_memo_answers_for_its_tree_only(tree, tmp_path):
    memo = tmp_path / "cache" / jit.MEMO_NAME
    fresh = jit.kernel_sources(tree)
    assert jit.kernel_sources(tree, memo) == fresh
    assert memo.is_file()
    assert jit.kernel_sources(tree, memo) == fresh    # from the memo
    assert jit.kernel_source_digest(tree, memo) == jit.kernel_source_digest(tree)
    # a new import in a kernel module is seen although the memo knows this tree
    line = b"import numpy as np\n"   # a line of policy.py (a kernel module) to add an import after
    edit(tree, "repatt_ros/core/policy.py", line, line +
         b"from repatt_ros.core import params  # noqa: F401\n")
    assert "repatt_ros/core/params.py" in jit.kernel_sources(tree, memo)
    assert jit.kernel_sources(tree, memo) == jit.kernel_sources(tree)
    memo.write_text("{not json")
    assert jit.kernel_sources(tree, memo) == jit.kernel_sources(tree)


def test_the_cache_base_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.delenv("REPATT_NUMBA_CACHE", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert jit.cache_base() == tmp_path / "xdg" / "repatt_ros" / "numba"
    monkeypatch.setenv("REPATT_NUMBA_CACHE", str(tmp_path / "mine"))
    assert jit.cache_base() == tmp_path / "mine"


def test_pruning_keeps_the_newest_and_the_current_folder(tmp_path):
    base = tmp_path / "numba"
    names = [f"{i:016x}" for i in range(6)]
    for i, name in enumerate(names):
        (base / name).mkdir(parents=True)
        (base / name / "k.nbi").write_text("x")
        os.utime(base / name, (1000 + i, 1000 + i))    # names[5] newest
    (base / "not-a-digest").mkdir()
    (base / jit.MEMO_NAME).write_text("{}")
    current = base / names[0]                           # the oldest
    deleted = jit.prune_cache(base, current, keep=3)
    assert sorted(p.name for p in deleted) == names[1:4]
    assert sorted(p.name for p in base.iterdir()) == sorted([names[0], names[4], names[5], "not-a-digest",
                                                            jit.MEMO_NAME])
    assert current.stat().st_mtime > 1005               # marked as just used
    assert jit.prune_cache(base, current, keep=3) == []
    # a current folder not made yet counts among the kept: names[0], just used, is the newest other
    assert sorted(p.name for p in jit.prune_cache(base, base / ("f" * 16), keep=2)) == names[4:]


def test_pruning_never_fails(tmp_path):
    assert jit.prune_cache(tmp_path / "missing", tmp_path / "missing" / ("0" * 16)) == []


def _import_jit(env: dict) -> str:
    proc = subprocess.run([sys.executable, "-c", "from repatt_ros.core import jit; print(jit.HAVE_NUMBA)"],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.strip()


def test_the_import_prunes_and_no_jit_touches_nothing(tmp_path):
    base = tmp_path / "numba"
    stale = [base / f"{i:016x}" for i in range(4)]
    for i, path in enumerate(stale):
        path.mkdir(parents=True)
        os.utime(path, (1000 + i, 1000 + i))
    env = dict(os.environ, REPATT_NUMBA_CACHE=str(base), REPATT_NO_JIT="1")
    assert _import_jit(env) == "False"
    assert sorted(base.iterdir()) == stale
    env["REPATT_NO_JIT"] = "0"
    if _import_jit(env) != "True":
        pytest.skip("numba is not installed")
    assert sorted(p.name for p in base.iterdir()) == sorted([stale[2].name, stale[3].name, jit.MEMO_NAME])
