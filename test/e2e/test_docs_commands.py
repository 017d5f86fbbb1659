r"""Docs that run (issue 33): every shell command of README.md and docs/*.md, run here or marked.

**What is a command.** Every fenced block tagged ``sh`` (or ``bash``, ``shell``, ``console``)
of the pages is read line by line: a line ending in ``\`` goes on on the next one, a ``#``
outside quotes (at the start or after a blank) starts a comment; every other line is one
command.  A fence without a language tag is refused (a page says whether a block is shell).

**The markers**, written in the page in a command's comment (or in a comment line of their
own, which then holds for every later command of its block), say how it runs here:

``[small: ARGS]``   a long job: run with ARGS appended, the smallest options its page names
``[help]``          needs a cluster, a robot or hours: ``PROG [VERB] --help`` runs instead,
                    and each ``--flag`` of the command must be in that help
``[dry-run]``       ``make -n TARGET`` (in the repository: it only prints), or the command
                    with ``--dry-run`` appended
``[skip: WHY]``     not run here: apt, sudo, git clone, rosdep and colcon on the robot,
                    ``ros2 run`` of a robot's nodes, a shell of the robot (WHY is required)
``[exit 0 or 1]``   the exit statuses the page allows (default: 0 only)

A command without a marker runs as written and must exit 0.  ``[--workers K]`` in a command
is a synopsis's optional part and is left out.

**How they run.**  The commands of one page run in order in one temporary working
directory (so ``--record run.mcap`` then ``repatt-replay check run.mcap`` works), through
``bash -c``, with the venv's ``bin`` first on ``PATH``, DDS on loopback and this test's
``ROS_DOMAIN_ID``; a relative ``scripts/``, ``bench/`` or ``examples/`` is the repository's (symlinked),
``make`` runs in the repository but only as ``make -n``, and every output lands in the
temporary directory: nothing is written into the repository.  An assignment line
(``LOG=...``) holds for the later commands of its block.  ``repatt-experiments plan
c5_platforms --platform ros``, given with the same words by two pages, runs once
(:data:`ONCE`: its two ROS calibration runs take half a minute; it reads and writes nothing
of its directory).  The inputs a page names are made first
(:data:`FIXTURES`: a two-tone WAV, synthetic approach logs, a rehearsal's log, copies of
committed tables); where a page says what a command writes or prints, that is checked
(:data:`EXPECT`; README's ``--json`` key list against a real ``repatt-sim --json``).

**The other tests.**  Every command of every page is run or marked, and a command of a
program that changes the machine or needs a robot (sudo, apt, ros2, ...) must be skipped;
the parser finds at least :data:`MIN_COMMANDS` commands and the known ones, and reads a
made-up page as it should (so a broken parser cannot pass); every fixture and expectation
matches a command of its page.  The prose's inline mentions (```repatt-replay render LOG
--out run.mp4```) name verbs and flags the programs have.  README's option lists are the
schema's.

**Time.**  104 s for the file on the project's 2-core machine (2026-12-24; 214-251 s with
other work beside it, load average 4-7), most of it the ROS runs (``repatt-swarm`` five
times, the exp 5 sweep's two ROS runs, the plan's two calibration runs, the Turtlebot2
rehearsal twice).  So it runs in the plain suite (``make test`` = ``pytest -q test``,
marker ``e2e`` of its folder) and needs no marker of its own: a doc that stops running is
caught by the runs nobody skips.  Nothing here depends on timing: the timeouts are only
guards.
"""
from __future__ import annotations

import csv
from dataclasses import dataclass, field
import json
import math
import os
from pathlib import Path
import re
import shlex
import shutil
import subprocess
import sys

import pytest

ROOT = Path(__file__).resolve().parents[2]
PAGES = ["README.md"] + sorted(f"docs/{p.name}" for p in (ROOT / "docs").glob("*.md"))
SHELL_TAGS = {"sh", "bash", "shell", "console"}
BIN = Path(sys.executable).parent
#: the fewest commands the parser must find in all pages (61 when this was written)
MIN_COMMANDS = 60
#: programs that change the machine, need a robot's ROS or a cluster: a command of one of
#: them must be marked [skip: WHY] (ros2, source: a robot's ROS install; make: [dry-run])
NEVER_RUN = {"sudo", "apt", "apt-get", "rosdep", "colcon", "git", "pip", "cd", "mkdir", "source",
             "ros2", "timeout", "dask", "cp", "export", "rm"}
