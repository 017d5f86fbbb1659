"""The layers hold: what importing each module really loads, and the package's promises.

Every module of ``repatt_ros.core`` and of ``sim_world`` (found on disk, so a new
module is covered) is imported alone in a fresh interpreter; the child reports
which modules of interest ended up in ``sys.modules`` and who imported each first,
so a failure names the offending module and the import chain that brought it in.

Rules (SPEC layering, issue 9):

* the core loads none of rclpy, pybullet, matplotlib, ``sim_world``, ``repatt_ros.ros``,
  ``repatt_ros.tools``;
* no module of ``sim_world`` (the CLI and snapshots included) loads rclpy or
  ``repatt_ros.tools``;
* no module of ``repatt_ros.tools.experiments`` (the analysis, on the tools floor) loads
  rclpy: a sweep's own process never starts ROS, its ROS runs are child processes;
* no module of ``repatt_ros.ros`` (the nodes, ``controller_group`` and the other CLIs
  included) loads ``repatt_ros.tools``;
* ``repatt_ros.common`` (the shared helpers: the argument parser, child processes, message
  classes by name) loads nothing of the project above it, nor rclpy, pybullet or matplotlib;
* the world modules (``sim_world.engine``, ``sim_world.bullet``, ``sim_world.rules``,
  ``sim_world.layouts``, ``sim_world.scenario``) load nothing of ``repatt_ros.ros`` or
  ``repatt_ros.tools``.

Also here: package.xml is format 3 ament_python, the ROS wheels are not
install_requires, and every console script is declared.
"""
from __future__ import annotations

import ast
from concurrent.futures import ThreadPoolExecutor
import json
import os
from pathlib import Path
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

ROOT = Path(__file__).resolve().parents[2]

CORE_FORBIDDEN = ("rclpy", "pybullet", "pybullet_utils", "matplotlib", "sim_world",
                  "repatt_ros.ros", "repatt_ros.tools")
SIM_FORBIDDEN = ("rclpy", "repatt_ros.tools")
ROS_FORBIDDEN = ("repatt_ros.tools",)
COMMON_FORBIDDEN = CORE_FORBIDDEN + ("repatt_ros.core",)
WORLD_FORBIDDEN = ("rclpy", "repatt_ros.ros", "repatt_ros.tools")
WORLD_PREFIXES = ("sim_world.engine", "sim_world.bullet", "sim_world.rules", "sim_world.layouts",
                  "sim_world.scenario")

# The child: a spy on sys.meta_path records, for every module imported for the first
# time, the module whose code asked for it (the first frame outside importlib); after
# the import it prints every loaded module with that importer.
_CHILD = r"""
import importlib, json, sys
importer = {}
class _Spy:
    def find_spec(self, name, path=None, target=None):
        if name not in importer:
            f = sys._getframe(1)
            while f is not None and (f.f_globals.get("__name__") or "").startswith(
                    ("importlib", "_frozen_importlib")):
                f = f.f_back
            importer[name] = f.f_globals.get("__name__") if f is not None else None
        return None
sys.meta_path.insert(0, _Spy())
error = None
try:
    importlib.import_module(sys.argv[1])
except BaseException as exc:
    error = "%s: %s" % (type(exc).__name__, exc)
print(json.dumps({"error": error, "loaded": {m: importer.get(m) for m in list(sys.modules)}}))
"""


def module_names(package_dir: Path, package: str) -> list[str]:
    """Dotted names of every module under ``package_dir`` (the package itself included), sorted.

    Found on disk (no import), so a module added later is checked without editing a list.
    """
    names = []
    for path in sorted(package_dir.rglob("*.py")):
        rel = path.relative_to(package_dir).with_suffix("")
        parts = [package, *rel.parts]
        if parts[-1] == "__init__":
            parts = parts[:-1]
        if "__pycache__" not in parts:
            names.append(".".join(parts))
    return sorted(set(names))


def import_report(module: str, extra_path: str | None = None, jit: bool = False,
                  timeout: float = 300.0) -> dict:
    """Import ``module`` alone in a fresh ``sys.executable``; {"error", "loaded": {name: importer}}.

    ``jit`` False sets ``REPATT_NO_JIT=1`` in the child: numba is then not imported, which
    saves most of a second per child; only ``repatt_ros.core.jit`` imports numba (checked
    below), so the project's own import graph is the same either way.
    """
    env = dict(os.environ, REPATT_NO_JIT="0" if jit else "1")
    if extra_path:
        env["PYTHONPATH"] = os.pathsep.join(p for p in (extra_path, env.get("PYTHONPATH")) if p)
    proc = subprocess.run([sys.executable, "-c", _CHILD, module], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=timeout)
    if proc.returncode != 0:
        return {"error": f"exit {proc.returncode}: {proc.stderr[-2000:]}", "loaded": {}}
    return json.loads(proc.stdout)


