"""bench/ab.py: revisions exported into trees of their own, each child importing its own tree.

On the tiny case without numba (``--no-jit``: nothing to compile, a run takes under a
second) and with the CPU-time clock.  The tests check what the bench computes and which code
each child ran, never how fast: speed claims belong to the bench's own runs.
"""
from __future__ import annotations

import json
from pathlib import Path
import subprocess
import sys

import pytest

ROOT = Path(__file__).resolve().parents[2]
AB = ROOT / "bench" / "ab.py"


def _ab(*args, timeout=600):
    return subprocess.run([sys.executable, str(AB), *args], capture_output=True, text=True,
                          timeout=timeout, cwd=ROOT)


def _in_git_checkout() -> bool:
    return subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True).returncode == 0


needs_git = pytest.mark.skipif(not _in_git_checkout(), reason="needs the git checkout")


@needs_git
def test_a_revision_against_itself_is_measured_in_rounds_and_each_child_imports_its_own_tree(tmp_path):
    """Two copies of HEAD: five samples each, the ratio computed from the medians.

    No bound on the ratio itself: two copies of one revision differ by what else the machine
    runs (CI's loaded cores gave 1.41 on this tiny case), and a test never races speed.
    """
    keep = tmp_path / "trees"
    proc = _ab("HEAD", "HEAD", "--cases", "tiny", "--rounds", "5", "--seeds", "1", "--no-jit",
               "--clock", "cpu", "--keep", str(keep), "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)            # the whole of stdout is one JSON document
    names = [r["name"] for r in out["revisions"]]
    assert names == ["HEAD#0", "HEAD#1"]
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True,
                          text=True).stdout.strip()
    assert [r["commit"] for r in out["revisions"]] == [head, head]
    trees = [Path(r["tree"]) for r in out["revisions"]]
    assert trees[0] != trees[1] and all(keep in t.parents for t in trees)
    per = out["cases"]["tiny"]["per_revision"]
    assert len(per["HEAD#0"]["samples"]) == 5 and len(per["HEAD#1"]["samples"]) == 5
    assert per["HEAD#0"]["ratio"] == 1.0
    for name in names:
        v = per[name]
        assert v["min"] <= v["median"] <= v["max"] and v["median"] > 0
        assert v["median"] == pytest.approx(sorted(v["samples"])[2])      # the middle of five
    assert per["HEAD#1"]["ratio"] == pytest.approx(per["HEAD#1"]["median"] / per["HEAD#0"]["median"])
    for name, tree in zip(names, trees):
        mods = out["modules"][name]
        # paths relative to the revision's own tree: the child imported nothing of the checkout
        assert mods["sim_world.cli"] == "sim_world/cli.py"
        assert mods["sim_world.engine.kernels"] == "sim_world/engine/kernels.py"
        assert (tree / mods["repatt_ros.core.params"]).is_file()
    assert out["cpu"] and out["clock"] == "cpu"


@needs_git
def test_the_working_tree_is_a_revision_of_its_own(tmp_path):
    keep = tmp_path / "trees"
    proc = _ab("WORKTREE", "--cases", "tiny", "--rounds", "1", "--seeds", "1", "--no-jit",
               "--keep", str(keep), "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    rev = out["revisions"][0]
    assert rev["name"] == "WORKTREE"
    tree = Path(rev["tree"])
    assert (tree / "bench" / "ab.py").read_bytes() == AB.read_bytes()
    assert not (tree / ".git").exists()
    assert out["cases"]["tiny"]["per_revision"]["WORKTREE"]["median"] > 0


@needs_git
def test_a_bad_revision_or_case_is_one_line_and_exit_2(tmp_path):
    proc = _ab("no-such-revision-xyz", "--cases", "tiny", "--no-jit", "--keep", str(tmp_path / "t"))
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "no-such-revision-xyz" in proc.stderr
    proc = _ab("HEAD", "--cases", "nonsense")
    assert proc.returncode == 2 and "nonsense" in proc.stderr


def test_the_order_rotates_so_no_revision_keeps_a_slot():
    import importlib.util
    spec = importlib.util.spec_from_file_location("ab", AB)
    ab = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(ab)
    revs = ["A", "B", "C"]
    orders = [ab.rotated(revs, k) for k in range(3)]
    assert orders == [["A", "B", "C"], ["B", "C", "A"], ["C", "A", "B"]]
    for slot in range(3):                       # over three turns each revision has each slot once
        assert sorted(o[slot] for o in orders) == revs
    assert ab.rotated(revs, 4) == ["B", "C", "A"] and ab.rotated([], 2) == []
