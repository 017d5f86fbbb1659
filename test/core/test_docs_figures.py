"""Hand-written figures in the docs say where they come from (issue 33, item 1).

A measurement written into README.md or docs/*.md either comes from a committed file (a
path under ``reports/``, or a ``bench/`` script with its command) or says when and on what
it was measured (a date ``YYYY-MM-DD``, a commit hash).  This test finds the figures that
look like measurements and fails, naming ``page:line``, for each one whose text around it
mentions none of these.  The pages belong to no code layer; the check is fast, so it is here.

**What looks like a measurement** (:data:`FIGURE`): a number (``1,031``, ``0.38``, a range
``3.45-6.53``) followed by a time, a ratio or a size: `` s``, `` min``, `` h``, ``ms``,
``us``, ``ns``; ``x`` written onto the number (``2.03x``, ``5.06x real time``, ``1.3x``; not
``5 m x 3 m``); ``MB``, ``GB``, ``KiB``, ``MiB``, ``GiB``, ``MiB/h``, ``MB/s``, `` bytes``.
Left out as settings, not measurements: a number after ``=`` (``T_p = 5 s``, ``= 25 ms``), a
fraction (``1/120 s``), anything in an inline code span (```--time-cap 300```), indented code
blocks (the equations, example output), and the few sentences of :data:`ALLOWED`.  Not caught:
bare ratios (``0.84``), percentages and counts; those were audited by hand (issue 33).

**The text around a figure** (its unit): a paragraph (lines between blank lines); a table
with the block before it (the line that introduces it); a list, all its items and their
indented continuations together, with the block before it; a fenced code block; a
generated block (``<!-- NAME:begin ... -->`` to ``<!-- NAME:end -->``, e.g. README's
reproduction verdicts, which end with their pointer to reports/REPRODUCTION.md).
"""
from __future__ import annotations

from pathlib import Path
import re

ROOT = Path(__file__).resolve().parents[2]
PAGES = ["README.md"] + sorted(f"docs/{p.name}" for p in (ROOT / "docs").glob("*.md"))

_NUMBER = r"(?<![\w.,/-])\d[\d,]*(?:\.\d+)?(?:-\d[\d,]*(?:\.\d+)?)?"
#: a number with a unit of time, ratio or size (see the module's docstring)
FIGURE = re.compile(_NUMBER + r"(?:x(?: real time)?\b| ?(?:ms|us|µs|ns|MB/s|MiB/h|MiB|GiB|KiB|MB|GB)\b"
                    r"| (?:s|min|h|bytes)\b)")
DATE = re.compile(r"(?<!\d)\d{4}-\d{2}-\d{2}(?!\d)")
COMMIT = re.compile(r"\b(?=[0-9a-f]*[a-f])(?=[0-9a-f]*[0-9])[0-9a-f]{7,40}\b")
REPORT_PATH = re.compile(r"(?<![\w./-])(?:reports|bench)/")

#: (page, words of the line that hold the figure, why it is no measurement)
ALLOWED = [
    ("docs/experiments.md", "by default max(600 s", "the default --run-timeout, a setting"),
    ("docs/experiments.md", "15 s `repatt-swarm` calibration run", "the plan's calibration run, a setting"),
    ("docs/experiments.md", "within 5 s", "the default --dask-timeout, a setting"),
    ("docs/logs.md", "zstd chunks of 1 MiB", "the recorder's chunk size, a setting"),
    ("docs/logs.md", "bounded (1 GiB)", "the reader's bound on a chunk, a setting"),
    ("docs/logs.md", "the first 2 s of a 2-robot run", "the suite's fuzz input, a setting"),
    ("docs/logs.md", "in 4 KiB chunks; no misread", "the suite's fuzz input, a setting"),
    ("docs/real_robot.md", "one 1000 s run", "the command's timeout above, a setting"),
    ("docs/real_robot.md", "odometry stops for 0.5 s", "the controller's watchdog, a parameter"),
    ("docs/real_robot.md", "the wheels 0.6 s after", "the Kobuki driver's command timeout"),
    ("docs/ros.md", "(0.5 s of sim time, 20 steps", "cmd_vel_timeout, a parameter"),
    ("docs/ros.md", "a 3000 s cap", "the paper scenario's time cap, a parameter"),
]

_LIST_ITEM = re.compile(r"^ {0,3}(?:[-*+]|\d+\.)\s")


def _blocks(lines: list[str]) -> list[tuple[str, list[int]]]:
    """Split a page into blocks: (kind, line indexes); kinds: fence, generated, and by first line."""
    blocks, current, i = [], [], 0

    def close():
        if current:
            first = lines[current[0]]
            if _LIST_ITEM.match(first):
                kind = "list"
            elif first.startswith("    ") or first.startswith("\t"):
                kind = "indented"
            elif first.startswith(" "):
                kind = "continuation"
            elif first.startswith("|"):
                kind = "table"
            else:
                kind = "paragraph"
            blocks.append((kind, list(current)))
            current.clear()

    while i < len(lines):
        line = lines[i]
        fence = re.match(r"^\s*(`{3,}|~{3,})", line)
        generated = re.match(r"^<!-- ([\w-]+):begin", line)
        if fence or generated:
            close()
            end = (lambda s: s.strip() == fence.group(1)) if fence else (
                lambda s: s.startswith(f"<!-- {generated.group(1)}:end"))
            j = i + 1
            while j < len(lines) and not end(lines[j]):
                j += 1
            blocks.append(("fence" if fence else "generated", list(range(i, min(j, len(lines) - 1) + 1))))
            i = j + 1
            continue
        if line.strip():
            current.append(i)
        else:
            close()
        i += 1
    close()
    return blocks


