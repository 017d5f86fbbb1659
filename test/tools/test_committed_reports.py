"""Every committed experiment report is what ``repatt-experiments report`` writes from its table.

For each folder of ``reports/`` with a ``results.csv``, the report is written again from the
committed table into a copy of the folder, with the command that made it
(:data:`COMMANDS`, else ``report NAME``), and its ``REPORT.md`` (the "report written" date
aside) and ``cell_stats.csv`` must equal the committed ones, and stdout names the files it
wrote, nothing else.  A report older than its code fails here, naming the command that
rewrites it.
"""
from __future__ import annotations

from pathlib import Path
import shutil

import pytest

from repatt_ros.core import plugins
from repatt_ros.tools.experiments import cli

ROOT = Path(__file__).resolve().parents[2]
REPORTS = ROOT / "reports"
#: folder -> the ``repatt-experiments report`` arguments that wrote it (``--out`` added here)
#: (relative paths: the report names them, so the test runs from the repository's root)
COMMANDS = {"exp5_ros": ["exp5_source_localisation", "--platform", "ros",
                         "--beside", "reports/exp5_source_localisation"],
            "ext_ring_layout": ["examples/experiments/ring_layout.yaml"]}
FOLDERS = sorted(p.parent.name for p in REPORTS.glob("*/results.csv"))


def _dated(text: str) -> str:
    return "\n".join(line for line in text.splitlines() if not line.startswith("- **report written**"))


def test_the_committed_tables_are_found():
    assert {"exp1_idealised", "exp2_noise_queue", "exp7_robustness", "c5_platforms", "exp5_ros",
            "precision"} <= set(FOLDERS)


@pytest.fixture
def no_new_plugins(monkeypatch):
    """Unload, after the test, the plugins a definition loaded (``plugins: [...]``)."""
    before = set(plugins.LOADED)
    monkeypatch.setenv(plugins.ENV, "")
    yield
    for source in set(plugins.LOADED) - before:
        plugins.unload(source)


@pytest.mark.parametrize("name", FOLDERS)
def test_the_committed_report_is_what_the_code_writes(tmp_path, name, capsys, monkeypatch, no_new_plugins):
    monkeypatch.chdir(ROOT)
    copy = tmp_path / name
    shutil.copytree(REPORTS / name, copy)
    args = COMMANDS.get(name, [name])
    code = cli.main(["report", *args, "--out", str(copy)])
    cap = capsys.readouterr()
    assert code == 0, cap.err
    written = cap.out.splitlines()                      # stdout names every file written, nothing else
    assert str(copy / "REPORT.md") in written and all(Path(p).is_file() for p in written), cap.out
    how = f"rerun `repatt-experiments report {' '.join(args)}` (with --out reports/{name}) and commit"
    committed = (REPORTS / name / "REPORT.md").read_text()
    assert _dated((copy / "REPORT.md").read_text()) == _dated(committed), f"reports/{name}: stale; {how}"
    if (REPORTS / name / "cell_stats.csv").exists():
        assert (copy / "cell_stats.csv").read_text() == (REPORTS / name / "cell_stats.csv").read_text(), how
