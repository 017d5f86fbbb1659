"""``repatt-turtlebot2``'s plan: which processes a run starts, with which arguments.

On the robot (:func:`robot_plan`): the Kobuki driver (``kobuki_node``'s
``kobuki_ros_node``, where the ament index has it), ``kobuki_bridge``,
``mic_driver_node``, ``ros2 bag record`` of :data:`BAG_TOPICS` (where ``ros2`` and
rosbag2's MCAP storage are installed; else the project's recorder writes them to
run.mcap), the monitor and ``controller_node``, every node with the one parameter file.
In simulation (:func:`sim_plan`): the project's recorder, ``world_node`` free-running
in place of the robot, the bridge and the microphone (on one params file of
:func:`sim_world_params`: the arena of the controller's virtual walls plus a margin, the
speaker of SPEC experiment 5, the controller's robot and signal parameters) and the same
``controller_node``.

Nothing here imports rclpy: the plan is made before any ROS process starts.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import os
from pathlib import Path
import shutil
import sys

import yaml

from repatt_ros.core.params import load_params, ParamError
from repatt_ros.core.run_params import WORLD_KEYS
from repatt_ros.ros.wire import topics
from repatt_ros.tools.swarm.processes import ros_arg

#: the robot of a Turtlebot2 run (its namespace /robot_0)
ROBOT = 0
NS = topics.robot_namespace(ROBOT)
#: the topics a real run records (README "Record"): ``ros2 bag record`` takes the names,
#: the project's recorder their ``pkg/msg/Name`` types
BAG_TOPICS = {**{topics.robot_topic(ROBOT, t): topics.TYPE_NAMES[t] for t in (
    topics.ODOM, topics.BUMPER, topics.MIC_REPULSION, topics.MIC_ATTRACTION)},
    f"{NS}/mic/intensity": "std_msgs/msg/Float32", f"{NS}/mic/intensity_db": "std_msgs/msg/Float32",
    **{topics.robot_topic(ROBOT, t): topics.TYPE_NAMES[t] for t in topics.OUTPUTS},
    "/odom": "nav_msgs/msg/Odometry", "/events/bumper": "kobuki_ros_interfaces/msg/BumperEvent",
    "/commands/velocity": "geometry_msgs/msg/Twist", "/rosout": "rcl_interfaces/msg/Log",
    "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray"}
#: m of floor the simulated arena adds on each side of the virtual walls (odometry drifts:
#: README "keep the floor clear a little beyond the virtual walls")
SIM_MARGIN_M = 1.0
#: the Kobuki driver: (package, executable, node name the parameter file's key matches)
KOBUKI = ("kobuki_node", "kobuki_ros_node", "kobuki")
#: subscribers a rehearsal's world_node and controller_node wait for on each of their output
#: topics (``wait_for_subscribers``): the world's clock starts once the controller and the
#: recorder listen, the controller listens once the world and the recorder hear it, so that the
#: log holds the controller's every step and ``repatt-replay check --no-lockstep`` re-runs it
SIM_SUBSCRIBERS = 2


@dataclass
class Step:
    """One process of the plan: ``name`` (the output prefix) and ``argv``.

    ``ready``: the line to wait for before the next one starts ("" = none); ``stage``: the
    order of stopping (0 the controller, 1 the other nodes, 2 the recorders).
    """

    name: str
    argv: list[str]
    ready: str = ""
    stage: int = 1


@dataclass
class Plan:
    steps: list[Step] = field(default_factory=list)
    skipped: list[tuple[str, str]] = field(default_factory=list)   # (what, why)
    log: str = ""                     # the log's name in the output folder
    world: dict = field(default_factory=dict)     # sim: the world node's parameters


def find_ros_executable(package: str, executable: str) -> str | None:
    """Return ``<prefix>/lib/<package>/<executable>`` as ``ros2 run`` finds it, or None.

    The first prefix of AMENT_PREFIX_PATH that has it.
    """
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        path = Path(prefix) / "lib" / package / executable
        if prefix and path.is_file() and os.access(path, os.X_OK):
            return str(path)
    return None


def has_ros_package(package: str) -> bool:
    """Return True when the ament index (AMENT_PREFIX_PATH) lists ``package``."""
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix and (Path(prefix) / "share/ament_index/resource_index/packages" / package).exists():
            return True
    return False


def node_argv(module: str, params_file: Path, extra: dict | None = None) -> list[str]:
    """Return ``python -m repatt_ros.ros.<module>`` in /robot_0 with the parameter file.

    ``extra``: more parameters (-p name:=value).
    """
    argv = [sys.executable, "-m", f"repatt_ros.ros.{module}", "--ros-args", "-r", f"__ns:={NS}",
            "--params-file", str(params_file)]
    for k, v in (extra or {}).items():
        argv += ["-p", f"{k}:={ros_arg(v)}"]
    return argv


def recorder_argv(out: Path, mode: str, record: bool, metadata: Path | None,
                  reset_odometry: bool = False) -> list[str]:
    argv = [sys.executable, "-m", "repatt_ros.tools.turtlebot2.recorder", "--mode", mode]
    if reset_odometry:
        argv += ["--reset-odometry"]
    if record:
        argv += ["--record", str(out / "run.mcap")]
    if metadata is not None:
        argv += ["--metadata", str(metadata)]
    return argv


def robot_plan(params_file: Path, out: Path, controller: dict, record: bool, kobuki: bool,
               metadata: Path | None) -> Plan:
    """Return the processes of a run on the robot; ``controller``: extra controller parameters."""
    plan = Plan()
    exe = find_ros_executable(*KOBUKI[:2]) if kobuki else None
    if exe:
        plan.steps.append(Step("kobuki", [exe, "--ros-args", "-r", f"__node:={KOBUKI[2]}",
                                          "--params-file", str(params_file)]))
    else:
        plan.skipped.append(("kobuki", "--no-kobuki" if not kobuki else
                             f"{KOBUKI[0]}/{KOBUKI[1]} not in the ament index (AMENT_PREFIX_PATH); "
                             "start the driver yourself"))
    plan.steps.append(Step("bridge", node_argv("kobuki_bridge", params_file)))
    plan.steps.append(Step("mic", node_argv("mic_driver_node", params_file)))
    bag = record and shutil.which("ros2") and has_ros_package("rosbag2_storage_mcap")
    if bag:
        plan.steps.append(Step("bag", ["ros2", "bag", "record", "-s", "mcap", "-o", str(out / "bag"),
                                       *BAG_TOPICS], ready="Recording", stage=2))
        plan.log = "bag"
    elif record:
        plan.skipped.append(("ros2 bag record", "no ros2 with rosbag2_storage_mcap here; the "
                             "project's recorder writes run.mcap"))
        plan.log = "run.mcap"
    else:
        plan.skipped.append(("recording", "--no-record"))
    plan.steps.append(Step("recorder" if record and not bag else "monitor",
                           recorder_argv(out, "robot", record and not bag, metadata, bool(exe)),
                           ready="listening", stage=2))
    plan.steps.append(Step("controller", node_argv("controller_node", params_file, controller),
                           stage=0))
    return plan


def controller_entry(params_file: Path) -> dict:
    """Return robot_0's controller parameters from a ROS 2 parameter file, as a log's metadata holds them.

    The ``ros__parameters`` of its ``/robot_0/controller_node``, ``/**/controller_node`` or
    ``controller_node`` key, nested keys flattened to ROS's dotted names: node parameters
    (config/controller_node.yaml defaults filled in) at the top, the core keys
    (``section.key``) under ``params`` -- the layout of
    :func:`repatt_ros.tools.replay.checking.controllers_from_params_file`, without its
    imports (mcap, the controller core), which a robot without the analysis tools lacks.
    ParamError says what is wrong with the file.
    """
    from repatt_ros.ros.node_params import CONTROLLER_KEYS, node_defaults  # lazy: rclpy (node_params)
    try:
        data = yaml.safe_load(Path(params_file).read_text()) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise ParamError(f"--params {params_file}: {exc}") from None
    section = next((data[k].get("ros__parameters", {}) for k in (
        f"{NS}/controller_node", "/**/controller_node", "controller_node")
        if isinstance(data.get(k), dict)), None)
    if section is None:
        raise ParamError(f"--params {params_file}: no controller_node section")
    flat, todo = {}, [("", section)]
    while todo:
        prefix, d = todo.pop()
        for k, v in d.items():
            if isinstance(v, dict):
                todo.append((f"{prefix}{k}.", v))
            else:
                flat[f"{prefix}{k}"] = v
    core = {k: v for k, v in flat.items() if k in CONTROLLER_KEYS}
    node = {**node_defaults("controller_node"), **{k: v for k, v in flat.items() if k not in core}}
    return {"namespace": NS, **node, "robot_id": ROBOT, "params": core}


def sim_world_params(entry: dict, seed: int, margin: float = SIM_MARGIN_M, extra: dict | None = None):
    """Return the world's Params (validated here, once) for a rehearsal of the controller ``entry``.

    ``entry``: a :func:`controller_entry` (node parameters plus ``params``, core keys).

    One robot, no targets, the run seed ``seed``; the arena (centred on odom's origin, where
    the robot starts facing +x, as the driver does) covers the virtual walls' rectangle plus
    ``margin`` m on each side, so the virtual walls, not the world's, keep the robot in;
    the static attraction speaker of config/params.yaml (world.source_x, source_y: (-1.5,
    0) m); every key of the controller's that the world reads too (robot.*, signal.*,
    controller.variant, view_range, pickup_margin, world.nest_radius:
    :data:`repatt_ros.core.run_params.WORLD_KEYS`), so that the world moves, hears and
    grants pick-ups as the controller expects; ``extra``: world keys on top (under the
    robots, targets, size and seed above).  The world node reads them from one params file
    (:func:`repatt_ros.core.run_params.write_params_file`, its ``params_file``).
    """
    core = dict(entry.get("params", {}))
    half_x = abs(entry["virtual_walls_center_x"]) + entry["virtual_walls_size_x"] / 2 + margin
    half_y = abs(entry["virtual_walls_center_y"]) + entry["virtual_walls_size_y"] / 2 + margin
    keys = {k: v for k, v in core.items() if k in WORLD_KEYS}      # what the world reads of them
    keys.update({"world.arena_height": 2 * half_y, "world.start_mode": "pose", "world.start_x": 0.0,
                 "world.start_y": 0.0, "world.start_heading_deg": 0.0,
                 "world.source_signal": "attraction"})
    keys.update(extra or {})
    keys.update({"world.robots": 1, "world.targets": 0, "world.size": 2 * half_x, "run.seed": int(seed)})
    return load_params(overrides=keys)


def sim_plan(params_file: Path, out: Path, controller: dict, world: dict,
             metadata: Path | None) -> Plan:
    """Return the processes of a rehearsal: recorder, world_node (``world``: its parameters), controller_node.

    The world gets ``wait_for_subscribers`` :data:`SIM_SUBSCRIBERS` on top of ``world``
    (``plan.world`` has it).  The controller gets the parameter file as on the robot, plus
    ``use_sim_time`` (the world's ``/clock``), the world's frame prefix ``robot_0/`` and
    ``wait_for_subscribers`` :data:`SIM_SUBSCRIBERS` too: it subscribes to its inputs once
    the world and the recorder listen to each of its outputs, and the world starts its
    clock once the controller and the recorder listen to each of its, so the log holds
    every step of the controller from step 0.
    """
    world = {**world, "wait_for_subscribers": SIM_SUBSCRIBERS}
    plan = Plan(log="run.mcap", world=world)
    plan.skipped += [(name, "--sim: world_node in its place") for name in (
        "kobuki", "kobuki_bridge", "mic_driver_node", "ros2 bag record")]
    plan.steps.append(Step("recorder", recorder_argv(out, "sim", True, metadata), ready="listening",
                           stage=2))
    plan.steps.append(Step("world", [sys.executable, "-m", "repatt_ros.ros.world_node", "--ros-args",
                                     *[a for k, v in world.items()
                                       for a in ("-p", f"{k}:={ros_arg(v)}")]]))
    plan.steps.append(Step("controller", node_argv("controller_node", params_file,
                                                   {**controller, "use_sim_time": True,
                                                    "frame_prefix": topics.robot_frame_prefix(ROBOT),
                                                    "wait_for_subscribers": SIM_SUBSCRIBERS}),
                           stage=0))
    return plan
