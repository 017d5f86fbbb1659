"""repatt_ros: ament_python package (colcon) that also installs with pip.

On a robot with a distribution ROS 2, ``colcon build`` uses package.xml for the
ROS dependencies; the pip-only ROS 2 wheels of a desktop set-up are listed in
requirements-ros.txt (installed by ``make setup``), never in install_requires.
"""
import os

from setuptools import find_packages, setup

PACKAGE = "repatt_ros"


def tree(folder, dest):
    """Return data_files entries installing every file under ``folder`` below ``dest``.

    The folder structure is kept: ``config/experiments/x.yaml`` goes to
    ``dest/experiments/x.yaml``.  Hidden files and ``__pycache__`` are skipped.
    """
    entries = []
    for dirpath, dirnames, filenames in os.walk(folder):
        dirnames[:] = sorted(d for d in dirnames if not d.startswith(".") and d != "__pycache__")
        files = sorted(os.path.join(dirpath, f) for f in filenames if not f.startswith("."))
        if files:
            rel = os.path.relpath(dirpath, folder)
            entries.append((dest if rel == "." else os.path.join(dest, rel), files))
    return sorted(entries)


def package_files(package_dir, folder):
    """Return every file under ``package_dir/folder``, relative to ``package_dir`` (package_data)."""
    return [os.path.relpath(path, package_dir) for _, files in tree(os.path.join(package_dir, folder), "")
            for path in files]


setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(include=["repatt_ros", "repatt_ros.*", "sim_world", "sim_world.*"]),
    # The worlds and the URDF are package data: the code finds them next to its modules
    # (sim_world/layouts.py, sim_world/bullet/world.py), in any install.
    package_data={"sim_world": package_files("sim_world", "worlds"),
                  "sim_world.bullet": package_files("sim_world/bullet", "urdf")},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        # Every file under config/ (node yaml files, params.yaml, experiments/*.yaml), found
        # by repatt_ros.core.params.config_dir() in share/repatt_ros/config.
        *tree("config", "share/" + PACKAGE + "/config"),
        # The URDF also where ROS tools look for it: $(find-pkg-share repatt_ros)/urdf.
        *tree("sim_world/bullet/urdf", "share/" + PACKAGE + "/urdf"),
    ],
    python_requires=">=3.10",
    install_requires=["numpy", "pyyaml", "tqdm", "matplotlib"],
    extras_require={
        "fast": ["numba"],
        "analysis": ["scipy"],
        "sim": ["pybullet"],
        "record": ["mcap", "mcap-ros2-support"],
        "render": ["imageio-ffmpeg", "pillow"],
        "test": ["pytest"],
    },
    zip_safe=True,
    maintainer="repatt_ros developers",
    maintainer_email="repatt@example.org",
    description="Rep-Att swarm foraging: controller core, fast engine, ROS 2 nodes",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "repatt-sim = sim_world.cli:main",
            "repatt-experiments = repatt_ros.tools.experiments.cli:main",
            "controller_node = repatt_ros.ros.controller_node:main",
            "repatt-swarm = repatt_ros.tools.swarm:main",
            "repatt-turtlebot2 = repatt_ros.tools.turtlebot2:main",
            "world_node = repatt_ros.ros.world_node:main",
            "repatt-fit-sound = repatt_ros.tools.sound_fit.cli:main",
            "repatt-replay = repatt_ros.tools.replay.cli:main",
            "kobuki_bridge = repatt_ros.ros.kobuki_bridge:main",
            "mic_driver_node = repatt_ros.ros.mic_driver_node:main",
            "repatt-mic = repatt_ros.tools.mic_cli:main",
        ],
    },
)
