"""The algorithm registry (issue 29 item 2): one entry is a whole new variant.

``repatt_ros.core.variants.VARIANTS`` maps a name to its behaviour; the schema's
``controller.variant`` choices, ``repatt-sim``'s ``--variant`` choices and help, the
reports' algorithm order and README's ``--variant`` row all come from it.
"""
import json
import math
from pathlib import Path
import re

import pytest

from repatt_ros.core import variants
from repatt_ros.core.params import load_params, ParamError, SCHEMA
from repatt_ros.core.variants import register_variant, unregister_variant, Variant, VARIANTS
from repatt_ros.tools.experiments.stats.summary import algorithm_order, ordered_levels
from sim_world import cli

ROOT = Path(__file__).resolve().parents[2]
BUILT_IN = ("random_walk", "repeller", "selective_repulsion", "selective_attraction", "rep_att",
            "global_detector")
RUN = ["--robots", "6", "--targets", "30", "--world-size", "20", "--seed", "3", "--time-cap", "60",
       "--json"]


@pytest.fixture
def copies():
    """Two temporary entries made of existing behaviours: Rep-Att and the Global Detector again."""
    register_variant("tmp_rep_att", Variant(VARIANTS["rep_att"].flags, "Rep-Att under another name"))
    gd = VARIANTS["global_detector"]
    register_variant("tmp_global", Variant(gd.flags, "the Global Detector again", gd.overrides))
    yield
    unregister_variant("tmp_rep_att")
    unregister_variant("tmp_global")


def test_built_in_order_and_what_derives_from_it():
    assert tuple(VARIANTS) == BUILT_IN
    assert SCHEMA["controller"]["variant"].choices == BUILT_IN
    assert algorithm_order() == BUILT_IN
    assert all(v.description and "\n" not in v.description for v in VARIANTS.values())
    assert variants.variant_overrides("global_detector") == {"view_range": math.inf}
    assert ordered_levels(["rep_att", "random_walk", "global_detector"]) == [
        "random_walk", "rep_att", "global_detector"]


def test_readme_variant_row_is_the_registry_s():
    readme = (ROOT / "README.md").read_text()
    row = re.search(r"^\| `--variant` \| .* \|$", readme, re.M).group(0)
    assert row == variants.variants_readme_row()
    assert tuple(re.findall(r"`(\w+)`", row.split("|")[2])) == tuple(VARIANTS)


def test_one_entry_is_a_variant_everywhere(copies):
    assert SCHEMA["controller"]["variant"].choices == BUILT_IN + ("tmp_rep_att", "tmp_global")
    core = load_params(overrides=["controller.variant=tmp_rep_att"]).core()
    assert (core.repel, core.attract, core.repeller) == tuple(VARIANTS["rep_att"].flags)
    gd = load_params(overrides=["controller.variant=tmp_global"]).core()
    assert math.isinf(gd.view_range)
    args = cli.build_parser().parse_args(["--variant", "tmp_rep_att"])
    assert args.variant == "tmp_rep_att"
    assert "tmp_global = the Global Detector again" in cli.build_parser().format_help().replace("\n", " ")
    assert ordered_levels(["tmp_global", "rep_att", "tmp_rep_att"]) == ["rep_att", "tmp_rep_att",
                                                                        "tmp_global"]


@pytest.mark.parametrize("copy,original", [("tmp_rep_att", "rep_att"), ("tmp_global", "global_detector")])
def test_the_engine_runs_a_registered_variant_as_its_behaviour(copies, capsys, copy, original):
    results = {}
    for name in (copy, original):
        assert cli.main(["--variant", name] + RUN) == 0
        results[name] = json.loads(capsys.readouterr().out)
    assert results[copy]["variant"] == copy
    for out in results.values():
        out.pop("variant")
        out.pop("wall_time")
    assert results[copy] == results[original]


def test_unregistered_names_are_refused():
    with pytest.raises(ParamError, match="tmp_rep_att"):
        load_params(overrides=["controller.variant=tmp_rep_att"])
    with pytest.raises(KeyError, match="expected one of random_walk"):
        variants.variant_flags("tmp_rep_att")
    with pytest.raises(TypeError):
        register_variant("bad", (True, True, False))
    assert "bad" not in VARIANTS
