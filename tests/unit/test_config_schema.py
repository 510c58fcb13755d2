"""Every parameter file, and every value the launch file gives a node, fits the node's
schema (config/schema/<file>.yaml: ROS type, unit, range)."""
from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml

from ecolc_common.param_check import SCHEMA_FIELDS, TYPES, load_schemas, value_problems
from ecolc_system.launch_file import load_launch

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config"
GENERATED = "defaults are the code's"


def schemas() -> dict:
    return load_schemas(CONFIG / "schema")


def problems(node: str, params: dict, schema: dict) -> list[str]:
    for key in params:
        assert set(schema.get(key, {})) <= SCHEMA_FIELDS, schema[key]
    return value_problems(node, params, schema)


def test_every_schema_entry_has_type_unit_and_range():
    for node, schema in schemas().items():
        for key, spec in schema.items():
            assert spec["type"] in TYPES, (node, key)
            if spec["type"] in ("double", "integer"):
                assert "unit" in spec and spec["min"] <= spec["max"], (node, key)
            assert spec.get("description"), (node, key)


@pytest.mark.parametrize("path", sorted(CONFIG.glob("*.yaml")), ids=lambda p: p.name)
def test_parameter_file_fits_its_schema(path):
    (node, body), = yaml.safe_load(path.read_text()).items()
    schema = schemas().get(node)
    assert schema is not None, f"{path.name}: no schema for node {node} in config/schema/"
    params = body["ros__parameters"]
    assert problems(node, params, schema) == []
    if GENERATED in path.read_text().splitlines()[0]:
        # a generated file lists every declared parameter: schema and file name the same ones
        assert sorted(schema) == sorted(params), path.name


@pytest.mark.parametrize("args", [{}, {"lane_change_model": False}, {"clock_mode": "realtime", "record": False}])
def test_launch_file_values_fit_the_schemas(args):
    all_schemas = schemas()
    checked = 0
    for node in load_launch(args=args).nodes:
        if node.name in all_schemas:
            assert problems(node.name, node.params, all_schemas[node.name]) == []
            checked += 1
    assert checked == 4


def test_schema_check_catches_bad_values():
    schema = schemas()["ecolc_controller"]
    assert problems("c", {"horizon_s": 10}, schema) == ["c.horizon_s: 10 is not a double"]
    assert problems("c", {"mpc.accel_min_mps2": 1.0}, schema)[0].endswith("out of range [-15, -0.01]")
    assert problems("c", {"mpc.w_acel": 1.0}, schema) == ["c.mpc.w_acel: not in the schema"]
    assert problems("c", {"map_stop_line_m": math.nan}, schema) == []
    assert problems("b", {"clock_mode": "fast"}, schemas()["sumo_bridge"])[0].startswith("b.clock_mode: 'fast'")
