"""The docs' code blocks are the tested files' code (``scripts/docs_includes.py``), never a copy."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
spec = importlib.util.spec_from_file_location("docs_includes", ROOT / "scripts" / "docs_includes.py")
docs_includes = importlib.util.module_from_spec(spec)
spec.loader.exec_module(docs_includes)


def test_every_include_block_of_the_docs_is_current():
    stale = [str(p.relative_to(ROOT)) for p in docs_includes.pages() if len(set(docs_includes.update(p))) > 1]
    assert not stale, f"stale code blocks in {stale}: run python scripts/docs_includes.py"


def test_extending_includes_the_example_plugins():
    text = (ROOT / "docs" / "extending.md").read_text()
    for ref in ("examples/plugins/memory.py::", "examples/plugins/ring.py::",
                "examples/plugins/loud_rep_att.py::", "examples/experiments/memory_vs_rep_att.yaml"):
        assert f"<!-- include: {ref}" in text


def test_a_block_is_the_named_definitions_with_their_comments_and_decorators(tmp_path, monkeypatch):
    (tmp_path / "m.py").write_text("import x\n\n\n# about f\n@deco\ndef f():\n    return 1\n\n\nA = 2\n\n\n"
                                   "class C:\n    pass\n")
    monkeypatch.setattr(docs_includes, "ROOT", tmp_path)
    assert docs_includes.render("m.py::C,f") == "```python\n# about f\n@deco\ndef f():\n    return 1\n\n\n" \
                                                "class C:\n    pass\n```\n"
    assert docs_includes.render("m.py:10-10") == "```python\nA = 2\n```\n"
    page = tmp_path / "p.md"
    page.write_text("x\n<!-- include: m.py::A -->\n```python\nA = 1\n```\n<!-- end include -->\n")
    old, new = docs_includes.update(page)
    assert old != new and "A = 2" in new                     # the check can fail: a stale block
    with pytest.raises(docs_includes.IncludeError, match="no top-level nope"):
        docs_includes.render("m.py::nope")
