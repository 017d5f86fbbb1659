"""Docstring conventions over the whole tree, as the ament_python template runs them (ament_pep257).

ament's convention, with the project's docstring style: the summary on the first line
(pydocstyle D212 instead of ament's D213).
"""
from pathlib import Path

from ament_pep257.main import main
import pytest

ROOT = Path(__file__).resolve().parents[1]
PATHS = ["repatt_ros", "sim_world", "scripts", "bench", "test", "examples", "setup.py"]


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257(monkeypatch):
    monkeypatch.chdir(ROOT)
    rc = main(argv=[*PATHS, "--add-ignore", "D213", "--add-select", "D212"])
    assert rc == 0, "Found code style errors / warnings"