def _matches(name: str, prefixes) -> bool:
    return any(name == p or name.startswith(p + ".") for p in prefixes)


def _chain(name: str, loaded: dict, root: str) -> list[str]:
    """Return the importers from ``root`` down to ``name`` (``root -> ... -> name``), as far as known."""
    chain = [name]
    while len(chain) < 50:
        parent = loaded.get(chain[-1])
        if parent in (None, "__main__") or parent in chain:
            break
        chain.append(parent)
        if parent == root:
            break
    return chain[::-1]


def leaks(module: str, forbidden, report: dict) -> list[str]:
    """Problems of one import report: the import failed, or forbidden modules were loaded.

    Each forbidden module is named with the chain that imported it first, e.g.
    ``rclpy via pkg.a -> pkg.b -> rclpy``, and the list of project modules loaded
    (``repatt_ros.*``, ``sim_world.*``, the checked module's own package) is added to help find the culprit.
    """
    if report["error"]:
        return [f"{module}: importing it failed: {report['error']}"]
    loaded = report["loaded"]
    bad = sorted(m for m in loaded if _matches(m, forbidden))
    # report each forbidden root once: the outermost loaded name of each prefix
    roots = [m for m in bad if not any(m != o and m.startswith(o + ".") for o in bad)]
    out = [f"{module} loads {m} via {' -> '.join(_chain(m, loaded, module))}" for m in roots]
    if out:
        mine = ("repatt_ros", "sim_world", module.split(".")[0])
        project = sorted(m for m in loaded if m.split(".")[0] in mine)
        out.append(f"{module}: project modules loaded: {', '.join(project)}")
    return out


CORE_MODULES = module_names(ROOT / "repatt_ros" / "core", "repatt_ros.core")
COMMON_MODULES = module_names(ROOT / "repatt_ros" / "common", "repatt_ros.common")
ROS_MODULES = module_names(ROOT / "repatt_ros" / "ros", "repatt_ros.ros")
SIM_MODULES = module_names(ROOT / "sim_world", "sim_world")
WORLD_MODULES = [m for m in SIM_MODULES if _matches(m, WORLD_PREFIXES)]
EXPERIMENT_MODULES = module_names(ROOT / "repatt_ros" / "tools" / "experiments",
                                  "repatt_ros.tools.experiments")
EXPERIMENT_FORBIDDEN = ("rclpy",)


@pytest.fixture(scope="module")
def reports():
    """One fresh interpreter per module (core and sim_world), a few at a time."""
    modules = CORE_MODULES + COMMON_MODULES + SIM_MODULES + ROS_MODULES + EXPERIMENT_MODULES
    with ThreadPoolExecutor(max_workers=max(2, min(4, os.cpu_count() or 2))) as pool:
        return dict(zip(modules, pool.map(import_report, modules)))


def test_the_module_lists_are_complete():
    """Discovery finds the modules the layers are made of (a broken glob would check nothing)."""
    assert {"repatt_ros.core.policy", "repatt_ros.core.signals", "repatt_ros.core.params",
            "repatt_ros.core.robot_controller"} <= set(CORE_MODULES)
    assert {"sim_world.engine.kernels", "sim_world.engine.reference", "sim_world.bullet.world",
            "sim_world.rules", "sim_world.layouts", "sim_world.scenario"} <= set(WORLD_MODULES)
    assert {"sim_world.cli", "sim_world.snapshots"} <= set(SIM_MODULES) - set(WORLD_MODULES)
    assert {"repatt_ros.tools.experiments.cli", "repatt_ros.tools.experiments.reports.cells",
            "repatt_ros.tools.experiments.reproduction.report"} <= set(EXPERIMENT_MODULES)
    assert {"repatt_ros.common.cli", "repatt_ros.common.processes"} <= set(COMMON_MODULES)
    assert {"repatt_ros.ros.controller_group", "repatt_ros.ros.world_node",
            "repatt_ros.ros.controller_node"} <= set(ROS_MODULES)


def test_core_loads_neither_ros_nor_pybullet_nor_matplotlib_nor_the_worlds(reports):
    problems = [p for m in CORE_MODULES for p in leaks(m, CORE_FORBIDDEN, reports[m])]
    assert not problems, "\n".join(problems)


