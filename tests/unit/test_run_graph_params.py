"""Parameters the lockstep runners give the vehicle nodes (ecolc_system.run_graph)."""
from __future__ import annotations

import math

from ecolc_system.run_graph import LOCKSTEP_NODE_PARAMS, map_stop_line_m, vehicle_node_params
from sumo_bridge.scenario import load_scenario


def test_map_stop_line_is_the_scenarios_signal_position():
    g = load_scenario().geometry
    assert map_stop_line_m(None) == g.approach_m + g.before_signal_m
    assert map_stop_line_m(None, {"geometry.before_signal_m": 500.0}) == g.approach_m + 500.0
    assert math.isnan(map_stop_line_m(None, {"geometry.before_signal_m": -1.0}))   # invalid: the bridge says why
    assert math.isnan(map_stop_line_m("/no/such/scenario.yaml"))


def test_controller_gets_the_map_stop_line_and_the_caller_wins():
    p = vehicle_node_params("ControllerNode", {}, {}, 400.0)
    assert p["map_stop_line_m"] == 400.0 and p["use_sim_time"] is True
    assert p["mpc.timeout_s"] == LOCKSTEP_NODE_PARAMS["ControllerNode"]["mpc.timeout_s"]
    mine = vehicle_node_params("ControllerNode", {}, {"ControllerNode": {"map_stop_line_m": math.nan,
                                                                       "mpc.timeout_s": 0.5}}, 400.0)
    assert math.isnan(mine["map_stop_line_m"]) and mine["mpc.timeout_s"] == 0.5
    assert "map_stop_line_m" not in vehicle_node_params("EstimatorNode", {}, {}, 400.0)
    assert "map_stop_line_m" not in vehicle_node_params("ControllerNode", {}, {}, math.nan)
    assert vehicle_node_params("PredictorNode", {"lane_change_model": False}, {}, 400.0)["lane_change_model"] is False


def test_the_runner_and_the_sweep_agree_on_the_timed_out_exit_code():
    from ecolc_eval import single_run
    from ecolc_system import run_graph

    assert single_run.EXIT_TIMEOUT == run_graph.EXIT_TIMED_OUT == 3
