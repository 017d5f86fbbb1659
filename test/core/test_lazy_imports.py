"""Every import inside a function says why it is not at the top of its module (issue 28 item 2).

An import inside a function (or method) stays only where an optional dependency or the
start-up time of a command-line entry needs it, and it says so in one fixed form: a
trailing comment ``# lazy: <reason>`` (a non-empty reason) on the first line of the
import statement, e.g.::

    from scipy.io import wavfile  # lazy: optional dependency (scipy)

A *group* is a run of import statements that follow one another in the same block (the
same statement list: a function body, one branch of an ``if`` / ``try`` / ``with`` ...)
with no other statement between them; comments and blank lines do not end a group.  The
reason on the first line of a group's first import covers the whole group; an import
after a group's first may also carry a reason of its own.

The check parses (ast, nothing is imported) every ``.py`` under ``repatt_ros/`` and
``sim_world/`` and fails with ``file:line`` of each import inside a function without a
reason.  A ``# lazy:`` comment anywhere else (a module-level import, a line that is no
import) is refused too, so that a reason cannot outlive the import it explained.
"""
from __future__ import annotations

import ast
import io
from pathlib import Path
import re
import tokenize

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("repatt_ros", "sim_world")

#: the one form of a reason: ``# lazy: `` then at least one character that is not a space
REASON = re.compile(r"# lazy: \S")
#: what looks like an attempt at the form (to name a malformed or empty one)
ATTEMPT = re.compile(r"#\s*lazy\b", re.IGNORECASE)

_FUNCTIONS = (ast.FunctionDef, ast.AsyncFunctionDef)
_BLOCKS = ("body", "orelse", "finalbody", "handlers", "cases")


def _comments(source: str) -> dict[int, str]:
    """Line number -> the comment on that line (tokenize: a ``#`` inside a string is no comment)."""
    out = {}
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type == tokenize.COMMENT:
            out[tok.start[0]] = tok.string
    return out


def scan(source: str, filename: str = "<source>") -> tuple[list[tuple[int, str]], list[int]]:
    """Return (function-level imports without a reason, lines of stray reasons) of ``source``.

    The first list holds ``(line, problem)``; the second the lines whose ``# lazy:`` comment
    is on no function-level import's first line.
    """
    lines = source.splitlines()
    comments = _comments(source)
    missing: list[tuple[int, str]] = []
    reasoned_lines: set[int] = set()

    def has_reason(node) -> bool:
        return bool(REASON.search(comments.get(node.lineno, "")))

    def visit(body: list, in_function: bool) -> None:
        group_reason = None            # None: not in a group; else whether its first import has a reason
        for node in body:
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                if in_function:
                    reasoned_lines.add(node.lineno)
                    if group_reason is None:
                        group_reason = has_reason(node)
                    if not (group_reason or has_reason(node)):
                        comment = comments.get(node.lineno, "")
                        why = ("malformed or empty reason (the form: `# lazy: <reason>`)"
                               if ATTEMPT.search(comment) else "no `# lazy: <reason>`")
                        missing.append((node.lineno, f"{lines[node.lineno - 1].strip()}  <- {why}"))
                continue
            group_reason = None
            inner = in_function or isinstance(node, _FUNCTIONS)
            if isinstance(node, (ast.ExceptHandler, ast.match_case)):
                visit(node.body, inner)
                continue
            for field in _BLOCKS:
                sub = getattr(node, field, None)
                if isinstance(sub, list):
                    visit(sub, inner)

    visit(ast.parse(source, filename).body, False)
    stray = sorted(n for n, c in comments.items() if ATTEMPT.search(c) and n not in reasoned_lines)
    return missing, stray


def project_files() -> list[Path]:
    """Every ``.py`` of the project's packages, sorted."""
    out = []
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            if "__pycache__" not in path.parts:
                out.append(path)
    return out