def test_sim_world_loads_no_rclpy(reports):
    problems = [p for m in SIM_MODULES for p in leaks(m, SIM_FORBIDDEN, reports[m])]
    assert not problems, "\n".join(problems)


def test_the_experiments_load_no_rclpy(reports):
    problems = [p for m in EXPERIMENT_MODULES for p in leaks(m, EXPERIMENT_FORBIDDEN, reports[m])]
    assert not problems, "\n".join(problems)


def test_the_ros_layer_loads_no_tool(reports):
    problems = [p for m in ROS_MODULES for p in leaks(m, ROS_FORBIDDEN, reports[m])]
    assert not problems, "\n".join(problems)


def test_the_shared_helpers_sit_at_the_bottom(reports):
    problems = [p for m in COMMON_MODULES for p in leaks(m, COMMON_FORBIDDEN, reports[m])]
    assert not problems, "\n".join(problems)


def test_world_modules_load_nothing_of_the_ros_layer_or_the_tools(reports):
    problems = [p for m in WORLD_MODULES for p in leaks(m, WORLD_FORBIDDEN, reports[m])]
    assert not problems, "\n".join(problems)


def test_the_reports_see_what_is_imported(reports):
    """Positive controls: the child does record real imports and their importers."""
    loaded = reports["sim_world.bullet.world"]["loaded"]
    assert "pybullet" in loaded and "repatt_ros.core.signals" in loaded
    assert loaded["sim_world.bullet.world"] == "__main__"
    policy = reports["repatt_ros.core.policy"]["loaded"]
    assert policy["repatt_ros.core.gradient_filter"] == "repatt_ros.core.policy"
    assert "numba" not in policy   # the children run without numba (see import_report)


def test_numba_changes_nothing_in_what_the_project_imports(reports):
    """The children skip numba; with it the same project modules load (numba is only in core.jit)."""
    def project(rep):
        return sorted(m for m in rep["loaded"] if m.split(".")[0] in ("repatt_ros", "sim_world"))
    with_numba = import_report("sim_world.bullet.world", jit=True)
    assert "numba" in with_numba["loaded"]
    assert project(with_numba) == project(reports["sim_world.bullet.world"])
    importers = [(str(p.relative_to(ROOT)), m) for pkg in ("repatt_ros", "sim_world")
                 for p in sorted((ROOT / pkg).rglob("*.py")) for m in _imports_of(p)
                 if _matches(m, ("numba",))]
    assert {path for path, _ in importers} == {"repatt_ros/core/jit.py"}


def _imports_of(path: Path):
    """Every module an import statement of ``path`` names, nested (lazy) imports included."""
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            yield node.module


#: folder -> the modules none of its files may import, even inside a function
STATIC_RULES = {"repatt_ros/core": CORE_FORBIDDEN, "repatt_ros/common": COMMON_FORBIDDEN,
                "sim_world": SIM_FORBIDDEN, "repatt_ros/ros": ROS_FORBIDDEN,
                "repatt_ros/tools/experiments": EXPERIMENT_FORBIDDEN}


def static_leaks(root: Path, rules=None) -> list[tuple[str, str]]:
    """(file, module) for every import statement under ``root`` that a folder's rule forbids."""
    return [(str(p.relative_to(root)), m) for folder, forbidden in (rules or STATIC_RULES).items()
            for p in sorted((root / folder).rglob("*.py")) for m in _imports_of(p)
            if _matches(m, forbidden)]


def test_no_lazy_import_of_a_higher_layer():
    """Imports inside functions run only when called, so the import test above cannot see them."""
    assert not static_leaks(ROOT)


@pytest.mark.parametrize("path, line", [
    ("sim_world/cli.py", "from repatt_ros.tools.cli_parser import OneLineParser"),
    ("sim_world/layouts.py", "from repatt_ros.tools.experiments.definitions import COLUMN_PARAMS"),
    ("repatt_ros/ros/wire/protocol.py", "from repatt_ros.tools.swarm.cli import main"),
    ("repatt_ros/tools/experiments/platforms.py", "from rclpy.node import Node"),
    ("repatt_ros/ros/controller_group.py", "from repatt_ros.tools.cli_parser import OneLineParser"),
])
def test_an_import_put_back_is_found(tmp_path, path, line):
    """On a copy of the tree with one of the old upward imports put back, the check names it."""
    copy = tmp_path / path
    copy.parent.mkdir(parents=True)
    text = (ROOT / path).read_text()
    copy.write_text(text.replace("from __future__ import annotations\n",
                                 f"from __future__ import annotations\n\n{line}\n", 1))
    folder = next(f for f in sorted(STATIC_RULES, key=len, reverse=True) if path.startswith(f + "/"))
    rules = {folder: STATIC_RULES[folder]}
    assert static_leaks(tmp_path, rules) == [(path, line.split()[1])]
    assert static_leaks(ROOT, rules) == []


