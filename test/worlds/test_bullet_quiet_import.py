"""Native banners stay off the terminal (issue 33): importing the pybullet world prints nothing.

pybullet prints ``pybullet build time: ...`` from C when it is imported; every command
that loads the world printed it (``world_node --help`` too).  ``sim_world.bullet`` imports
it through :func:`sim_world.bullet.quiet_import` (file descriptors 1 and 2 on /dev/null
around the import, restored after it, also when it fails).  Each check runs in a fresh
interpreter, its stdout and stderr pipes (C's stdio buffers a pipe until exit), with
Python's stdout buffered and unbuffered.
"""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

pytest.importorskip("pybullet")

BUFFERING = pytest.mark.parametrize("buffered", [True, False], ids=["buffered", "unbuffered"])


def run(code: str, buffered: bool, path=None) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    if not buffered:
        env["PYTHONUNBUFFERED"] = "1"
    if path is not None:
        env["PYTHONPATH"] = os.pathsep.join([str(path), env.get("PYTHONPATH", "")])
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                          timeout=120, env=env)


@BUFFERING
def test_importing_the_world_prints_nothing(buffered):
    proc = run("import sim_world.bullet.world", buffered)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == "" and "build time" not in proc.stderr and proc.stderr == ""


@BUFFERING
def test_stdout_and_stderr_work_after_the_import(buffered):
    proc = run("""
        import sys
        print("before")
        import sim_world.bullet.world
        import pybullet                       # already loaded, quietly: no second banner
        print("after")
        sys.stderr.write("on stderr\\n")
        """, buffered)
    assert (proc.returncode, proc.stdout, proc.stderr) == (0, "before\nafter\n", "on stderr\n")


@BUFFERING
def test_what_a_module_prints_at_import_from_python_and_c_is_dropped(tmp_path, buffered):
    (tmp_path / "noisy_native.py").write_text(textwrap.dedent("""
        import ctypes, os, sys
        print("python banner")
        sys.stderr.write("python stderr banner\\n")
        ctypes.CDLL(None).printf(b"C banner\\n")      # C stdio: buffered when stdout is a pipe
        os.write(2, b"fd 2 banner\\n")
        VALUE = 42
        """))
    proc = run("""
        from sim_world.bullet import quiet_import
        print(quiet_import("noisy_native").VALUE)
        """, buffered, path=tmp_path)
    assert (proc.returncode, proc.stdout, proc.stderr) == (0, "42\n", "")


@BUFFERING
def test_the_descriptors_are_restored_when_the_import_fails(tmp_path, buffered):
    (tmp_path / "broken_native.py").write_text('print("half way")\nraise RuntimeError("no library")\n')
    proc = run("""
        import sys
        from sim_world.bullet import quiet_import
        try:
            quiet_import("broken_native")
        except RuntimeError as exc:
            print(f"restored: {exc}")
            sys.stderr.write("stderr restored\\n")
        try:
            quiet_import("no_such_module_anywhere")
        except ModuleNotFoundError:
            print("restored again")
        """, buffered, path=tmp_path)
    assert (proc.returncode, proc.stdout, proc.stderr) == (
        0, "restored: no library\nrestored again\n", "stderr restored\n")
