"""Parameters the lockstep runners give the vehicle nodes (ecolc_system.run_graph)."""
from __future__ import annotations

import math

from ecolc_system.run_graph import LOCKSTEP_NODE_PARAMS, graph_nodes, map_stop_line_m, road_node_params
from sumo_bridge.scenario import load_scenario


def test_map_stop_line_is_the_scenarios_signal_position():
    g = load_scenario().geometry
    assert map_stop_line_m(None) == g.approach_m + g.before_signal_m
    assert map_stop_line_m(None, {"geometry.before_signal_m": 500.0}) == g.approach_m + 500.0
    assert math.isnan(map_stop_line_m(None, {"geometry.before_signal_m": -1.0}))   # invalid: the bridge says why
    assert math.isnan(map_stop_line_m("/no/such/scenario.yaml"))


def test_the_predictor_gets_the_scenarios_lane_ends_and_the_paper_world_none():
    drop = "scenarios/lane_drop.yaml"
    assert road_node_params(drop) == {"PredictorNode": {"road.lane_ends": ["0:350.0"]}}
    assert road_node_params(drop, {"lane_drop.end_m": 300.0})["PredictorNode"] == {"road.lane_ends": ["0:300.0"]}
    assert road_node_params(None) == {} and road_node_params("scenarios/on_ramp.yaml") == {}
    assert road_node_params("/no/such/scenario.yaml") == {}          # the bridge says why
    p = params_by_class("eco-lc", scenario=drop)
    assert p["PredictorNode"]["road.lane_ends"] == ["0:350.0"]
    assert "road.lane_ends" not in p["EstimatorNode"]
    assert params_by_class("eco-lc")["PredictorNode"]["road.lane_ends"] == [""]    # its parameter file's: none
    mine = params_by_class("eco-lc", scenario=drop, node_params={"PredictorNode": {"road.lane_ends": [""]}})
    assert mine["PredictorNode"]["road.lane_ends"] == [""]             # the caller wins


def params_by_class(controller, **kwargs) -> dict:
    return {n.cls.__name__: n.params for n in graph_nodes(controller, "/tmp/run", **kwargs)}


def test_controller_gets_the_map_stop_line_and_the_caller_wins():
    g = load_scenario().geometry
    p = params_by_class("eco-lc")
    assert p["ControllerNode"]["map_stop_line_m"] == g.approach_m + g.before_signal_m
    assert p["ControllerNode"]["use_sim_time"] is True
    assert p["ControllerNode"]["mpc.timeout_s"] == LOCKSTEP_NODE_PARAMS["ControllerNode"]["mpc.timeout_s"] == 30.0
    mine = params_by_class("eco-lc", node_params={"ControllerNode": {"map_stop_line_m": math.nan,
                                                                     "mpc.timeout_s": 0.5}})["ControllerNode"]
    assert math.isnan(mine["map_stop_line_m"]) and mine["mpc.timeout_s"] == 0.5
    assert "map_stop_line_m" not in p["EstimatorNode"]
    invalid = params_by_class("eco-lc", overrides={"geometry.before_signal_m": -1.0})["ControllerNode"]
    assert math.isnan(invalid["map_stop_line_m"])     # no map: the bridge says why the scenario is bad
    assert p["PredictorNode"]["lane_change_model"] is True
    assert params_by_class("eco-nolc")["PredictorNode"]["lane_change_model"] is False


def test_graph_nodes_follow_the_launch_file_for_each_controller():
    # the node list and the bridge's lockstep waits come from launch/ecolc.launch.yaml
    assert [n.name for n in graph_nodes("eco-lc", "/tmp/run", record=True)] == [
        "ecolc_recorder", "ecolc_estimator", "ecolc_predictor", "ecolc_controller", "sumo_bridge"]
    assert [n.name for n in graph_nodes("krauss", "/tmp/run")] == ["sumo_bridge"]
    bridge = params_by_class("eco-nolc", overrides={"seed": 3})["SumoBridge"]
    assert bridge["wait_for_estimate"] is True and bridge["wait_for_prediction"] is True
    assert bridge["start_paused"] is True and bridge["start_delay_s"] == 0.0
    assert bridge["lockstep_timeout_s"] == 60.0 and bridge["overrides"] == ["seed=3"]
    krauss = params_by_class("krauss")["SumoBridge"]
    assert krauss["cav_mode"] == "krauss" and krauss["wait_for_estimate"] is False


def test_the_runner_and_the_sweep_agree_on_the_timed_out_exit_code():
    from ecolc_eval.runner import single_run
    from ecolc_system import run_graph

    assert single_run.EXIT_TIMEOUT == run_graph.EXIT_TIMED_OUT == 3
