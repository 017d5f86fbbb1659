"""package.xml against the code: every third-party import has its rosdep key or is keyless.

The installed packages (``repatt_ros/``, ``sim_world/``) are scanned for imports: ``import``
statements (also those inside functions), the ``pkg/msg/Name`` message types imported with
importlib, and module constants ``*_PACKAGE`` naming a ROS package.  Each top-level module
maps to a rosdep key in :data:`ROSDEP_KEYS`, or is in :data:`KEYLESS`: pip packages without a
usable key, which README.md lists for a robot (``pip install ...``).  A new import that is in
neither fails the test: give it its key in package.xml, or add it to KEYLESS and the README.
"""
import ast
from pathlib import Path
import re
import sys

from catkin_pkg.package import parse_package
import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("repatt_ros", "sim_world")

#: import name -> rosdep key (of rosdistro's rosdep/python.yaml, base.yaml, or a ROS package)
ROSDEP_KEYS = {
    "numpy": "python3-numpy",
    "yaml": "python3-yaml",
    "scipy": "python3-scipy",
    "matplotlib": "python3-matplotlib",
    "tqdm": "python3-tqdm",
    "PIL": "python3-pil",
    "pybullet": "python3-pybullet-pip",
    "pybullet_utils": "python3-pybullet-pip",
    "sounddevice": "python3-sounddevice-pip",
    "rclpy": "rclpy",
    "ament_index_python": "ament_index_python",
}
#: keys a key needs beside it (libraries loaded at run time, not imported)
COMPANION_KEYS = {"python3-sounddevice-pip": ["portaudio19-dev"]}
#: import name -> pip package, for third-party imports without a rosdep key that works on
#: Ubuntu 24.04 (ROS 2 Jazzy); README.md says how a robot installs them
KEYLESS = {
    "numba": "numba",  # optional (speed): python3-numba has no Ubuntu noble entry
    "mcap": "mcap",
    "mcap_ros2": "mcap-ros2-support",
    "lz4": "lz4",  # optional: lz4-compressed MCAP chunks
    "zstandard": "zstandard",  # optional: zstd-compressed MCAP chunks
    "imageio_ffmpeg": "imageio-ffmpeg",  # optional: repatt-replay --video
    "distributed": "distributed",  # optional: repatt-experiments run --dask
    "foxglove": "foxglove-sdk",  # optional: the live view
    "websockets": "websockets",
}
#: exec_depend keys that no import needs and that stay all the same
UNIMPORTED_KEYS = set()
OWN = {"repatt_ros", "sim_world"}
MSG_TYPE = re.compile(r"^([a-z][a-z0-9_]*)/(?:msg/)?[A-Z]\w*$")


def is_ros_package(name):
    """Tell whether ``name`` is a ROS message / interface package (its rosdep key is its name)."""
    return name.endswith(("_msgs", "_interfaces"))


def project_imports():
    """Return {top-level module: sorted files importing it} for the third-party imports."""
    found = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            tree = ast.parse(path.read_text(), filename=str(path))
            names = []
            for node in ast.walk(tree):
                if isinstance(node, ast.Import):
                    names += [alias.name for alias in node.names]
                elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                    names.append(node.module)
                elif isinstance(node, ast.Constant) and isinstance(node.value, str):
                    match = MSG_TYPE.match(node.value)
                    if match and is_ros_package(match.group(1)):
                        names.append(match.group(1))
                elif isinstance(node, ast.Assign) and isinstance(node.value, ast.Constant):
                    if any(isinstance(t, ast.Name) and t.id.endswith("_PACKAGE") for t in node.targets) \
                            and isinstance(node.value.value, str) and is_ros_package(node.value.value):
                        names.append(node.value.value)
            for name in names:
                top = name.split(".")[0]
                if top not in sys.stdlib_module_names and top not in OWN and top != "__future__":
                    found.setdefault(top, set()).add(path.relative_to(ROOT).as_posix())
    return {k: sorted(v) for k, v in found.items()}


def key_of(module):
    """Return the rosdep key of ``module``, None if it is keyless; KeyError if unknown."""
    if module in ROSDEP_KEYS:
        return ROSDEP_KEYS[module]
    if is_ros_package(module):
        return module
    if module in KEYLESS:
        return None
    raise KeyError(module)


@pytest.fixture(scope="module")
def package():
    return parse_package(str(ROOT / "package.xml"))


def test_the_scan_finds_the_imports_it_must():
    imports = project_imports()
    # plain, lazy (inside a function), importlib message types and the *_PACKAGE constant
    assert "repatt_ros/tools/replay/rendering.py" in imports["PIL"]
    assert "repatt_ros/ros/wire/protocol.py" in imports["rosgraph_msgs"]
    assert "repatt_ros/ros/kobuki_bridge.py" in imports["kobuki_ros_interfaces"]
    assert "sim_world/bullet/world.py" in imports["pybullet"]
    assert "pytest" not in imports and "yaml" in imports


def test_every_third_party_import_has_a_key_or_is_keyless(package):
    declared = {d.name for d in package.exec_depends}
    unknown = {m: files for m, files in project_imports().items() if m not in ROSDEP_KEYS
               and m not in KEYLESS and not is_ros_package(m)}
    assert not unknown, (f"imports without a rosdep key or a KEYLESS entry: {unknown}; add the key "
                         "to package.xml and ROSDEP_KEYS, or the pip package to KEYLESS and README.md")
    missing = {}
    for module, files in project_imports().items():
        key = key_of(module)
        for k in ([key] if key else []) + COMPANION_KEYS.get(key, []):
            if k not in declared:
                missing[k] = files
    assert not missing, f"package.xml lacks <exec_depend> for {missing}"


def test_every_exec_depend_is_needed(package):
    needed = set(UNIMPORTED_KEYS)
    for module in project_imports():
        key = key_of(module)
        if key:
            needed |= {key, *COMPANION_KEYS.get(key, [])}
    extra = {d.name for d in package.exec_depends} - needed
    assert not extra, f"exec_depend without an import needing it: {sorted(extra)}"


def test_readme_says_how_to_install_the_keyless_packages():
    """The install page the README links to (docs/real_robot.md) names every keyless package."""
    readme = (ROOT / "README.md").read_text()
    assert "docs/real_robot.md" in readme
    page = (ROOT / "docs" / "real_robot.md").read_text()
    for module, pip_name in KEYLESS.items():
        if module in project_imports():
            assert pip_name in page, f"docs/real_robot.md does not say how a robot gets {pip_name} ({module})"


def test_package_metadata(package):
    package.validate()
    assert package.name == "repatt_ros" and package.package_format == 3
    assert [e.content for e in package.exports if e.tagname == "build_type"] == ["ament_python"]
    assert package.licenses == ["Apache-2.0"]
    assert "Apache License" in (ROOT / "LICENSE").read_text() and \
        "Version 2.0, January 2004" in (ROOT / "LICENSE").read_text()
    setup_py = (ROOT / "setup.py").read_text()
    assert f'version="{package.version}"' in setup_py and 'license="Apache-2.0"' in setup_py
    # the linter tests of the ament_python template have their test_depend
    assert {"ament_flake8", "ament_pep257", "python3-pytest"} <= {d.name for d in package.test_depends}
