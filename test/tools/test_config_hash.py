"""The experiments' config hash: new tool sections leave the hashes of committed results unchanged."""
import csv
from pathlib import Path

import pytest

from repatt_ros.core.params import load_params
from repatt_ros.tools.experiments.definitions import (available, config_hash, load_experiment,
                                                      UNHASHED_SECTIONS)

REPORTS = Path(__file__).resolve().parents[2] / "reports"

#: config_hash(load_params()) since the [choice] options of issue 12 (filter_restart, noise_kind,
#: avoid_turn, pickup_margin, start radii); it was "abbc07befe4f" at 8064a87
HASH_OF_DEFAULTS = "f17c484f86b3"


def test_hash_of_the_defaults_is_unchanged():
    assert config_hash(load_params()) == HASH_OF_DEFAULTS


@pytest.mark.parametrize("override", [
    "display.color_homing=#000000", "bullet.accel_limit=1",
    "run.seed=99"])
def test_tool_sections_and_the_seed_do_not_enter_the_hash(override):
    assert config_hash(load_params(overrides=[override])) == HASH_OF_DEFAULTS


def test_a_new_option_at_its_neutral_value_leaves_the_hash_and_enters_it_otherwise():
    """world.target_claims (after the committed tables): false is the old behaviour, true is not."""
    assert config_hash(load_params(overrides=["world.target_claims=false"])) == HASH_OF_DEFAULTS
    assert config_hash(load_params(overrides=["world.target_claims=true"])) != HASH_OF_DEFAULTS


def test_run_parameters_enter_the_hash():
    assert config_hash(load_params(overrides=["signal.queue=2"])) != HASH_OF_DEFAULTS
    assert config_hash(load_params(overrides=["run.time_cap=100"])) != HASH_OF_DEFAULTS


def test_unhashed_sections_exist():
    assert UNHASHED_SECTIONS == {"bullet", "display"}
    assert UNHASHED_SECTIONS <= set(load_params().as_dict())


@pytest.mark.parametrize("name", [n for n in available() if (REPORTS / n / "results.csv").is_file()])
def test_every_cell_hash_is_in_the_committed_results(name):
    with open(REPORTS / name / "results.csv", newline="") as fh:
        committed = {row["config_hash"] for row in csv.DictReader(fh)}
    exp = load_experiment(name)
    missing = [c.key for c in exp.cells() if config_hash(exp.params(c)) not in committed]
    assert not missing, (f"{name}: cells {missing} hash to no committed row: a key added to the schema "
                         "without its neutral value changes every hash; declare it in "
                         "repatt_ros/core/params.py (Spec(..., neutral=<the behaviour before the key>))")


def test_a_new_key_needs_no_bookkeeping_beyond_its_schema_entry(monkeypatch):
    """A key declared with ``neutral`` and ``default`` in its schema entry alone works.

    No line in config/params.yaml; the committed hashes unchanged at the neutral value,
    changed at any other.
    """
    from repatt_ros.core import params as params_mod
    world = dict(params_mod.SCHEMA["world"])
    world["test_only_key"] = params_mod.Spec(bool, neutral=False, default=False)
    monkeypatch.setitem(params_mod.SCHEMA, "world", world)
    monkeypatch.setitem(params_mod._SECTION_TYPES, "world", params_mod.section_type("world", world))
    p = load_params()
    assert p.as_dict()["world"]["test_only_key"] is False
    assert config_hash(p) == HASH_OF_DEFAULTS
    assert config_hash(load_params(overrides=["world.test_only_key=true"])) != HASH_OF_DEFAULTS


def test_a_new_key_without_a_default_names_where_to_give_one(monkeypatch):
    from repatt_ros.core import params as params_mod
    world = dict(params_mod.SCHEMA["world"])
    world["test_only_key"] = params_mod.Spec(bool, neutral=False)
    monkeypatch.setitem(params_mod.SCHEMA, "world", world)
    with pytest.raises(params_mod.ParamError) as err:
        load_params()
    text = str(err.value)
    assert "world.test_only_key" in text and "params.yaml" in text and "Spec(..., default=...)" in text