TIMEOUT = 600          # s, a guard only: no command here comes near it
MARKER = re.compile(r"\[(small|help|dry-run|skip|exit)\b:?\s*([^\]]*)\]")
ASSIGNMENT = re.compile(r"(?:export\s+)?(?:\w+=\S*\s*)+")
SYNOPSIS = re.compile(r"\s+\[-[^\]]*\](?:\s+\[-[^\]]*\])*")

# ---------------------------------------------------------------- the parser


@dataclass
class Command:
    """One command of a page's shell block."""

    page: str
    line: int                     # its first line in the page (1-based)
    block: int                    # its block's index in the page
    text: str                     # continuation lines joined, comment removed, blanks single
    comment: str = ""             # its trailing comment, "" without
    markers: dict = field(default_factory=dict)   # kind -> argument ("" for help, dry-run)

    def __str__(self):
        return f"{self.page}:{self.line}: {self.text}"


def split_comment(line: str) -> tuple[str, str]:
    """Return (code, comment) of one shell line: ``#`` outside quotes, at the start or after a blank."""
    quote = None
    for i, ch in enumerate(line):
        if quote:
            if ch == quote:
                quote = None
        elif ch in "'\"":
            quote = ch
        elif ch == "#" and (i == 0 or line[i - 1].isspace()):
            return line[:i], line[i + 1:].strip()
    return line, ""


def markers_of(comment: str) -> dict:
    return {m.group(1): m.group(2).strip() for m in MARKER.finditer(comment)}


def shell_blocks(text: str, page: str = "page") -> list[tuple[int, list[tuple[int, str]]]]:
    """Return [(first line, [(line number, line), ...]), ...] of the page's shell blocks.

    A fence without a language tag raises ValueError.
    """
    blocks, current, fence = [], None, None
    for n, line in enumerate(text.splitlines(), 1):
        m = re.match(r"^\s*(`{3,}|~{3,})\s*([\w+-]*)", line)
        if fence is None and m:
            if not m.group(2):
                raise ValueError(f"{page}:{n}: a code fence without a language tag")
            fence, current = m.group(1), ((n, []) if m.group(2) in SHELL_TAGS else None)
        elif fence is not None and line.strip() == fence:
            if current is not None:
                blocks.append(current)
            fence = current = None
        elif current is not None:
            current[1].append((n, line))
    if fence is not None:
        raise ValueError(f"{page}: a code fence that is never closed")
    return blocks


def parse_page(text: str, page: str = "page") -> list[Command]:
    """Return the commands of the page's shell blocks, in order, with their markers."""
    out = []
    for b, (_, lines) in enumerate(shell_blocks(text, page)):
        held = {}                 # markers of a comment line of their own: the rest of the block
        pending, start = [], None
        for n, line in lines:
            code, comment = split_comment(line)
            if not pending and not code.strip():
                held.update(markers_of(comment))
                continue
            if not pending:
                start = n
            if code.rstrip().endswith("\\"):
                pending.append(code.rstrip()[:-1])
                continue
            pending.append(code)
            joined = " ".join(" ".join(pending).split())
            out.append(Command(page, start, b, joined, comment, {**held, **markers_of(comment)}))
            pending = []
        if pending:
            raise ValueError(f"{page}:{start}: a continued line ends the block")
    return out


def read_page(page: str) -> list[Command]:
    return parse_page((ROOT / page).read_text(), page)


def all_commands() -> list[Command]:
    return [c for page in PAGES for c in read_page(page)]


def program(words: list[str]) -> list[str]:
    """Return the words naming the program: ``python scripts/x.py``, ``python -m mod`` or the first."""
    if words[0] in ("python", "python3") and len(words) > 1:
        return words[:3] if words[1] == "-m" else words[:2]
    return words[:1]


