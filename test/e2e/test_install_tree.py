"""The package from its install trees, as a ROS user and a pip user get it (issue 13).

``colcon build`` *without* ``--symlink-install`` copies the package into a temporary
workspace's ``install/``; the tools then run from another directory with only that install
tree on ``PYTHONPATH``, so nothing can fall back on the source tree (the venv's editable
install is a meta-path finder that comes after ``PYTHONPATH``; each test checks where
``repatt_ros`` was imported from).  A wheel installed into a fresh venv is the pip user's
install.  The runs use ``REPATT_NO_JIT=1``: the same source without numba's compile
(about a minute) and without touching the user's numba cache.
"""
import json
import os
from pathlib import Path
import shutil
import subprocess
import sys

import pytest

from repatt_ros.tools.experiments import cli as experiments_cli
ROOT = Path(__file__).resolve().parents[2]
PY = f"python{sys.version_info.major}.{sys.version_info.minor}"
#: A short repatt-sim run: 30 s at 40 Hz (config/params.yaml robot.control_rate) = 1200 steps.
SIM_ARGS = ["--robots", "4", "--targets", "10", "--world-size", "10", "--time-cap", "30",
            "--seed", "1", "--json"]
WHERE = "import json, repatt_ros, sim_world; from repatt_ros.core.params import config_dir; " \
        "print(json.dumps([repatt_ros.__file__, sim_world.__file__, str(config_dir())]))"


def files_under(folder):
    """Return the relative paths (str) of every non-hidden file under ``folder``."""
    return {p.relative_to(folder).as_posix() for p in Path(folder).rglob("*")
            if p.is_file() and not any(part.startswith(".") or part == "__pycache__"
                                       for part in p.relative_to(folder).parts)}


def clean_env(**extra):
    """Return os.environ without anything that points into the source tree, plus ``extra``."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "AMENT_PREFIX_PATH", "REPATT_CONFIG_DIR", "COLCON_PREFIX_PATH")}
    env.update(REPATT_NO_JIT="1", MPLBACKEND="Agg", **extra)
    return env


def run(cmd, cwd, env, timeout=300):
    """Run ``cmd``; return the completed process (text)."""
    return subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)


def experiment_names():
    """Return the names of the experiment definitions of the source tree (config/experiments)."""
    return {p.stem for p in (ROOT / "config" / "experiments").glob("*.yaml")}


def listed(stdout):
    """Return the experiment names ``repatt-experiments list`` printed (first word of each line)."""
    return {line.split()[0] for line in stdout.splitlines() if line.strip()}


def sim_result(stdout):
    """Return repatt-sim's JSON line as a dict, less the wall time."""
    out = json.loads(stdout)
    out.pop("wall_time")
    return out


@pytest.fixture(scope="module")
def colcon_install(tmp_path_factory):
    """Return the install prefix of repatt_ros built by colcon (copied, no symlinks)."""
    ws = tmp_path_factory.mktemp("colcon_ws")
    colcon = Path(sys.executable).with_name("colcon")
    proc = run([str(colcon), "--log-base", "log", "build", "--paths", str(ROOT),
                "--build-base", "build", "--install-base", "install"], ws, clean_env())
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return ws / "install"


@pytest.fixture(scope="module")
def source_sim():
    """Return the short repatt-sim run of the source tree (the editable install)."""
    proc = run([sys.executable, "-m", "sim_world.cli", *SIM_ARGS], ROOT,
               dict(os.environ, REPATT_NO_JIT="1", PYTHONPATH=str(ROOT)))
    assert proc.returncode == 0, proc.stderr[-2000:]
    return sim_result(proc.stdout)


def test_colcon_install_holds_config_worlds_and_urdf(colcon_install):
    prefix = colcon_install / "repatt_ros"
    assert not any(p.is_symlink() for p in prefix.rglob("*"))
    share = prefix / "share" / "repatt_ros"
    assert files_under(share / "config") == files_under(ROOT / "config")
    assert "experiments/exp1_idealised.yaml" in files_under(share / "config")
    site = prefix / "lib" / PY / "site-packages"
    assert files_under(site / "sim_world" / "worlds") == files_under(ROOT / "sim_world" / "worlds")
    assert files_under(site / "sim_world" / "bullet" / "urdf") == {"turtlebot2.urdf"}
    assert (share / "urdf" / "turtlebot2.urdf").read_bytes() == \
        (ROOT / "sim_world" / "bullet" / "urdf" / "turtlebot2.urdf").read_bytes()
    assert (share / "package.xml").is_file()
    assert (prefix / "share" / "ament_index" / "resource_index" / "packages" / "repatt_ros").is_file()
    for script in ("repatt-sim", "repatt-experiments", "controller_node", "world_node"):
        assert os.access(prefix / "lib" / "repatt_ros" / script, os.X_OK), script


