"""repatt-replay render names what it wrote (issue 33): the video, or the folder of PNGs.

On the committed log of test/e2e/data (no ROS needed to read it): stdout is one line naming
the file or the folder with its first and last frame, ``--json`` lists every file written.
"""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from repatt_ros.tools.replay import cli

LOG = Path(__file__).resolve().parents[1] / "e2e" / "data" / "pre_issue22_run.mcap"


def render(capsys, out, *extra):
    code = cli.main(["render", str(LOG), "--out", str(out), "--every", "2", "--dpi", "20", *extra])
    cap = capsys.readouterr()
    assert code == 0, cap.err
    return cap.out


def test_render_names_the_folder_and_its_frames(tmp_path, capsys):
    frames = tmp_path / "frames"
    out = render(capsys, frames)
    names = sorted(p.name for p in frames.glob("*.png"))
    assert len(names) >= 2
    assert out == f"wrote {len(names)} PNG frames into {frames}/: {names[0]} ... {names[-1]}\n"
    listed = json.loads(render(capsys, frames, "--json"))["files"]
    assert listed == [str(frames / n) for n in names]


def test_render_names_the_video(tmp_path, capsys):
    gif = tmp_path / "run.gif"
    out = render(capsys, gif)
    assert gif.is_file()
    frames = json.loads(render(capsys, gif, "--json"))
    assert out == f"wrote {gif} ({frames['frames']} frames, gif)\n"
    assert frames["files"] == [str(gif)]
    pytest.importorskip("imageio_ffmpeg")
    mp4 = tmp_path / "run.mp4"
    assert render(capsys, mp4) == f"wrote {mp4} ({frames['frames']} frames, mp4)\n" and mp4.is_file()


def test_the_line_says_when_nothing_was_written():
    assert cli.written_text({"out": "x.gif", "kind": "gif", "frames": 0, "files": []}) \
        == "x.gif: no frame drawn, nothing written"
