"""The README's module table lists every module under repatt_ros/ and sim_world/ (issue 22).

Each ``.py`` file (``__init__`` and ``__main__`` aside) must appear as ```name.py``` in the
table row of its folder (```repatt_ros/core/```); a module added without a row fails here.
Also: the README stays a newcomer's page (at most 300 lines, no commit hash, nothing
outside the repository).
"""
from __future__ import annotations

from pathlib import Path
import re

ROOT = Path(__file__).resolve().parents[2]
README = (ROOT / "README.md").read_text()


def table_rows() -> dict[str, str]:
    """Folder (``repatt_ros/core/``) -> the text of its row in the README's module table."""
    return {m.group(1): m.group(2) for m in re.finditer(r"^\| `([\w/]+/)` \| (.*) \|$", README, re.M)}


def missing_modules(rows: dict[str, str]) -> list[str]:
    out = []
    for pkg in ("repatt_ros", "sim_world"):
        for path in sorted((ROOT / pkg).rglob("*.py")):
            if path.name in ("__init__.py", "__main__.py") or "__pycache__" in path.parts:
                continue
            folder = str(path.parent.relative_to(ROOT)) + "/"
            if f"`{path.name}`" not in rows.get(folder, ""):
                out.append(str(path.relative_to(ROOT)))
    return out


def test_every_module_is_in_the_table():
    assert not missing_modules(table_rows())


def test_the_check_can_fail():
    rows = table_rows()
    rows["repatt_ros/core/"] = rows["repatt_ros/core/"].replace("`policy.py`", "`policy`")
    assert missing_modules(rows) == ["repatt_ros/core/policy.py"]


def test_the_readme_is_short_and_self_contained():
    assert len(README.splitlines()) <= 300
    assert "../shared" not in README and "SPEC.md" not in README
    assert not re.search(r"\b(?=[0-9a-f]*[a-f])(?=[0-9a-f]*[0-9])[0-9a-f]{7,40}\b", README)
    for link in re.findall(r"\]\(([^)#]+)", README):
        if "://" not in link:
            assert (ROOT / link).exists(), link