# ---------------------------------------------------------------- help texts


_HELP: dict[tuple, str] = {}


def help_text(prog: list[str], cwd=None) -> str:
    """``PROG --help`` (stdout), once per program."""
    key = tuple(prog)
    if key not in _HELP:
        proc = subprocess.run(["bash", "-c", shlex.join([*prog, "--help"])], cwd=cwd or ROOT,
                              env=environment(), capture_output=True, text=True, timeout=TIMEOUT)
        assert proc.returncode == 0, (shlex.join(prog), proc.returncode, proc.stderr[-800:])
        _HELP[key] = proc.stdout
    return _HELP[key]


def verbs(prog: list[str]) -> list[str]:
    """Return the subcommands of ``prog`` (as its help lists them under its positionals), [] without."""
    m = re.search(r"^positional arguments:\n(.*?)(?:\n\n|\Z)", help_text(prog), re.M | re.S)
    return re.findall(r"^ {4}([\w-]+)(?: |$)", m.group(1), re.M) if m else []


def help_form(words: list[str]) -> tuple[list[str], list[str]]:
    """Return (``PROG [VERB]``, the command's --flags) of a command's words."""
    prog = program(words)
    rest = words[len(prog):]
    if rest and rest[0] in verbs(prog):
        prog = prog + rest[:1]
    flags = [w.split("=")[0] for w in words if re.match(r"--[\w-]+", w)]
    return prog, flags


# ---------------------------------------------------------------- running


def environment() -> dict:
    env = dict(os.environ)
    env["PATH"] = f"{BIN}{os.pathsep}{env.get('PATH', '')}"
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["ROS_DOMAIN_ID"] = os.environ["ROS_DOMAIN_ID"]
    env["MPLBACKEND"] = "Agg"
    return env


def run_form(cmd: Command) -> tuple[str | None, Path | None]:
    """Return (the bash line that runs ``cmd`` here, the working directory it needs or None).

    None for a skipped command (and for an assignment, which holds for the later ones).
    """
    m = cmd.markers
    text = SYNOPSIS.sub("", cmd.text)
    if "skip" in m or ASSIGNMENT.fullmatch(text):
        return None, None
    words = shlex.split(text)
    if "dry-run" in m:
        if words[0] == "make":
            return shlex.join(["make", "-n", *words[1:]]), ROOT
        return f"{text} --dry-run", None
    if "help" in m:
        prog, _ = help_form(words)
        return shlex.join([*prog, "--help"]), None
    if "small" in m:
        return f"{text} {m['small']}", None
    return text, None


def allowed_exits(cmd: Command) -> set[int]:
    return {int(x) for x in re.findall(r"\d+", cmd.markers.get("exit", "0"))}


#: the commands two pages give with the same words that run once (their first result serves both);
#: neither reads nor writes its working directory
ONCE = {"repatt-experiments plan c5_platforms --platform ros"}
_DONE: dict[str, subprocess.CompletedProcess] = {}


def run_page(page: str, cwd: Path) -> list[str]:
    """Run the page's commands in order in ``cwd``; return the failures, one text each."""
    for link in ("scripts", "bench", "examples"):
        (cwd / link).symlink_to(ROOT / link)
    for path, make in FIXTURES.get(page, {}).items():
        make(cwd)
    failures = []
    assignments: dict[int, list[str]] = {}
    for cmd in read_page(page):
        if "skip" not in cmd.markers and ASSIGNMENT.fullmatch(cmd.text):
            assignments.setdefault(cmd.block, []).append(cmd.text)
        form, where = run_form(cmd)
        if form is None:
            continue
        script = "\n".join([*assignments.get(cmd.block, []), form])
        proc = _DONE.get(script)
        if proc is None:
            proc = subprocess.run(["bash", "-c", script], cwd=where or cwd, env=environment(),
                                  capture_output=True, text=True, timeout=TIMEOUT)
        if proc.returncode not in allowed_exits(cmd):
            failures.append(f"{cmd}\n  ran: {form}\n  exit {proc.returncode}\n  stderr: "
                            f"{proc.stderr[-1500:]}\n  stdout: {proc.stdout[-500:]}")
            continue
        if proc.returncode == 0 and form in ONCE:
            _DONE[script] = proc
        try:
            if "help" in cmd.markers:
                _, flags = help_form(shlex.split(SYNOPSIS.sub("", cmd.text)))
                missing = [f for f in flags if not re.search(re.escape(f) + r"(?![\w-])", proc.stdout)]
                assert not missing, f"not in {form}: {missing}"
            for check in expectations_of(cmd):
                check(cwd, proc)
        except AssertionError as exc:
            failures.append(f"{cmd}\n  ran: {form}\n  check failed: {exc}")
    return failures


