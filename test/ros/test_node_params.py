"""Node parameters through the schema (repatt_ros.ros.node_params).

Descriptors and checks, by real parameter-service calls from another node on loopback, as ``ros2 param`` makes
them.
"""
import math

import pytest

rclpy = pytest.importorskip("rclpy")
from rcl_interfaces.msg import ParameterType  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter, parameter_value_to_python  # noqa: E402
from rclpy.parameter_client import AsyncParameterClient  # noqa: E402

from helpers import CheckSpy, service_answer, SpinThread, wait_until  # noqa: E402
from repatt_ros.core.params import config_dir, load_params, ParamError, SCHEMA  # noqa: E402
from repatt_ros.core.run_params import FLAG_KEYS, write_params_file  # noqa: E402
from repatt_ros.ros import node_params as np_  # noqa: E402
from repatt_ros.ros.controller_node import ControllerNode  # noqa: E402

NS = "/robot_5"
REMOTE = f"{NS}/controller_node"


class Remote:
    """A node under test and a separate 'ros2 param' node talking to it over the parameter services.

    Both spun by one executor in a thread.
    """

    def __init__(self, node, remote_name):
        self.node = node
        self.cli_node = rclpy.create_node("param_cli")
        self.client = AsyncParameterClient(self.cli_node, remote_name)
        self.spin = SpinThread(SingleThreadedExecutor(), (node, self.cli_node))
        assert self.client.wait_for_services(timeout_sec=120.0), "parameter services not found"
        # one answer from each service the tests call, asked again until it comes (a service
        # just discovered can lose a call: helpers.service_answer); after it the endpoints
        # of both directions have matched, so each call of a test is sent once (a set sent
        # twice would be checked twice)
        for send in (self.client.describe_parameters, self.client.get_parameters,
                     self.client.set_parameters, self.client.set_parameters_atomically):
            service_answer(lambda send=send: send([]), what=f"a first answer of {send.__name__}")

    def call(self, future, timeout=120.0):
        wait_until(future.done, timeout, "a parameter service answer")
        return future.result()

    def describe(self, *names):
        return {d.name: d for d in self.call(self.client.describe_parameters(list(names))).descriptors}

    def get(self, name):
        return parameter_value_to_python(self.call(self.client.get_parameters([name])).values[0])

    def set(self, **values):  # noqa: A003 - as rclpy's set_parameters
        params = [Parameter(k.replace("__", "."), value=v) for k, v in values.items()]
        return self.call(self.client.set_parameters(params)).results

    def set_atomically(self, **values):
        params = [Parameter(k.replace("__", "."), value=v) for k, v in values.items()]
        return self.call(self.client.set_parameters_atomically(params)).result

    def close(self):
        self.spin.close()                 # the spin thread done before its nodes are destroyed
        self.cli_node.destroy_node()
        self.node.destroy_node()


@pytest.fixture
def remote(ros):
    r = Remote(ControllerNode(namespace=NS, parameter_overrides=[
        Parameter("robot_id", value=5), Parameter("watchdog_timeout", value=30.0)]), REMOTE)
    yield r
    r.close()


def test_describe_shows_unit_range_and_read_only(remote):
    d = remote.describe("robot.speed", "signal.queue", "robot_id", "watchdog_timeout", "nest_x",
                        "controller.variant")
    speed = d["robot.speed"]
    assert "m/s" in speed.description and "straight-line speed" in speed.description
    assert speed.type == ParameterType.PARAMETER_DOUBLE and not speed.read_only
    assert [(r.from_value, r.to_value) for r in speed.floating_point_range] == [(0.0, 10.0)]
    assert speed.additional_constraints == "float in (0, 10] m/s"       # the open end, exactly
    assert list(speed.integer_range) == []
    queue = d["signal.queue"]
    assert queue.type == ParameterType.PARAMETER_INTEGER and not queue.read_only
    assert [(r.from_value, r.to_value) for r in queue.integer_range] == [(1, 100000)]
    assert queue.additional_constraints == "int in [1, 100000] readings"
    rid = d["robot_id"]
    assert rid.read_only and rid.type == ParameterType.PARAMETER_INTEGER
    assert [(r.from_value, r.to_value) for r in rid.integer_range] == [(0, 2**63 - 1)]
    assert "robot's index" in rid.description
    wd = d["watchdog_timeout"]                                 # one finite end: [0, inf]
    assert [(r.from_value, r.to_value) for r in wd.floating_point_range] == [(0.0, math.inf)]
    assert wd.additional_constraints == "float in (0, inf] s" and not wd.read_only
    assert list(d["nest_x"].floating_point_range) == [] and d["nest_x"].read_only   # no finite end
    assert d["controller.variant"].additional_constraints.startswith("one of random_walk, ")
    # the node's own describe_parameters gives the same
    own = remote.node.describe_parameters(["robot.speed"])[0]
    assert (own.description, own.additional_constraints) == (speed.description,
                                                             speed.additional_constraints)