def test_every_function_level_import_has_a_reason():
    problems = []
    for path in project_files():
        rel = path.relative_to(ROOT).as_posix()
        missing, _ = scan(path.read_text(), rel)
        problems += [f"{rel}:{line}: {what}" for line, what in missing]
    assert not problems, ("imports inside functions without a reason (move them to the top of the "
                          "module, or say why they are lazy):\n" + "\n".join(problems))


def test_no_reason_outside_a_function_level_import():
    problems = []
    for path in project_files():
        rel = path.relative_to(ROOT).as_posix()
        _, stray = scan(path.read_text(), rel)
        problems += [f"{rel}:{line}: `# lazy:` on no import inside a function" for line in stray]
    assert not problems, "\n".join(problems)


SAMPLE = """\
import os                                   # module level: no reason needed


def plain():
    import json
    return json


def reasoned():
    import csv  # lazy: optional dependency (csv, for the test)
    import re

    from zlib import crc32
    x = 1
    import struct
    return csv, re, crc32, x, struct


class Box:
    def method(self):
        if self:
            try:
                import heapq
            except ImportError:
                from heapq import heappush  # lazy: a reason of its own
        with open(os.devnull):
            import array  # lazy:
        import bisect  #lazy: not the form
        from abc import (
            ABC)
        return heapq, heappush, array, bisect, ABC


def outer():
    def inner():
        import gzip  # lazy: nested functions count too
        import lzma
        return gzip, lzma
    s = "# lazy: inside a string, no comment"
    return inner, s


x = 1  # lazy: a stray reason
"""


def test_the_check_reports_what_it_must():
    missing, stray = scan(SAMPLE)
    lines = SAMPLE.splitlines()
    at = {n: lines[n - 1].strip() for n, _ in missing}
    # reported: no reason (json, heapq); after a statement that ends csv's group (struct);
    # an empty or malformed reason (array, bisect); in the group of an unreasoned first (abc).
    # Not reported: csv's group (re, and crc32 past a blank line), a reason of its own
    # (heappush), a nested function's group (gzip, lzma), the module-level import (os).
    assert sorted(at.values()) == ["from abc import (", "import array  # lazy:",
                                   "import bisect  #lazy: not the form", "import heapq", "import json",
                                   "import struct"]
    why = {at[n]: w for n, w in missing}
    assert "malformed or empty" in why["import array  # lazy:"]
    assert "malformed or empty" in why["import bisect  #lazy: not the form"]
    assert "no `# lazy: <reason>`" in why["import json"]
    assert [lines[n - 1].strip() for n in stray] == ["x = 1  # lazy: a stray reason"]


def test_the_tree_check_fails_on_an_unreasoned_import(tmp_path, monkeypatch):
    """On a tree of three files: two unreasoned imports (reported, in either package), one group (not)."""
    (tmp_path / "sim_world").mkdir()
    (tmp_path / "repatt_ros" / "ros").mkdir(parents=True)
    (tmp_path / "sim_world" / "bad.py").write_text("def f():\n    import json\n    return json\n")
    (tmp_path / "sim_world" / "good.py").write_text("def f():\n    import json  # lazy: a reason\n"
                                                    "    import re\n    return json, re\n")
    (tmp_path / "repatt_ros" / "ros" / "node.py").write_text("def f():\n    import json\n    return json\n")
    monkeypatch.setitem(globals(), "ROOT", tmp_path)
    with pytest.raises(AssertionError) as failed:
        test_every_function_level_import_has_a_reason()
    assert "sim_world/bad.py:2: import json" in str(failed.value)
    assert "repatt_ros/ros/node.py:2: import json" in str(failed.value)
    assert "good.py" not in str(failed.value)
    for name in ("sim_world/bad.py", "repatt_ros/ros/node.py"):
        (tmp_path / name).write_text("def f():\n    import json  # lazy: x\n    return json\n")
    test_every_function_level_import_has_a_reason()