# ---------------------------------------------------------------- fixtures: the inputs a page names


def _wav(name):
    def make(cwd):
        from helpers import RATE, two_tone_signal
        from repatt_ros.core.mic_analysis import write_wav
        write_wav(cwd / name, two_tone_signal(), RATE)
    return make


PAPER_SOUND = {"a0": 140.5193, "alpha": 0.1193, "ae": 48.1824, "noise": 0.06}


def _approach_csvs(folder):
    def make(cwd):
        from repatt_ros.tools.sound_fit import fit as sf
        (cwd / folder).mkdir(parents=True)
        for seed in (1, 2):
            sf.write_csv(sf.synthesize(**PAPER_SOUND, runs=2, seed=seed, start_distance=8.0),
                         cwd / folder / f"approach_{seed}.csv")
    return make


def _approach_mcaps(pattern, source=(15.0, 0.0), ns="/robot_0"):
    """Approaches to a speaker 15 m ahead, one MCAP each: odom and mic/intensity at 40 Hz."""
    def make(cwd):
        from nav_msgs.msg import Odometry
        from std_msgs.msg import Float32
        from repatt_ros.tools.mcap.log import McapRecorder
        from repatt_ros.tools.sound_fit import fit as sf
        log = sf.synthesize(**PAPER_SOUND, runs=3, seed=7, start_distance=15.0)
        for r in range(3):
            path = cwd / pattern.replace("*", str(r + 1), 1).replace("*", "approach")
            path.parent.mkdir(parents=True)
            m = log.run == r
            with McapRecorder(path) as rec:
                for t, d, a in zip(log.time[m], log.distance[m], log.intensity[m]):
                    stamp = 1_000_000_000 + int(round(t * 1e9))
                    od = Odometry()
                    od.pose.pose.position.x = source[0] - d * math.cos(0.0)
                    od.pose.pose.position.y = source[1]
                    rec.write(f"{ns}/odom", od, stamp)
                    rec.write(f"{ns}/mic/intensity", Float32(data=float(a)), stamp)
    return make