def test_bad_changes_are_refused_naming_the_key_and_change_nothing(remote):
    node = remote.node
    before = node.robot
    for name, value, reason in [
            ("robot.speed", 0.0, "robot.speed: 0.0 is out of range; expected float in (0, 10] m/s"),
            ("robot.speed", 12.0, "robot.speed: 12.0 is out of range; expected float in (0, 10] m/s"),
            ("robot.speed", "fast", "robot.speed: 'fast' is not a number"),
            ("signal.queue", 0, "signal.queue: 0 is out of range; expected int in [1, 100000]"),
            ("controller.variant", "fastest", "controller.variant: 'fastest' is not allowed"),
            ("robot_id", 6, "robot_id: fixed at start-up (restart the node)"),
            ("lockstep", True, "lockstep: fixed at start-up (restart the node)"),
            ("watchdog_timeout", -1.0, "watchdog_timeout: -1.0 is out of range"),
            ("virtual_walls_size_x", 0.3, "virtual_walls_size_x: 0.3 is out of range; expected > "
                                          "2 * robot.radius = 0.354 m")]:
        res, = remote.set(**{name.replace(".", "__"): value})
        assert not res.successful and res.reason.startswith(reason), (name, res.reason)
    assert remote.get("robot.speed") == 0.605 and remote.get("signal.queue") == 1
    assert remote.get("robot_id") == 5 and remote.get("watchdog_timeout") == 30.0
    assert node.robot is before and node.params.robot.speed == 0.605 and node.core.queue == 1
    # all or nothing: a radius that the walls no longer fit takes the good change down with it
    res = remote.set_atomically(robot__radius=2.0, robot__speed=0.3)
    assert not res.successful and res.reason.startswith("virtual_walls_size_y: 3 is out of range")
    assert remote.get("robot.radius") == 0.177 and remote.get("robot.speed") == 0.605


def test_good_changes_are_applied(remote):
    node = remote.node
    res, = remote.set(robot__speed=0.3)
    assert res.successful
    assert remote.get("robot.speed") == 0.3
    assert node.params.robot.speed == 0.3 and node.core.speed == 0.3   # a fresh controller
    res, = remote.set(virtual_walls=True)
    assert res.successful and node.robot.virtual_walls is not None
    assert node.robot.virtual_walls.size_x == 5.0
    res = remote.set_atomically(virtual_walls_size_x=4.0, watchdog_timeout=2.0)
    assert res.successful and node.robot.virtual_walls.size_x == 4.0
    assert node.get_parameter("watchdog_timeout").value == 2.0


def test_a_change_at_run_time_is_checked_once_and_a_bad_one_refused_with_the_reason(remote, monkeypatch):
    spy = CheckSpy(monkeypatch)
    res, = remote.set(signal__queue=7)                  # ros2 param set, by the service
    assert res.successful and remote.node.params.signal.queue == 7 == remote.node.core.queue
    assert spy.keys == ["signal.queue"]                 # once: not again in the callback
    res = remote.set_atomically(signal__queue=0)
    assert not res.successful
    assert res.reason == "signal.queue: 0 is out of range; expected int in [1, 100000] readings"
    assert spy.keys == ["signal.queue"] * 2 and remote.get("signal.queue") == 7
    spy.keys.clear()
    assert remote.node.set_parameters([Parameter("robot.speed", value=0.5)])[0].successful
    assert spy.keys == ["robot.speed"] and remote.node.params.robot.speed == 0.5


def test_given_params_are_taken_whole_and_unchecked(ros, monkeypatch):
    params = load_params(overrides={"controller.gain_attract": 5.0, "signal.queue": 9})
    spy = CheckSpy(monkeypatch)
    node = ControllerNode(namespace="/robot_7", params=params, parameter_overrides=[
        Parameter("robot_id", value=7)])
    try:
        assert spy.schema() == []                       # validated by whoever built them
        assert node.params is params and node.core.queue == 9
        assert node.get_parameter("controller.gain_attract").value == 5.0   # ros2 param get shows them
        # a node parameter goes over them, checked once
        other = ControllerNode(namespace="/robot_8", params=params, parameter_overrides=[
            Parameter("signal.queue", value=4)])
        try:
            assert spy.schema() == ["signal.queue"]
            assert other.params.signal.queue == 4 and other.params.controller.gain_attract == 5.0
            assert params.signal.queue == 9             # the run's Params stay as they were
        finally:
            other.destroy_node()
    finally:
        node.destroy_node()


