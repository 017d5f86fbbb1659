"""Package layout promises: core free of rclpy/pybullet, valid package.xml, entry points."""
import ast
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CORE = sorted(str(p.relative_to(ROOT)) for p in (ROOT / "repatt_ros" / "core").glob("*.py")) + [
    "sim_world/engine/kernels.py", "sim_world/engine/simulation.py", "sim_world/engine/reference.py",
    "sim_world/scenario.py", "sim_world/layouts.py"]


def imported_modules(path):
    tree = ast.parse((ROOT / path).read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            yield node.module.split(".")[0]


def test_core_imports_neither_rclpy_nor_pybullet():
    for path in CORE:
        mods = set(imported_modules(path))
        assert not mods & {"rclpy", "pybullet", "pybullet_utils"}, path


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


def test_each_equation_exists_once():
    """exp(-alpha d) and the linear ramp are written in signals.py only."""
    hits = {}
    for path in [*ROOT.glob("repatt_ros/**/*.py"), *ROOT.glob("sim_world/**/*.py")]:
        text = path.read_text()
        for needle in ("math.exp(-", "(c_max - d) / c_max"):
            if needle in text:
                hits.setdefault(needle, []).append(path.name)
    assert hits == {"math.exp(-": ["signals.py"], "(c_max - d) / c_max": ["signals.py"]}
