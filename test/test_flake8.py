"""flake8 over the whole tree, as the ament_python template runs it (ament_flake8).

The project's configuration (``.flake8``: ament's defaults, double quotes, lines up to 110
characters) is passed with ``--config``.
"""
from pathlib import Path

from ament_flake8.main import main_with_errors
import pytest

ROOT = Path(__file__).resolve().parents[1]
#: every Python source of the project (build/, install/, log/, runs/ and .venv are not)
PATHS = ["repatt_ros", "sim_world", "scripts", "bench", "test", "examples", "setup.py"]


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8(monkeypatch):
    monkeypatch.chdir(ROOT)  # ament_flake8 resolves paths and AMENT_IGNORE from the cwd
    rc, errors = main_with_errors(argv=["--config", str(ROOT / ".flake8"), *PATHS])
    assert rc == 0, "Found %d code style errors / warnings:\n" % len(errors) + "\n".join(errors)
