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


def _ab_module():
    import importlib.util
    spec = importlib.util.spec_from_file_location("ab", AB)
    ab = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(ab)
    return ab


def test_each_tree_runs_the_module_it_has_and_a_tree_without_one_is_skipped_naming_the_paths(tmp_path):
    ab = _ab_module()
    new, old, none = (tmp_path / n for n in ("new", "old", "none"))
    for tree, files in ((new, ["repatt_ros/tools/replay/cli.py", "repatt_ros/tools/mcap/log.py",
                               "repatt_ros/tools/swarm/__main__.py"]),
                        (old, ["repatt_ros/tools/replay_cli.py", "repatt_ros/tools/mcap_log.py",
                               "repatt_ros/tools/swarm.py"]),
                        (none, [])):
        for f in files:
            (tree / f).parent.mkdir(parents=True, exist_ok=True)
            (tree / f).write_text("")
        tree.mkdir(exist_ok=True)
    revs = {n: ab.Revision(n, "0" * 40, t, tmp_path / f"{n}-cache", None, True)
            for n, t in (("new", new), ("old", old), ("none", none))}
    assert revs["new"].module("replay") == "repatt_ros.tools.replay.cli"
    assert revs["old"].module("replay") == "repatt_ros.tools.replay_cli"
    assert revs["new"].module("mcap") == "repatt_ros.tools.mcap.log"
    assert revs["old"].module("mcap") == "repatt_ros.tools.mcap_log"
    assert revs["old"].module("swarm") == revs["new"].module("swarm") == "repatt_ros.tools.swarm"
    for case in ("replay_summary", "replay_check", "replay_render", "mcap_topic", "ros_36", "ros_100"):
        assert revs["new"].has(case) and revs["old"].has(case)
        why = revs["none"].missing(case)
        assert why.startswith("the revision has no repatt_ros/tools/") and " nor " in why
    assert "repatt_ros/tools/replay/cli.py nor repatt_ros/tools/replay_cli.py" in revs["none"].missing(
        "replay_summary")


def test_the_case_groups_expand_and_every_case_has_a_unit():
    ab = _ab_module()
    assert ab.GROUPS["reader"] == ("replay_summary", "replay_check", "replay_render", "mcap_topic")
    assert ab.GROUPS["ros"] == ("ros_36", "ros_36_record", "ros_100")
    for case in ab.GROUPS["reader"] + ab.GROUPS["ros"]:
        assert ab.CASES[case][1] == ("s" if case in ab.READER else "rtf")
    assert ab.ros_swarm.AB_SWARMS["ros_36_record"]["record"] is True
    args = ab.ros_swarm.swarm_args(36, 60.0, record="x.mcap")
    assert args[args.index("--robots") + 1] == "36" and args[args.index("--record") + 1] == "x.mcap"
    assert args[args.index("--time-cap") + 1] == "60.0" and "--json" in args


@needs_git
def test_the_reader_cases_read_one_log_through_each_trees_own_modules(recorded_run, tmp_path):
    log = recorded_run[0]
    proc = _ab("WORKTREE", "WORKTREE", "--cases", "replay_summary,mcap_topic", "--rounds", "2",
               "--clock", "cpu", "--log", str(log), "--keep", str(tmp_path / "trees"), "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["log"] == {"path": str(log), "bytes": log.stat().st_size, "recorded_by": None}
    for case, module in (("replay_summary", "repatt_ros.tools.replay.cli"),
                         ("mcap_topic", "repatt_ros.tools.mcap.log")):
        row = out["cases"][case]
        assert row["unit"] == "s" and row["higher_is_better"] is False
        for name, v in row["per_revision"].items():
            assert v["module"] == module and len(v["samples"]) == 2 and v["median"] > 0
            mods = out["modules"][name]
            assert mods[module] == module.replace(".", "/") + ".py"      # from its own tree


def test_the_cold_start_reads_the_process_cpu_time_with_the_cpu_clock(tmp_path, monkeypatch):
    """The process's seconds: its wall time, or with ``--clock cpu`` its children's user + system time.

    The clocks are the test's own (the wall clock reads 0 then 10 s, the children's rusage
    grows by 1.25 s user + 0.5 s system), so nothing here depends on how fast the machine is.
    """
    import resource
    ab = _ab_module()
    tree = tmp_path / "tree"
    (tree / "sim_world").mkdir(parents=True)
    (tree / "sim_world" / "__init__.py").write_text("")
    (tree / "sim_world" / "cli.py").write_text("print('{\"sim_time\": 1.0}')\n")
    seconds = {}
    for clock in ("wall", "cpu"):
        walls = iter([0.0, 10.0])
        usage = iter([(2.0, 1.0), (3.25, 1.5)])
        monkeypatch.setattr(ab.time, "perf_counter", lambda: next(walls))
        monkeypatch.setattr(ab.resource, "getrusage", lambda who: resource.struct_rusage(
            next(usage) + (0,) * 14) if who == resource.RUSAGE_CHILDREN else None)
        rev = ab.Revision(clock, "0" * 40, tree, tmp_path / f"{clock}-cache", None, True, clock=clock)
        res, seconds[clock] = rev.run(["--seed", "1"])
        monkeypatch.undo()
        assert res == {"sim_time": 1.0}
    assert seconds == {"wall": 10.0, "cpu": 1.75}