def test_a_standalone_node_runs_on_its_params_file_and_node_parameters(ros, tmp_path):
    # a real robot: node parameters alone, or a params file (partial or whole) under them
    alone = ControllerNode(namespace="/robot_9", parameter_overrides=[
        Parameter("signal.queue", value=12)])
    part = tmp_path / "part.yaml"
    part.write_text("controller:\n  gain_attract: 3.5\nsignal:\n  queue: 20\n")
    whole = write_params_file(load_params(overrides={"robot.speed": 0.25}), tmp_path / "whole.yaml")
    nodes = [alone]
    try:
        assert alone.params == load_params(overrides={"signal.queue": 12})
        nodes.append(ControllerNode(namespace="/robot_10", parameter_overrides=[
            Parameter("params_file", value=str(part)), Parameter("signal.queue", value=30)]))
        assert nodes[-1].params == load_params(part, overrides={"signal.queue": 30})
        assert nodes[-1].get_parameter("controller.gain_attract").value == 3.5
        nodes.append(ControllerNode(namespace="/robot_11", parameter_overrides=[
            Parameter("params_file", value=str(whole))]))
        assert nodes[-1].params == load_params(whole) and nodes[-1].core.speed == 0.25
        with pytest.raises(ParamError, match=r"^params_file: cannot read config file /nowhere.yaml"):
            ControllerNode(namespace="/robot_12", parameter_overrides=[
                Parameter("params_file", value="/nowhere.yaml")])
    finally:
        for n in nodes:
            n.destroy_node()


def test_start_up_values_are_checked_too(ros):
    for overrides, message in [
            ({"robot.speed": 0.0}, "robot.speed: 0.0 is out of range"),
            ({"seed": -1}, "seed: -1 is out of range"),
            ({"virtual_walls_size_y": 0.2}, "virtual_walls_size_y: 0.2 is out of range; expected > 2 * "
                                            "robot.radius")]:
        with pytest.raises(ParamError) as info:
            ControllerNode(namespace="/robot_6", parameter_overrides=[
                Parameter(k, value=v) for k, v in overrides.items()])
        assert str(info.value).startswith(message)


def test_world_node_parameters_are_read_only_with_the_schema_ranges(ros):
    pytest.importorskip("pybullet")
    from repatt_ros.ros.world_node import WorldNode
    r = Remote(WorldNode(parameter_overrides=[Parameter("robots", value=1),
                                              Parameter("targets", value=0),
                                              Parameter("world_size", value=10)]), "/world_node")
    try:
        d = r.describe("robots", "world_size", "step_timeout", "max_steps")
        assert all(x.read_only for x in d.values())
        assert [(x.from_value, x.to_value) for x in d["robots"].integer_range] == [(1, 10000)]
        assert [(x.from_value, x.to_value) for x in d["world_size"].floating_point_range] == \
            [(2.0, 10000.0)]
        assert d["max_steps"].additional_constraints == "int in [0, inf] steps (0: no limit)"
        assert r.node.params.world.size == 10.0        # an int for a float: the world's dynamic typing
        res, = r.set(robots=2)
        assert not res.successful and res.reason == ("parameter robots: fixed at start-up "
                                                     "(restart the node)")
        assert r.get("robots") == 1
    finally:
        r.close()


def test_mic_node_refuses_a_bad_gain_and_takes_a_good_one(ros, two_tone_wav):
    from repatt_ros.ros.mic_driver_node import MicDriverNode
    r = Remote(MicDriverNode(parameter_overrides=[
        Parameter("source", value="file"), Parameter("file", value=str(two_tone_wav)),
        Parameter("wait_for_subscribers", value=1)]), "/mic_driver_node")
    try:
        d = r.describe("gain", "sample_rate", "source")
        assert [(x.from_value, x.to_value) for x in d["gain"].floating_point_range] == \
            [(0.0, math.inf)]
        assert d["sample_rate"].read_only and "Hz" in d["sample_rate"].description
        assert d["source"].additional_constraints == "one of device, file"
        res, = r.set(gain=0.0)
        assert not res.successful and res.reason.startswith("gain: 0.0 is out of range")
        assert r.get("gain") == 1.0 and r.node.analyser.cfg.gain == 1.0
        res, = r.set(gain=2)
        assert res.successful and r.node.analyser.cfg.gain == 2.0
    finally:
        r.close()


