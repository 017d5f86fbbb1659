#!/usr/bin/env python3
"""Code in the docs, taken from tested files: ``python scripts/docs_includes.py [--check]``.

A Markdown page names what a code block shows instead of holding a copy of it::

    <!-- include: examples/plugins/memory.py::search,after -->
    ```python
    (written by this script)
    ```
    <!-- end include -->

``FILE`` alone is the whole file; ``FILE::NAME,NAME`` the top-level definitions (functions,
classes, assignments) of those names, in the file's order, with their decorators and
comments directly above; ``FILE:START-END`` lines START to END (1-based).  The block's
language is the file's (``.py`` python, ``.yaml`` yaml).  Without ``--check`` the blocks of
every page in ``docs/`` and README.md are rewritten; with it nothing is written and the exit
status is 1 when a block differs (``test/core/test_docs_includes.py`` runs it), so the docs
always show the code the tests run.
"""
from __future__ import annotations

import argparse
import ast
from pathlib import Path
import re
import sys

ROOT = Path(__file__).resolve().parents[1]
BLOCK = re.compile(r"(<!-- include: (?P<ref>[^>]+?) -->\n)(?P<body>.*?)(<!-- end include -->)", re.S)
LANG = {".py": "python", ".yaml": "yaml", ".yml": "yaml", ".sh": "bash", ".toml": "toml"}


class IncludeError(ValueError):
    """A reference that names no file, definition or lines."""


def _definitions(source: str, names: list[str], where: str) -> str:
    lines = source.splitlines()
    tree = ast.parse(source)
    found = {}
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            keys = [node.name]
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            keys = [t.id for t in targets if isinstance(t, ast.Name)]
        else:
            continue
        first = min([node.lineno] + [d.lineno for d in getattr(node, "decorator_list", [])])
        while first > 1 and lines[first - 2].lstrip().startswith("#"):
            first -= 1
        for key in keys:
            found[key] = (first, node.end_lineno)
    missing = [n for n in names if n not in found]
    if missing:
        raise IncludeError(f"{where}: no top-level {', '.join(missing)}")
    spans = sorted(found[n] for n in names)
    return "\n\n\n".join("\n".join(lines[a - 1:b]) for a, b in spans)


def render(ref: str) -> str:
    """Return the code block (with its fences) that ``ref`` names."""
    ref = ref.strip()
    names: list[str] = []
    span = None
    if "::" in ref:
        file, rest = ref.split("::", 1)
        names = [n.strip() for n in rest.split(",") if n.strip()]
    elif re.fullmatch(r".+:\d+-\d+", ref):
        file, rng = ref.rsplit(":", 1)
        span = tuple(int(x) for x in rng.split("-"))
    else:
        file = ref
    path = ROOT / file
    if not path.is_file():
        raise IncludeError(f"include {ref}: no file {file}")
    text = path.read_text()
    if names:
        body = _definitions(text, names, f"include {ref}")
    elif span:
        body = "\n".join(text.splitlines()[span[0] - 1:span[1]])
    else:
        body = text.rstrip("\n")
    return f"```{LANG.get(path.suffix, '')}\n{body}\n```\n"


def update(page: Path) -> tuple[str, str]:
    """Return (the page as it is, the page with every include block rendered)."""
    old = page.read_text()
    new = BLOCK.sub(lambda m: m.group(1) + render(m.group("ref")) + m.group(4), old)
    return old, new


def pages() -> list[Path]:
    return [ROOT / "README.md"] + sorted((ROOT / "docs").glob("*.md"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--check", action="store_true", help="write nothing; exit 1 when a block is stale")
    args = ap.parse_args(argv)
    stale = []
    try:
        for page in pages():
            old, new = update(page)
            if old != new:
                stale.append(page.relative_to(ROOT))
                if not args.check:
                    page.write_text(new)
    except IncludeError as exc:
        print(f"docs_includes: error: {exc}", file=sys.stderr)
        return 2
    if args.check and stale:
        print("stale code blocks in " + ", ".join(map(str, stale)) + ": run python scripts/docs_includes.py",
              file=sys.stderr)
        return 1
    for page in stale:
        print(f"updated {page}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
