"""Experiment definitions with plugins (``plugins: [path]``) and their axes' bad input.

A definition names its plugin files relative to itself; every row records them
(``plugins``: ``path@sha256``) and ``repatt-experiments command`` gives a row's command with
``--plugin``, which recomputes the row.  An axis that is no parameter, and a plugin that does
not load, are one line (exit status 2).
"""
import csv
import json
import os
from pathlib import Path
import shlex
import subprocess
import sys

ROOT = Path(__file__).resolve().parents[2]
MEMORY = ROOT / "examples" / "plugins" / "memory.py"
BIN = Path(sys.executable).parent


def _exp(*args, cwd=None):
    env = dict(os.environ)
    env.pop("REPATT_PLUGINS", None)
    return subprocess.run([str(BIN / "repatt-experiments"), *args], capture_output=True, text=True,
                          timeout=900, cwd=cwd or ROOT, env=env)


def _definition(tmp_path, body):
    path = tmp_path / "defs" / "mine.yaml"
    path.parent.mkdir(exist_ok=True)
    path.write_text("name: mine\nrepetitions: 1\nbase_seed: 5\ntime_cap: 150\n"
                    "base: {world.robots: 4, world.targets: 10, world.size: 10}\n" + body)
    return path


def test_a_plugin_variant_axis_records_its_plugin_and_a_row_recomputes(tmp_path):
    rel = os.path.relpath(MEMORY, tmp_path / "defs")
    path = _definition(tmp_path, f"plugins: [{rel}]\naxes:\n  variant: [rep_att, memory]\n")
    proc = _exp("run", str(path), "--out", str(tmp_path / "out"), "--workers", "1", "--quiet", "--json")
    assert proc.returncode == 0, proc.stderr[-2000:]
    rows = list(csv.DictReader((tmp_path / "out" / "results.csv").open()))
    assert [r["variant"] for r in rows] == ["rep_att", "memory"]
    sha = __import__("hashlib").sha256(MEMORY.read_bytes()).hexdigest()
    assert {r["plugins"] for r in rows} == {f"{rel}@{sha}"}
    cmd = _exp("command", str(path), "--cell", "variant=memory", "--rep", "0", cwd=tmp_path)
    assert cmd.returncode == 0, cmd.stderr
    argv = shlex.split(cmd.stdout.strip())
    assert argv[:2] == ["repatt-sim", "--seed"] and "--plugin" in argv
    argv[argv.index("--plugin") + 1] = str((tmp_path / argv[argv.index("--plugin") + 1]).resolve())
    again = subprocess.run([str(BIN / argv[0]), *argv[1:], "--quiet"], capture_output=True, text=True,
                           timeout=600, cwd=tmp_path)
    assert again.returncode == 0, again.stderr
    out = json.loads(again.stdout)
    assert (out["variant"], repr(out["t90"]) if out["t90"] is not None else "") == ("memory", rows[1]["t90"])


def test_an_axis_that_is_no_parameter_is_one_line(tmp_path):
    path = _definition(tmp_path, "axes:\n  robts: [4, 8]\n")
    proc = _exp("run", str(path), "--out", str(tmp_path / "out"))
    assert proc.returncode == 2
    assert proc.stderr.strip() == (f"repatt-experiments: error: {path}: axis 'robts' is not a parameter: "
                                   "robts: unknown parameter (did you mean robots?)")


def test_a_plugin_that_does_not_load_is_one_line_naming_the_definition_and_the_file(tmp_path):
    (tmp_path / "defs").mkdir()
    (tmp_path / "defs" / "broken.py").write_text("import no_such_module_here\n")
    path = _definition(tmp_path, "plugins: [broken.py]\naxes:\n  robots: [4]\n")
    proc = _exp("run", str(path), "--out", str(tmp_path / "out"))
    assert proc.returncode == 2
    line = proc.stderr.strip()
    assert "\n" not in line and line.startswith(f"repatt-experiments: error: {path}: plugin ")
    assert "broken.py: does not import: ModuleNotFoundError: No module named 'no_such_module_here'" in line