# --- the checker can fail ---------------------------------------------------------------

def _write_package(tmp_path: Path) -> Path:
    """``leaky``: ``a`` imports ``b`` imports sim_world (a world), ``c`` imports a fake rclpy.

    ``ok`` imports json only, ``broken`` raises.
    """
    pkg = tmp_path / "leaky"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("import leaky.b\n")
    (pkg / "b.py").write_text("from sim_world.rules import goal_count\n")
    (pkg / "c.py").write_text("def f():\n    pass\n\nimport rclpy\n")
    (pkg / "ok.py").write_text("import json\n")
    (pkg / "broken.py").write_text("raise RuntimeError('boom')\n")
    fake = tmp_path / "rclpy"   # shadows any real rclpy: the test needs no ROS
    fake.mkdir()
    (fake / "__init__.py").write_text("")
    return pkg


def test_the_checker_names_the_leak_and_its_chain(tmp_path):
    pkg = _write_package(tmp_path)
    names = module_names(pkg, "leaky")
    assert names == ["leaky", "leaky.a", "leaky.b", "leaky.broken", "leaky.c", "leaky.ok"]
    found = {m: leaks(m, CORE_FORBIDDEN, import_report(m, extra_path=str(tmp_path))) for m in names}
    assert found["leaky"] == [] and found["leaky.ok"] == []
    assert found["leaky.a"][0] == "leaky.a loads sim_world via leaky.a -> leaky.b -> sim_world"
    assert "leaky.b" in found["leaky.a"][1] and "sim_world.rules" in found["leaky.a"][1]
    assert found["leaky.b"][0] == "leaky.b loads sim_world via leaky.b -> sim_world"
    assert found["leaky.c"][0] == "leaky.c loads rclpy via leaky.c -> rclpy"
    assert "importing it failed" in found["leaky.broken"][0] and "boom" in found["leaky.broken"][0]
    # only the rule's own modules count: sim_world is allowed where only rclpy is forbidden
    assert leaks("leaky.a", SIM_FORBIDDEN, import_report("leaky.a", extra_path=str(tmp_path))) == []


# --- package metadata --------------------------------------------------------------------

def test_package_xml_is_format_3_ament_python():
    root = ET.parse(ROOT / "package.xml").getroot()
    assert root.tag == "package" and root.get("format") == "3"
    assert root.findtext("name") == "repatt_ros"
    assert root.find("export/build_type").text == "ament_python"
    deps = {e.text for e in root.findall("exec_depend")}
    assert {"rclpy", "std_msgs", "geometry_msgs", "nav_msgs"} <= deps
    assert (ROOT / "resource" / "repatt_ros").exists()


def test_ros_wheels_are_not_install_requires():
    setup = (ROOT / "setup.py").read_text()
    assert "ros-jazzy" not in setup.split("install_requires")[1].split("]")[0]
    for script in ("repatt-sim = sim_world.cli:main", "repatt-swarm = repatt_ros.tools.swarm:main",
                   "repatt-experiments =", "repatt-fit-sound =", "repatt-mic =", "repatt-replay =",
                   "controller_node =", "world_node =", "mic_driver_node =", "kobuki_bridge ="):
        assert script in setup, script


#: files allowed to name the import path, and why: bench/ab.py puts each exported revision's
#: own tree first on its children's PYTHONPATH (what it measures), never this checkout
IMPORT_PATH_ALLOWED = {"bench/ab.py"}


def test_bench_and_scripts_edit_no_import_path():
    """bench/ and scripts/ run with the installed package (``make setup``), not by editing the path."""
    bad = [f"{p.relative_to(ROOT)}:{k}" for folder in ("bench", "scripts")
           for p in sorted((ROOT / folder).glob("*.py"))
           if p.relative_to(ROOT).as_posix() not in IMPORT_PATH_ALLOWED
           for k, line in enumerate(p.read_text().splitlines(), 1)
           if "sys.path" in line or "PYTHONPATH" in line]
    assert not bad, bad