# --- the tables themselves -----------------------------------------------------------

@pytest.mark.parametrize("node", sorted(np_.TABLES))
def test_every_parameter_has_one_default_a_description_and_passes_its_check(node):
    table = np_.TABLES[node]
    own = np_.node_defaults(node)
    every = np_.declared_defaults(node)
    assert sorted(own) == sorted(n for n, p in table.params.items() if not p.key)
    assert list(every) == list(own) + list(np_.schema_keys(node))
    for name, value in every.items():
        checked = np_.check_one(node, name, value)
        if not table.dynamic_typing:       # the declared ROS type is the default's: keep it
            assert type(checked) is type(value), name
        d = np_.descriptor(node, name)
        unit = table.params[name].schema().unit
        assert d.description and (unit in d.description), name
        assert d.additional_constraints == table.params[name].describe()


def test_schema_keys_are_the_schemas():
    assert np_.schema_keys("controller_node") == {k: k for k in np_.CONTROLLER_KEYS}
    assert set(np_.CONTROLLER_KEYS) == {f"{s}.{k}" for s in ("robot", "controller", "signal")
                                        for k in SCHEMA[s]} | {"world.nest_radius"}
    # the world's shape under repatt-swarm's flag names (the one flag -> key table)
    assert np_.schema_keys("world_node") == {name: FLAG_KEYS[name] for name in np_.WORLD_FLAGS}
    assert np_.declared_defaults("world_node")["world_size"] == 50.0      # config/params.yaml
    assert not hasattr(np_, "WORLD_KEYS")        # one name, one meaning: run_params.WORLD_KEYS
    # the free-text overrides and config_file are gone (params_file in their place)
    assert "overrides" not in np_.TABLES["world_node"].params
    assert "config_file" not in np_.TABLES["world_node"].params
    assert set(np_.RETIRED["world_node"]) == {"overrides", "config_file"}
    for node in ("world_node", "controller_node"):
        assert np_.node_defaults(node)["params_file"] == ""


def test_check_values_types_and_refuses_by_name():
    out = np_.check_values("controller_node", {"watchdog_timeout": 1, "use_sim_time": True,
                                               "controller.capacity": 3.0})
    assert out == {"watchdog_timeout": 1.0, "use_sim_time": True, "controller.capacity": 3}
    assert type(out["watchdog_timeout"]) is float and type(out["controller.capacity"]) is int
    with pytest.raises(ParamError, match=r"^speed: not a controller_node parameter; they are "):
        np_.check_values("controller_node", {"speed": 0.3})
    with pytest.raises(ParamError, match=r"^parameter queue: signal.queue: 0 is out of range"):
        np_.check_values("world_node", {"queue": 0})
    with pytest.raises(ParamError, match=r"^device: -1 is not allowed; expected a device name or "
                                         r"int in \[0, inf\]"):
        np_.check_values("mic_driver_node", {"device": -1})
    assert np_.check_values("mic_driver_node", {"device": 2, "sample_rate": 44100}) == \
        {"device": 2, "sample_rate": 44100.0}


def test_yaml_comments_follow_keys_and_their_continuation_lines(tmp_path):
    path = tmp_path / "x.yaml"
    path.write_text("# header\nnode:\n  ros__parameters:\n"
                    "    a: 1.0        # m, first line\n"
                    "                  # second line\n"
                    '    b: "#abc"     # a colour\n'
                    "    # about c\n"
                    "    c: 2\n"
                    "other:            # a section\n"
                    "  a: x            # other a\n")
    assert np_.yaml_comments(path) == {"node.ros__parameters.a": "m, first line second line",
                                       "node.ros__parameters.b": "a colour",
                                       "other": "a section", "other.a": "other a"}
    assert np_.with_unit("straight-line speed", "m/s") == "straight-line speed [m/s]"
    assert np_.with_unit("m/s, speed", "m/s") == "m/s, speed"
    assert np_.with_unit("the frame", "m") == "the frame [m]"


def test_config_yaml_and_table_must_agree(tmp_path, monkeypatch):
    for name in ("params.yaml", "controller_node.yaml"):
        (tmp_path / name).write_text((config_dir() / name).read_text())
    text = (tmp_path / "controller_node.yaml").read_text()
    (tmp_path / "controller_node.yaml").write_text(text + "    extra_key: 1\n")
    monkeypatch.setenv("REPATT_CONFIG_DIR", str(tmp_path))
    with pytest.raises(ParamError, match="extra_key"):
        np_.node_defaults("controller_node")
