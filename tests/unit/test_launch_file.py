"""launch/ecolc.launch.yaml read without ROS (ecolc_system.launch_file), the shared horizon."""
from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest

from ecolc_common.cli import UserError
from ecolc_system.launch_file import LaunchError, check_horizon, launch_value, load_launch, vehicle_node_names

ROOT = Path(__file__).resolve().parents[2]


def names(**args):
    return [n.name for n in load_launch(args=args).nodes]


def test_the_nodes_and_their_conditions():
    assert names() == ["ecolc_recorder", "ecolc_estimator", "ecolc_predictor", "ecolc_controller", "sumo_bridge"]
    assert names(vehicle_nodes=False, cav_mode="krauss") == ["ecolc_recorder", "sumo_bridge"]
    assert names(record=False) == ["ecolc_estimator", "ecolc_predictor", "ecolc_controller", "sumo_bridge"]
    assert vehicle_node_names() == ["ecolc_estimator", "ecolc_predictor", "ecolc_controller"]
    bridge = load_launch().node("sumo_bridge")
    assert bridge.shutdown_on_exit and bridge.param_files == [ROOT / "config" / "bridge.yaml"]


def test_arguments_reach_the_parameters_typed():
    desc = load_launch(args={"lane_change_model": False, "horizon_s": 8.0, "map_stop_line_m": math.nan})
    assert desc.node("ecolc_predictor").params["lane_change_model"] is False
    assert desc.node("ecolc_controller").params["horizon_s"] == 8.0
    assert math.isnan(desc.node("ecolc_controller").params["map_stop_line_m"])
    assert desc.node("sumo_bridge").params["wait_for_estimate"] is True
    assert desc.node("sumo_bridge").params["scenario"] == ""
    args = desc.node("sumo_bridge").ros_arguments()
    assert args[:3] == ["--ros-args", "-r", "__node:=sumo_bridge"]
    assert "scenario:=\"\"" in args and "wait_for_prediction:=true" in args
    assert "map_stop_line_m:=.nan" in desc.node("ecolc_controller").ros_arguments()
    assert [launch_value(x) for x in ("true", "10.0", "3", ".nan", "lockstep", "")][:3] == [True, 10.0, 3]


def test_unknown_argument_is_a_user_error():
    with pytest.raises(LaunchError, match="horizon: not an argument of this launch file") as info:
        load_launch(args={"horizon": 8.0})
    assert isinstance(info.value, UserError)


def test_one_horizon_for_predictor_and_controller():
    assert check_horizon([("ecolc_predictor", 10.0), ("ecolc_controller", 10.0)], "f") == 10.0
    with pytest.raises(LaunchError, match="horizon_s: the predictor and the controller must share one horizon; "
                                          "got ecolc_predictor 10 s, ecolc_controller 8 s"):
        check_horizon([("ecolc_predictor", 10.0), ("ecolc_controller", 8.0)], "f")


def test_a_run_with_two_horizons_does_not_start(tmp_path):
    from ecolc_system.run_graph import run_scenario

    with pytest.raises(LaunchError, match="must share one horizon"):
        run_scenario(None, "eco-lc", tmp_path / "run", record=False, node_params={"PredictorNode": {"horizon_s": 8.0}})
    assert not (tmp_path / "run" / "summary.json").exists()


def test_the_controller_takes_its_mpc_steps_from_the_horizon():
    from ecolc_controller.mpc_params import MpcParams

    assert MpcParams().with_horizon_s(10.0).horizon_steps == 20 and MpcParams().with_horizon_s(6.0).horizon_steps == 12
    with pytest.raises(UserError, match="horizon_s: 10.2 s is not a whole number"):
        MpcParams().with_horizon_s(10.2)


def test_parameter_files_hold_the_code_defaults():
    """What gen_config would write (the nodes' declared defaults) is what config/ holds,
    so the in-process graph and the graph started from the launch file agree."""
    proc = subprocess.run([sys.executable, str(ROOT / "tools" / "gen_config.py"), "--check"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr


def test_starter_dry_run_and_bad_argument(monkeypatch):
    monkeypatch.delenv("ECOLC_DEBUG", raising=False)
    proc = subprocess.run([str(ROOT / "tools" / "launch"), "--dry-run", "lane_change_model:=false", "run_dir:=/tmp/x"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout.splitlines()     # "# <node>", then its command line quoted for bash
    assert all(line.startswith("# ") for line in out[::2])
    lines = {name[2:]: cmd for name, cmd in zip(out[::2], out[1::2])}
    assert list(lines) == ["ecolc_recorder", "ecolc_estimator", "ecolc_predictor", "ecolc_controller", "sumo_bridge"]
    assert "-p lane_change_model:=false" in lines["ecolc_predictor"]
    assert "-p output:=/tmp/x/bag" in lines["ecolc_recorder"] and "-p run_dir:=/tmp/x" in lines["sumo_bridge"]
    proc = subprocess.run([str(ROOT / "tools" / "launch"), "--dry-run", "horizon:=8"], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 2 and proc.stderr.startswith("error: ") and "horizon: not an argument" in proc.stderr