def _copy(rel, files=("results.csv",)):
    """Copy committed tables (the files a command reads, not what it writes)."""
    def make(cwd):
        for name in files:
            (cwd / rel / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy(ROOT / rel / name, cwd / rel / name)
    return make


def _rehearsal_log(out, log_name):
    """Make a real run's log and parameter file by a 3 s rehearsal (the log named as ros2 bag names it).

    A rehearsal's log holds the controller's every step, so the page's ``repatt-replay
    check`` of it must say "identical" (:data:`EXPECT`), though a real robot's may differ.
    """
    def make(cwd):
        proc = subprocess.run([str(BIN / "repatt-turtlebot2"), "--sim", "--duration", "3", "--seed", "1",
                               "--out", out], cwd=cwd, env=environment(), capture_output=True,
                              text=True, timeout=TIMEOUT)
        assert proc.returncode == 0, proc.stderr[-1500:]
        (cwd / out / "run.mcap").rename(cwd / out / log_name)
    return make


#: page -> {the words of the page that name an input: the function making it in the page's directory}
FIXTURES = {
    "README.md": {
        "recording.wav": _wav("recording.wav"),
        "recordings/": _approach_csvs("recordings"),
        "repatt-experiments report exp1_idealised": _copy("reports/exp1_idealised"),
    },
    "docs/experiments.md": {
        "reports/exp5_source_localisation": _copy("reports/exp5_source_localisation"),
        "reports/agreement/old_script/results.csv": _copy("reports/agreement",
                                                          ("results.csv", "old_script/results.csv")),
    },
    "docs/real_robot.md": {
        "runs/real/exp5_rep_att_s1/exp5_rep_att_s1_0.mcap": _rehearsal_log("runs/real/exp5_rep_att_s1",
                                                                           "exp5_rep_att_s1_0.mcap"),
        "runs/real/approach_*/*.mcap": _approach_mcaps("runs/real/approach_*/*.mcap"),
    },
}

# ---------------------------------------------------------------- what a page says a command writes or prints


def readme_json_keys() -> list[str]:
    """Return the keys README's flag table lists for ``repatt-sim --json``, in its order."""
    row = re.search(r"^\| `--json` \| (.*) \|$", (ROOT / "README.md").read_text(), re.M).group(1)
    return re.findall(r"`(\w+)`", row)


def sim_json(cwd, proc):
    out = json.loads(proc.stdout)
    assert list(out) == readme_json_keys(), f"README: {readme_json_keys()}; repatt-sim --json: {list(out)}"


def files(*names):
    def check(cwd, proc):
        missing = [n for n in names if not list(cwd.glob(n))]
        assert not missing, f"not written: {missing}"
    return check


def prints(*words):
    def check(cwd, proc):
        missing = [w for w in words if w not in proc.stdout]
        assert not missing, f"not printed: {missing}"
    return check


def json_keys(*keys):
    """Check that stdout is one JSON object with ``keys`` (``a.b``: key b of the object under a)."""
    def check(cwd, proc):
        out = json.loads(proc.stdout)
        missing = []
        for key in keys:
            node = out
            for part in key.split("."):
                node = node.get(part, missing) if isinstance(node, dict) else missing
            if node is missing:
                missing.append(key)
        assert not missing, f"--json lacks {missing}"
    return check


def rows(path, n, **values):
    def check(cwd, proc):
        with open(cwd / path, newline="") as f:
            table = list(csv.DictReader(f))
        assert len(table) == n, f"{path}: {len(table)} rows, not {n}"
        for key, value in values.items():
            assert {r[key] for r in table} == {value}, f"{path}: {key} not all {value}"
    return check


def experiments_listed(cwd, proc):
    names = {p.stem for p in (ROOT / "config" / "experiments").glob("*.yaml")}
    missing = [n for n in names if n not in proc.stdout.split()]
    assert not missing, f"not listed: {missing}"


def all_ten(cwd, proc):
    """``make -n experiments`` runs ten experiments (README: "all ten")."""
    loops = re.findall(r"for (\w+) in ([\w ]+); do[\s\\]*\S*repatt-experiments run \$\1", proc.stdout)
    assert len(loops) == 1, proc.stdout
    names = loops[0][1].split()
    assert len(set(names)) == 10 and all((ROOT / "config/experiments" / f"{n}.yaml").is_file()
                                         for n in names), names


def recomputes_the_row(cwd, proc):
    """Check that the printed repatt-sim line gives the committed row's T90 (it 'recomputes that row')."""
    line = proc.stdout.strip()
    assert line.startswith("repatt-sim ") and "\n" not in line, line
    out = subprocess.run(["bash", "-c", line], cwd=cwd, env=environment(), capture_output=True,
                         text=True, timeout=TIMEOUT)
    assert out.returncode == 0, out.stderr[-800:]
    with open(ROOT / "reports/exp1_idealised/results.csv", newline="") as f:
        row = next(r for r in csv.DictReader(f)
                   if r["cell"] == "distribution=uniform|algorithm=rep_att" and r["rep"] == "3")
    assert json.loads(out.stdout)["t90"] == float(row["t90"])


def committed_table(committed):
    """Check that the table written is the committed file's (which adds a title and the command)."""
    def check(cwd, proc):
        written = (cwd / committed).read_text()
        table = [ln for ln in written.splitlines() if ln.startswith("|")]
        assert table and "\n".join(table) in (ROOT / committed).read_text(), written
    return check


#: (page, regular expression searched in the command's text, check(cwd, CompletedProcess))
EXPECT = [
    ("README.md", r"^make run$", prints("repatt-swarm --scenario paper --out runs/latest")),
    ("README.md", r"^make test$", prints("pytest -q test")),
    ("README.md", r"--comm ideal --seed 1$", prints("T90")),
    ("README.md", r"--queue 40 --json$", sim_json),
    ("README.md", r"--world-size 100 --json$", sim_json),
    ("README.md", r"^repatt-sim --snapshots 10,90,200 --out runs/snap",
     files("runs/snap/snapshot_10s.png", "runs/snap/snapshot_90s.png", "runs/snap/snapshot_200s.png")),
    ("README.md", r"^repatt-experiments list$", experiments_listed),
    ("README.md", r"^repatt-experiments run exp1_idealised$", rows("runs/exp1/results.csv", 30)),
    ("README.md", r"^repatt-experiments plan c5_platforms --platform ros$",
     prints("runs", "simulated", "wall")),
    ("README.md", r"^repatt-experiments report exp1_idealised$",
     files("reports/exp1_idealised/REPORT.md", "reports/exp1_idealised/*.png",
           "reports/exp1_idealised/*.svg", "reports/exp1_idealised/cell_stats.csv")),
    ("README.md", r"^repatt-experiments command exp1_idealised", recomputes_the_row),
    ("README.md", r"^make experiments$", all_ten),
    ("README.md", r"^repatt-swarm --scenario paper --out runs/latest$",
     files("runs/latest/run.mcap", "runs/latest/summary.json", "runs/latest/snapshot.png")),
    ("README.md", r"--record run.mcap --json$", json_keys("t90", "delivered", "seed")),
    ("README.md", r"--record run.mcap --json$", files("run.mcap")),
    ("README.md", r"^repatt-replay check run.mcap$", prints("decisions identical to the recording")),
    ("README.md", r"^repatt-mic analyse recording.wav --json$", json_keys("readings", "summary.mean_rms")),
    ("README.md", r"^repatt-fit-sound recordings/ --json$", json_keys("a0", "alpha", "ae", "noise_ratio")),
    ("README.md", r"^repatt-turtlebot2 --sim",
     files("runs/turtlebot2-*/run.mcap", "runs/turtlebot2-*/summary.json")),
    ("docs/experiments.md", r"^repatt-experiments run exp5_source_localisation --platform ros",
     rows("reports/exp5_ros/results.csv", 2, platform="ros")),
    ("docs/experiments.md", r"^repatt-experiments report exp5_source_localisation --platform ros",
     files("reports/exp5_ros/REPORT.md")),
    ("docs/experiments.md", r"compare_reruns.py reports/agreement/",
     committed_table("reports/agreement/compare_old_new.md")),
    ("docs/real_robot.md", r"^repatt-replay summary", prints("messages on")),
    # the page allows exit 1 for a real robot's log; its fixture is a rehearsal's, which the
    # page says re-runs identically from its first step (issue 33): exit 0 and "identical"
    ("docs/real_robot.md", r"^repatt-replay check \$LOG --robot 0 --no-lockstep",
     prints("decisions identical to the recording")),
    ("docs/real_robot.md", r"^repatt-replay render", files("runs/real/exp5_rep_att_s1/run.mp4")),
    ("docs/real_robot.md", r"^repatt-fit-sound runs/real/approach", files("fit.png", "sound.yaml")),
    ("docs/ros.md", r"--out runs/swarm$",
     files("runs/swarm/run.mcap", "runs/swarm/summary.json", "runs/swarm/snapshot.png")),
    ("docs/ros.md", r"--processes --json$", json_keys("t90", "robots")),
    # experiment 5 (no targets): its line speaks of bands, not of T90 or censoring (issue 33)
    ("docs/ros.md", r"--variant selective_attraction .*--time-cap 1000$",
     prints("s simulated, time per distance band from the source: < 0.5 m ")),
]


def expectations_of(cmd: Command):
    return [check for page, pattern, check in EXPECT if page == cmd.page and re.search(pattern, cmd.text)]


# ---------------------------------------------------------------- the tests


@pytest.mark.parametrize("page", [p for p in PAGES if read_page(p)])
def test_every_command_of_the_page_runs(page, tmp_path):
    failures = run_page(page, tmp_path)
    assert not failures, f"{len(failures)} command(s) of {page} failed:\n\n" + "\n\n".join(failures)


def test_every_command_is_run_or_marked():
    commands = all_commands()
    assert len(commands) >= MIN_COMMANDS, f"the parser found only {len(commands)} commands"
    bad = []
    for cmd in commands:
        words = shlex.split(SYNOPSIS.sub("", cmd.text))
        unknown = set(cmd.markers) - {"small", "help", "dry-run", "skip", "exit"}
        if "skip" in cmd.markers:
            if not cmd.markers["skip"]:
                bad.append(f"{cmd}: [skip: WHY] needs its reason")
            continue
        if ASSIGNMENT.fullmatch(cmd.text):
            continue
        if unknown or len({"small", "help", "dry-run"} & set(cmd.markers)) > 1:
            bad.append(f"{cmd}: markers {sorted(cmd.markers)}")
        if words[0] == "make" and "dry-run" not in cmd.markers:
            bad.append(f"{cmd}: make runs in the repository: mark it [dry-run] or [skip: WHY]")
        elif words[0] in NEVER_RUN or "~" in cmd.text:
            bad.append(f"{cmd}: {words[0]} is not run here: mark it [skip: WHY]")
        elif "small" in cmd.markers and not cmd.markers["small"]:
            bad.append(f"{cmd}: [small: ARGS] needs its arguments")
        elif not (shutil.which(words[0], path=str(BIN)) or shutil.which(words[0])):
            bad.append(f"{cmd}: no program {words[0]} here")
    assert not bad, "\n".join(bad)
    texts = {c.text for c in commands}
    for known in ("repatt-sim --variant rep_att --comm noisy_sound --queue 40 --json",
                  "repatt-replay check run.mcap",
                  "sudo usermod -aG dialout $USER"):
        assert known in texts, known


def test_every_fixture_and_expectation_has_its_command():
    for page, inputs in FIXTURES.items():
        text = (ROOT / page).read_text()
        for path in inputs:
            assert path in text, f"{page} names no {path}: a stale fixture"
    commands = all_commands()
    for page, pattern, _ in EXPECT:
        hits = [c for c in commands if c.page == page and re.search(pattern, c.text)]
        assert len(hits) == 1, f"{page} {pattern!r}: {len(hits)} commands ({[str(c) for c in hits]})"


def test_the_parser_reads_a_page_as_written():
    page = "\n".join([
        "text `inline` text", "", "```sh", "# a comment line: nothing to run",
        "tool one --x 1          # says what it does [small: --n 2]",
        "tool two \\", "    --y 'a # not a comment' \"b\"   # [exit 0 or 1]",
        "# [help] from here on", "tool three --z", "V=1", "tool four $V  # [skip: a robot]",
        "tool five [--workers K] [--json]", "```", "", "```yaml", "key: 1", "```"])
    got = [(c.line, c.block, c.text, c.markers) for c in parse_page(page)]
    assert got == [
        (5, 0, "tool one --x 1", {"small": "--n 2"}),
        (6, 0, "tool two --y 'a # not a comment' \"b\"", {"exit": "0 or 1"}),
        (9, 0, "tool three --z", {"help": ""}),
        (10, 0, "V=1", {"help": ""}),
        (11, 0, "tool four $V", {"help": "", "skip": "a robot"}),
        (12, 0, "tool five [--workers K] [--json]", {"help": ""}),
    ]
    assert SYNOPSIS.sub("", got[-1][2]) == "tool five"
    assert allowed_exits(parse_page(page)[1]) == {0, 1}
    with pytest.raises(ValueError, match="without a language tag"):
        parse_page("```\nls\n```\n")


# ---------------------------------------------------------------- inline mentions in the prose


def inline_mentions(text: str) -> list[str]:
    """Return the inline code spans of a page's prose (fenced blocks left out) that start with a program."""
    prose, fence = [], None
    for line in text.splitlines():
        m = re.match(r"^\s*(`{3,}|~{3,})", line)
        if fence is None and m:
            fence = m.group(1)
        elif fence is not None and line.strip() == fence:
            fence = None
        elif fence is None:
            prose.append(line)
    spans = [" ".join(m.group(2).split()) for m in re.finditer(r"(`+)(.+?)\1", "\n".join(prose), re.S)]
    start = re.compile(r"(repatt-[\w-]+|python (scripts|bench)/\w+\.py|python -m [\w.]+)( |$)")
    return [s for s in spans if start.match(s)]


def _argparse_program(prog: list[str]) -> bool:
    """Return True for a program whose --help only prints (a console script, or a script with argparse)."""
    if prog[0].startswith("repatt-"):
        return shutil.which(prog[0], path=str(BIN)) is not None
    path = ROOT / (prog[1] if prog[1] != "-m" else prog[2].replace(".", "/") + ".py")
    return path.is_file() and "add_argument" in path.read_text()


def inline_problems(text: str, page: str = "page") -> list[str]:
    """Return what is wrong with the page's inline mentions: a verb or a flag its program lacks."""
    bad = []
    for span in inline_mentions(text):
        try:
            words = shlex.split(span)
        except ValueError:
            words = span.split()
        prog = program(words)
        if not _argparse_program(prog):
            continue
        rest = [w for w in words[len(prog):] if w != "..."]
        known = verbs(prog)
        if known and rest and re.fullmatch(r"[a-z]+", rest[0]):
            if rest[0] not in known:
                bad.append(f"{page}: `{span}`: no verb {rest[0]} (verbs: {', '.join(known)})")
                continue
            texts = [help_text(prog + rest[:1])]
        else:
            texts = [help_text(prog)] + [help_text(prog + [v]) for v in known]
        for flag in sorted({w.split("=")[0].rstrip(",.;:)") for w in rest if re.match(r"--[\w-]+", w)}):
            if not any(re.search(re.escape(flag) + r"(?![\w-])", t) for t in texts):
                bad.append(f"{page}: `{span}`: no flag {flag}")
    return bad


def test_inline_mentions_name_real_verbs_and_flags():
    bad = [problem for page in PAGES for problem in inline_problems((ROOT / page).read_text(), page)]
    assert not bad, "\n".join(bad)
    # what it was written for: two mentions of issue 33 (and a fenced command, left alone)
    made_up = ("`repatt-replay --video` and `repatt-mic --file x.wav --json`, `repatt-mic analyse x.wav "
               "--json`, `repatt-replay show LOG`\n```sh\nrepatt-replay --video\n```\n")
    assert inline_problems(made_up) == ["page: `repatt-replay --video`: no flag --video",
                                        "page: `repatt-mic --file x.wav --json`: no flag --file",
                                        "page: `repatt-replay show LOG`: no verb show "
                                        "(verbs: play, check, render, summary)"]


# ---------------------------------------------------------------- README's lists against the schema


def test_readme_option_lists_are_the_schema_s():
    from repatt_ros.core.params import SCHEMA
    readme = (ROOT / "README.md").read_text()
    prose = " ".join(readme.split())         # a code span may go on on the next line
    by_key = {key: spec for section in SCHEMA.values() for key, spec in section.items()}
    lists = re.findall(r"`(\w+): (\w+(?: \| \w+)+)`", prose)
    assert {k for k, _ in lists} >= {"homing_rule", "combine", "filter", "sound_model"}, lists
    for key, values in lists:
        assert tuple(values.split(" | ")) == by_key[key].choices, f"README's {key}: {values}"
    flags = {"distribution": "world", "variant": "controller", "comm": "signal"}
    for flag, section in flags.items():
        row = re.search(rf"^\| `--{flag}` \| (.*) \|$", readme, re.M).group(1)
        assert tuple(re.findall(r"`(\w+)`", row)) == SCHEMA[section][flag].choices, f"README's --{flag}"