def test_colcon_install_runs_from_another_directory(colcon_install, source_sim, tmp_path):
    prefix = colcon_install / "repatt_ros"
    site = prefix / "lib" / PY / "site-packages"
    env = clean_env(PYTHONPATH=str(site))
    proc = run([sys.executable, "-c", WHERE], tmp_path, env)
    assert proc.returncode == 0, proc.stderr
    for path in json.loads(proc.stdout):
        assert Path(path).resolve().is_relative_to(prefix.resolve()), path
    assert json.loads(proc.stdout)[2] == str((prefix / "share" / "repatt_ros" / "config").resolve())

    # As a ROS user does: source the workspace (sets PYTHONPATH and AMENT_PREFIX_PATH).
    bin_dir = prefix / "lib" / "repatt_ros"
    proc = run(["bash", "-c", f'. "{colcon_install}/local_setup.sh" && "{bin_dir}/repatt-experiments" list'],
               tmp_path, clean_env())
    assert proc.returncode == 0, proc.stderr
    assert listed(proc.stdout) >= experiment_names() and "exp1_idealised" in listed(proc.stdout)

    proc = run([str(bin_dir / "repatt-sim"), *SIM_ARGS], tmp_path, env)
    assert proc.returncode == 0, proc.stderr[-2000:]
    result = sim_result(proc.stdout)
    assert result["steps"] == 1200 and result["sim_time"] == pytest.approx(30.0)
    assert result["robots"] == 4 and result["total_targets"] == 10
    assert result == source_sim  # the installed copy runs the same code on the same config


def test_wheel_in_a_fresh_venv(tmp_path, source_sim):
    """``pip wheel`` + ``pip install`` into a new venv: no editable install, no source tree."""
    src = tmp_path / "src"  # a copy: pip builds in the source folder (build/, *.egg-info)
    src.mkdir()
    for name in ("setup.py", "setup.cfg", "package.xml", "resource", "config", "repatt_ros", "sim_world"):
        if (ROOT / name).is_dir():
            shutil.copytree(ROOT / name, src / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        else:
            shutil.copy2(ROOT / name, src / name)
    proc = run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "--no-index",
                "--wheel-dir", str(tmp_path / "dist"), str(src)], tmp_path, clean_env())
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    (wheel,) = (tmp_path / "dist").glob("repatt_ros-*.whl")

    venv = tmp_path / "venv"
    proc = run([sys.executable, "-m", "venv", "--without-pip", str(venv)], tmp_path, clean_env())
    assert proc.returncode == 0, proc.stderr
    vpy = venv / "bin" / "python"
    # The new venv's own pip is absent: run this venv's pip under the new interpreter, so it
    # installs into the new venv and never sees (nor uninstalls) the editable install here.
    pip_dir = Path(__import__("pip").__file__).parent
    proc = run([str(vpy), str(pip_dir), "install", "--no-deps", "--no-index", str(wheel)], tmp_path,
               clean_env())
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    # Third-party packages (numpy, yaml, ...) from this venv's site-packages, added after the new
    # venv's own; a .pth line adds the folder without running its .pth files (the editable finder).
    site = venv / "lib" / PY / "site-packages"
    third_party = Path(__import__("numpy").__file__).parents[1]
    (site / "zz_third_party.pth").write_text(f"{third_party}\n")

    proc = run([str(vpy), "-c", WHERE], tmp_path, clean_env())
    assert proc.returncode == 0, proc.stderr
    for path in json.loads(proc.stdout):
        assert Path(path).resolve().is_relative_to(venv.resolve()), path
    proc = run([str(venv / "bin" / "repatt-experiments"), "list"], tmp_path, clean_env())
    assert proc.returncode == 0, proc.stderr
    assert listed(proc.stdout) >= experiment_names()
    proc = run([str(venv / "bin" / "repatt-sim"), *SIM_ARGS], tmp_path, clean_env())
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert sim_result(proc.stdout) == source_sim


def test_list_without_experiments_is_an_error_naming_the_folder(tmp_path, monkeypatch, capsys):
    (tmp_path / "params.yaml").write_text((ROOT / "config" / "params.yaml").read_text())
    monkeypatch.setenv("REPATT_CONFIG_DIR", str(tmp_path))
    assert experiments_cli.main(["list"]) == 2
    err = capsys.readouterr().err
    assert "no experiment definitions" in err and str(tmp_path / "experiments") in err
    assert experiments_cli.main(["run", "exp1_idealised"]) == 2
    err = capsys.readouterr().err
    assert "unknown experiment 'exp1_idealised'" in err and str(tmp_path / "experiments") in err