def _units(lines: list[str]) -> list[tuple[list[int], list[int]]]:
    """Return (the lines whose figures are checked, the lines their attribution may be in)."""
    blocks, units, k = _blocks(lines), [], 0
    while k < len(blocks):
        kind, own = blocks[k]
        before = blocks[k - 1][1] if k and blocks[k - 1][0] in ("paragraph", "list", "continuation") else []
        if kind == "list":
            run = list(own)
            while k + 1 < len(blocks) and blocks[k + 1][0] in ("list", "continuation", "indented"):
                k += 1
                run += blocks[k][1]
            units.append((run, before + run))
        elif kind == "table":
            units.append((own, before + own))
        elif kind != "indented":
            units.append((own, own))
        k += 1
    return units


def _without_code_spans(line: str) -> str:
    """Blank out inline code spans, keeping every column where it was."""
    return re.sub(r"(`+)(.+?)\1", lambda m: " " * len(m.group(0)), line)


def _allowed(page: str, line: str, start: int, end: int, allowed) -> bool:
    for where, words, _why in allowed:
        if where != page:
            continue
        for m in re.finditer(re.escape(words), line):
            if m.start() <= start and end <= m.end():
                return True
    return False


def figures(text: str, page: str = "page", allowed=()) -> list[tuple[int, str, bool]]:
    """Return (line number, figure, attributed) of every measurement-like figure of a page."""
    lines = text.splitlines()
    fenced = {i for kind, own in _blocks(lines) if kind in ("fence",) for i in own}
    out = []
    for own, context in _units(lines):
        words = "\n".join(lines[i] for i in context)
        attributed = bool(DATE.search(words) or COMMIT.search(words) or REPORT_PATH.search(words))
        for i in own:
            line = lines[i] if i in fenced else _without_code_spans(lines[i])
            for m in FIGURE.finditer(line):
                setting = re.search(r"=\s*$", line[:m.start()])
                if setting or _allowed(page, lines[i], m.start(), m.end(), allowed):
                    continue
                out.append((i + 1, m.group(0), attributed))
    return out


def unattributed(text: str, page: str = "page", allowed=()) -> list[str]:
    """Return ``page:line: figure`` for each figure whose unit names no date, commit or committed file."""
    return [f"{page}:{n}: {fig}" for n, fig, ok in figures(text, page, allowed) if not ok]


def test_every_measured_figure_says_where_it_comes_from():
    bad = [b for page in PAGES for b in unattributed((ROOT / page).read_text(), page, ALLOWED)]
    assert not bad, ("a figure without a date, a commit or a reports/ or bench/ file near it; add one "
                     "(or, for a setting, an entry of ALLOWED):\n" + "\n".join(bad))


def test_every_allowed_entry_is_still_needed():
    stale = []
    for entry in ALLOWED:
        page, words, _why = entry
        text = (ROOT / page).read_text()
        others = [e for e in ALLOWED if e is not entry]
        if words not in text or len(figures(text, page, others)) == len(figures(text, page, ALLOWED)):
            stale.append(f"{page}: {words!r}")
    assert not stale, "ALLOWED entries that exempt nothing:\n" + "\n".join(stale)


def test_the_check_can_fail():
    page = "\n".join([
        "# Speed",                                                  # 1
        "",
        "The run took 12.5 s and 1.8x real time, a 151 MB log.",    # 3: three figures, no source
        "",
        "The same at 1e408c6: 12.5 s.",                             # 5: a commit
        "",
        "Again on 2026-12-24: 3.1x.",                               # 7: a date
        "",
        "See `reports/bench/engine.json`: 0.38 ms per step.",       # 9: a committed file
        "",
        "Settings: T_p = 5 s, a step of 1/120 s, `--time-cap 300 s`, a 5 m x 3 m arena.",
        "",
        "    A = 40 ns                  (an indented code block)",
        "",
        "Measured on 2026-12-24:",                                  # 15: introduces the list
        "",
        "- first 2.0 s",
        "",
        "  | run | wall |",
        "  |---|---|",
        "  | a | 4 min |",
        "",
        "A table of nothing in particular:",
        "",
        "| case | wall |",
        "|---|---|",
        "| b | 7 s |",                                              # 27: no source
        "",
        "```sh",
        "repatt-sim --json   # 3 s here",                           # 30: no source
        "```",
        "",
        "<!-- made:begin -->",
        "- 2.89x",
        "",
        "see reports/REPRODUCTION.md",
        "<!-- made:end -->",
    ])
    assert unattributed(page) == ["page:3: 12.5 s", "page:3: 1.8x real time", "page:3: 151 MB",
                                  "page:27: 7 s", "page:30: 3 s"]
    assert unattributed(page, allowed=[("page", "took 12.5 s", "a crafted setting")]) == [
        "page:3: 1.8x real time", "page:3: 151 MB", "page:27: 7 s", "page:30: 3 s"]
    assert len(figures(page)) == 11
