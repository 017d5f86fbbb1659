"""The reproduction report's figures: one per experiment as the paper lays it out, each with its command.

``python -m repatt_ros.tools.experiments.reproduction.draw NAME`` (printed under each figure)
draws that one figure again, byte for byte the one ``repatt-experiments reproduce`` draws.
"""
from pathlib import Path
import shutil

from repatt_ros.tools.experiments.reproduction import draw
from repatt_ros.tools.experiments.reproduction.report import write_reproduction

ROOT = Path(__file__).resolve().parents[2]


def test_each_figure_has_its_command_and_the_command_draws_it_again(tmp_path, capsys):
    reports = tmp_path / "reports"
    for name in ("exp1_idealised", "exp3_realistic_sound"):
        (reports / name).mkdir(parents=True)
        shutil.copy(ROOT / "reports" / name / "results.csv", reports / name / "results.csv")
    written, _ = write_reproduction(reports, figures=True)
    text = (reports / "REPRODUCTION.md").read_text()
    figures = sorted(p.name for p in written if p.suffix == ".png")
    assert figures == ["effects.png", "paper_exp1_idealised.png", "paper_exp3_realistic_sound.png"]
    for name in figures:
        assert f"`reproduction/{name}`; `python -m {draw.MODULE} {Path(name).stem}`" in text
    before = (reports / "reproduction" / "paper_exp1_idealised.png").read_bytes()
    (reports / "reproduction" / "paper_exp1_idealised.png").unlink()
    assert draw.main(["paper_exp1_idealised", "--reports", str(reports)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out == [str(reports / "reproduction" / "paper_exp1_idealised.png")]
    assert Path(out[0]).read_bytes() == before
    assert sorted(p.name for p in (reports / "reproduction").iterdir()) == figures   # that one figure only
    assert draw.main(["no_such_figure", "--reports", str(reports)]) == 1
    assert "paper_exp1_idealised" in capsys.readouterr().err


def test_the_committed_report_shows_a_figure_per_experiment():
    text = (ROOT / "reports" / "REPRODUCTION.md").read_text()
    for name in ("c4_queue", "paper_exp1_idealised", "paper_exp3_realistic_sound", "paper_exp4_large_world",
                 "paper_exp5_source_localisation"):
        assert f"(reproduction/{name}.png)" in text and f"{draw.MODULE} {name}`" in text
        assert (ROOT / "reports" / "reproduction" / f"{name}.png").is_file()
