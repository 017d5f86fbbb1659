"""A closed stdout (``| head -1``) ends every command quietly, as it ends a Unix tool (issue 33).

Each command runs with its stdout a pipe whose reader is already closed, so its first
write to stdout fails (EPIPE) whatever the timing, with Python's stdout buffered (the
failure comes at the last flush) and unbuffered (``PYTHONUNBUFFERED``: it comes at the
first print, inside ``main``): no traceback, no error line on stderr, exit status 141
(128 + SIGPIPE, :data:`repatt_ros.common.cli.CLOSED_STDOUT_STATUS`), or 0 for ``--help``
unbuffered (argparse drops a help text it cannot write).  A broken pipe that is not
stdout's stays an error.
"""
from __future__ import annotations

import os
import subprocess
import sys

import pytest

from repatt_ros.common.cli import CLOSED_STDOUT_STATUS, quiet_closed_stdout, stdout_closed

EXPERIMENTS = "repatt_ros.tools.experiments.cli"
COMMANDS = {
    "repatt-experiments list": [EXPERIMENTS, "list"],
    "repatt-experiments --help": [EXPERIMENTS, "--help"],
    "repatt-experiments command": [EXPERIMENTS, "command", "exp1_idealised", "--cell",
                                   "distribution=uniform|algorithm=rep_att", "--rep", "1"],
    "repatt-sim --help": ["sim_world.cli", "--help"],
    "repatt-replay --help": ["repatt_ros.tools.replay.cli", "--help"],
    "repatt-mic --help": ["repatt_ros.tools.mic_cli", "--help"],
    "repatt-fit-sound --help": ["repatt_ros.tools.sound_fit.cli", "--help"],
}


def run_into_closed_pipe(args, code=None, buffered=True):
    """(exit status, stderr) of ``python -m ARGS`` (or ``-c CODE``) writing into a pipe nobody reads."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    if not buffered:
        env["PYTHONUNBUFFERED"] = "1"
    r, w = os.pipe()
    os.close(r)
    try:
        cmd = [sys.executable, "-c", code] if code else [sys.executable, "-m", *args]
        proc = subprocess.run(cmd, stdout=w, stderr=subprocess.PIPE, text=True, timeout=120, env=env)
    finally:
        os.close(w)
    return proc.returncode, proc.stderr


@pytest.mark.parametrize("buffered", [True, False], ids=["buffered", "unbuffered"])
@pytest.mark.parametrize("name", COMMANDS)
def test_a_closed_stdout_ends_the_command_quietly(name, buffered):
    code, err = run_into_closed_pipe(COMMANDS[name], buffered=buffered)
    assert err == ""
    if buffered or "--help" not in name:
        assert code == CLOSED_STDOUT_STATUS == 141
    else:
        assert code in (0, 141)


def test_the_commands_still_print_into_an_open_pipe():
    proc = subprocess.run([sys.executable, "-m", EXPERIMENTS, "list"], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0 and proc.stderr == ""
    assert "exp1_idealised" in proc.stdout


def test_output_written_inside_main_is_caught_as_well_as_the_last_flush():
    # more than a pipe buffer's worth: the write fails inside main, in a handler catching OSError
    code = ("import sys\n"
            "from repatt_ros.common.cli import quiet_closed_stdout, stdout_closed\n"
            "@quiet_closed_stdout\n"
            "def main():\n"
            "    try:\n"
            "        for _ in range(10000):\n"
            "            print('x' * 100)\n"
            "    except OSError as exc:\n"
            "        if stdout_closed(exc):\n"
            "            raise\n"
            "        sys.stderr.write('not reached\\n')\n"
            "        return 2\n"
            "    return 0\n"
            "sys.exit(main())\n")
    for buffered in (True, False):
        assert run_into_closed_pipe(None, code=code, buffered=buffered) == (141, "")


def test_another_broken_pipe_is_still_an_error():
    # a child's stdin closed under us: a BrokenPipeError that is not stdout's propagates
    code = ("import subprocess, sys\n"
            "from repatt_ros.common.cli import quiet_closed_stdout\n"
            "@quiet_closed_stdout\n"
            "def main():\n"
            "    child = subprocess.Popen([sys.executable, '-c', 'pass'], stdin=subprocess.PIPE)\n"
            "    child.wait()\n"
            "    child.stdin.write(b'x' * 1000000)\n"
            "    child.stdin.flush()\n"
            "    return 0\n"
            "sys.exit(main())\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1 and "BrokenPipeError" in proc.stderr


def test_stdout_closed_is_false_for_an_open_stdout_and_other_errors(capsys):
    assert not stdout_closed(BrokenPipeError())            # captured: no file descriptor
    assert not stdout_closed(OSError("disk full"))
    calls = []

    @quiet_closed_stdout
    def main(argv=None):
        calls.append(argv)
        print("hello")
        return 3
    assert main(["a"]) == 3 and calls == [["a"]]
    assert capsys.readouterr().out == "hello\n"
