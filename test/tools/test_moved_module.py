"""The experiments moved to the tools floor: the old ``python -m`` path says where to."""
import subprocess
import sys

from repatt_ros.tools.experiments import cli


def test_the_old_module_path_is_refused_in_one_line_naming_the_new_one():
    res = subprocess.run([sys.executable, "-m", "sim_world.experiments.cli", "run", "exp1_idealised"],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 2 and res.stdout == ""
    (line,) = res.stderr.strip().splitlines()
    assert "python -m repatt_ros.tools.experiments.cli run exp1_idealised" in line
    assert "repatt-experiments" in line


def test_the_new_module_is_the_console_scripts():
    assert callable(cli.main)
    res = subprocess.run([sys.executable, "-m", "repatt_ros.tools.experiments.cli", "list"],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0 and "exp1_idealised" in res.stdout
