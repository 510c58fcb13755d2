"""Physical sense of the predictor where a lane ends (scenarios/lane_drop.yaml: lane 0 ends at
350 m): a short seeded run, SUMO driving the CAV, estimator and predictor on DDS, the
predictor's lane ends from the scenario as the evaluation runner passes them.

- no predicted lane change into lane 0 past its end, nor within the 200 m before it;
- the predictor predicts changes out of lane 0 into the CAV's lane before the end;
- no predicted density in lane 0 past its end, at any step of any prediction.
"""
from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter

from ecolc_common.qos import LOSSLESS_QOS
from ecolc_estimator.node import EstimatorNode
from ecolc_msgs.msg import TrafficPrediction
from ecolc_predictor.node import PredictorNode
from ecolc_system.run_graph import road_node_params
from sumo_bridge.node import SumoBridge

pytestmark = [pytest.mark.sumo, pytest.mark.dds]

REPO = Path(__file__).resolve().parents[2]
SCENARIO = REPO / "scenarios" / "lane_drop.yaml"
END_M = 350.0


class Collector(Node):
    def __init__(self, **kwargs):
        super().__init__("collector", **kwargs)
        self.msgs = defaultdict(list)
        self.create_subscription(TrafficPrediction, "/traffic/prediction",
                                 lambda m: self.msgs["pred"].append(m), LOSSLESS_QOS)


@pytest.fixture(scope="module")
def predictions(tmp_path_factory):
    from ecolc_system.graph import InProcessGraph, pick_domain_id, start_when_matched

    road = road_node_params(SCENARIO)["PredictorNode"]
    assert road == {"road.lane_ends": [f"0:{END_M!r}"]}, "the scenario is the one source of the lane ends"
    run_dir = tmp_path_factory.mktemp("lane_drop")
    with InProcessGraph(domain_id=pick_domain_id(73)) as graph:
        collector = graph.add(Collector)
        graph.add(EstimatorNode, parameter_overrides=[Parameter("use_sim_time", value=True)])
        predictor = graph.add(PredictorNode, parameter_overrides=[
            Parameter("use_sim_time", value=True), *(Parameter(k, value=v) for k, v in road.items())])
        bridge = graph.add(SumoBridge, parameter_overrides=[
            Parameter("scenario", value=str(SCENARIO)), Parameter("run_dir", value=str(run_dir)),
            Parameter("cav_mode", value="krauss"), Parameter("start_paused", value=True),
            Parameter("wait_for_estimate", value=True),
            Parameter("overrides", value=["simulation.end_s=80", "seed=5"])])
        assert not start_when_matched(graph, bridge), "every node sees the first step"
        assert graph.spin_until(lambda: bridge.summary is not None, timeout_s=200.0)
        assert graph.spin_until(lambda: len(collector.msgs["pred"]) >= predictor.n_cycles, 30.0)
        assert predictor.core.road.end_m(0) == END_M
    return collector.msgs["pred"]


def test_no_predicted_change_into_the_ending_lane_near_or_past_its_end(predictions):
    assert len(predictions) >= 60
    into_0 = [(e.position_m, e.time_s) for p in predictions for e in p.lane_changes if e.to_lane == 0]
    assert not [x for x, _ in into_0 if x > END_M], "a change into lane 0 past its end"
    assert not [x for x, _ in into_0 if x > END_M - 200.0], "a change into lane 0 within 200 m of its end"


def test_vehicles_of_the_ending_lane_are_predicted_to_merge_before_its_end(predictions):
    out_of_0 = [e.position_m for p in predictions for e in p.lane_changes if e.from_lane == 0 and e.to_lane == 1]
    assert len(out_of_0) >= 5
    assert max(out_of_0) <= END_M + 1e-6


def test_no_predicted_density_past_the_lane_end(predictions):
    for p in predictions:
        rho = np.asarray(p.density_veh_per_m).reshape(p.n_steps, p.n_lanes, p.n_cells)
        starts = p.origin_m + p.cell_length_m * np.arange(p.n_cells)
        assert (rho[:, 0, starts >= END_M] == 0.0).all()
