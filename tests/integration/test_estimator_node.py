"""The estimator node over DDS: against the bridge (accuracy vs a no-data prior) and bad input."""
from __future__ import annotations

import math
from collections import defaultdict

import numpy as np
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

from diagnostic_msgs.msg import DiagnosticArray
from ecolc_common.qos import CLOCK_QOS, LOSSLESS_QOS
from ecolc_common.timeconv import to_seconds, to_time_msg
from ecolc_estimator.node import EstimatorNode
from ecolc_msgs.msg import EgoState, GroundTruth, TrafficState, V2VArray, V2VReport
from sumo_bridge.node import SumoBridge

pytestmark = [pytest.mark.dds]
CELL_M = 15.0


class Collector(Node):
    def __init__(self, **kwargs):
        super().__init__("collector", **kwargs)
        self.msgs = defaultdict(list)
        for topic, t in (("/traffic/estimate", TrafficState), ("/sim/ground_truth", GroundTruth),
                         ("/diagnostics", DiagnosticArray)):
            self.create_subscription(t, topic, lambda m, k=topic: self.msgs[k].append(m), LOSSLESS_QOS)

    def diag_values(self, name="ecolc_estimator"):
        values = {}
        for array in self.msgs["/diagnostics"]:
            for status in array.status:
                if status.name == name:
                    values = {kv.key: kv.value for kv in status.values} | {"_message": status.message}
        return values


def truth_density(truth: GroundTruth, n_lanes: int, n_cells: int) -> np.ndarray:
    counts = np.zeros((n_lanes, n_cells))
    for v in truth.vehicles:
        j = int(v.position_m // CELL_M)
        if 0 <= j < n_cells:
            counts[v.lane, j] += 1
    return counts / CELL_M


@pytest.mark.sumo
def test_estimate_tracks_sumo_better_than_the_prior(tmp_path):
    from ecolc_system.graph import InProcessGraph, pick_domain_id, start_when_matched

    with InProcessGraph(domain_id=pick_domain_id(61)) as graph:
        collector = graph.add(Collector)
        graph.add(EstimatorNode, parameter_overrides=[Parameter("use_sim_time", value=True)])
        bridge = graph.add(SumoBridge, parameter_overrides=[
            Parameter("run_dir", value=str(tmp_path)), Parameter("cav_mode", value="krauss"),
            Parameter("start_paused", value=True), Parameter("wait_for_estimate", value=True),
            Parameter("overrides", value=["simulation.end_s=90"])])
        assert not start_when_matched(graph, bridge), "estimator and collector see every step"
        assert graph.spin_until(lambda: bridge.summary is not None, timeout_s=120.0)
        graph.spin_until(lambda: len(collector.msgs["/traffic/estimate"]) >= bridge.summary["bridge"]["steps"] - 1, 30.0)
    estimates = collector.msgs["/traffic/estimate"]
    truths = {to_seconds(m.header.stamp): m for m in collector.msgs["/sim/ground_truth"]}
    assert len(estimates) >= bridge.summary["bridge"]["steps"] - 1
    err_est, err_prior = [], []
    for e in estimates:
        t = to_seconds(e.header.stamp)
        if t < 50.0 or t not in truths:
            continue   # let the corridor fill and the filter converge
        rho = np.asarray(e.density_veh_per_m).reshape(e.n_lanes, e.n_cells)
        assert np.all(np.isfinite(rho)) and rho.min() >= 0.0 and rho.max() <= 0.130 + 1e-9
        speed = np.asarray(e.speed_mps)
        assert speed.min() >= 0.0 and speed.max() <= 15.0 + 1e-9
        assert min(e.density_var) >= 0.0
        true_rho = truth_density(truths[t], e.n_lanes, e.n_cells)
        err_est.append(np.mean((rho - true_rho) ** 2))
        err_prior.append(np.mean((0.02 - true_rho) ** 2))
    rmse_est, rmse_prior = math.sqrt(np.mean(err_est)) * CELL_M, math.sqrt(np.mean(err_prior)) * CELL_M
    assert rmse_est < 0.8 * rmse_prior, (rmse_est, rmse_prior)   # veh/cell
    assert collector.diag_values()["_message"] == "estimating"


class FakeBridge(Node):
    """Publishes /clock and hand-made /v2v arrays."""

    def __init__(self, **kwargs):
        super().__init__("fake_bridge", **kwargs)
        self.clock = self.create_publisher(Clock, "/clock", CLOCK_QOS)
        self.v2v = self.create_publisher(V2VArray, "/v2v", LOSSLESS_QOS)

    def send(self, t_s, reports):
        self.clock.publish(Clock(clock=to_time_msg(t_s)))
        msg = V2VArray(reports=reports)
        msg.header.stamp = to_time_msg(t_s)
        self.v2v.publish(msg)


def report(vid, t_s, x=100.0, v=10.0, lane=0, gap=20.0):
    return V2VReport(vehicle_id=vid, lane=lane, position_m=x, speed_mps=v, accel_mps2=0.0,
                     stamp=to_time_msg(max(t_s, 0.0)), has_leader=True, gap_m=gap, leader_speed_mps=v)


def test_bad_reports_are_dropped_counted_and_the_estimate_stays_sane(ros_graph):
    collector = ros_graph.add(Collector)
    node = ros_graph.add(EstimatorNode, parameter_overrides=[Parameter("use_sim_time", value=True),
                                                             Parameter("v2v_source_node", value="fake_bridge")])
    fake = ros_graph.add(FakeBridge)
    assert not ros_graph.wait_matched(), "estimator and collector see the fake bridge's messages"
    for k in range(1, 13):
        t = 10.0 + 0.5 * k
        bad = [report("nan", t, x=math.nan), report("inf", t, v=math.inf),
               report("far", t, x=5000.0), report("neg", t, v=-3.0), report("lane", t, lane=7),
               report("old", t - 10.0)]
        good = report("cv1", t, x=100.0 + 5.0 * k)
        fake.send(t, bad + [good, good])         # the second copy is a duplicate
        assert ros_graph.spin_until(lambda: node.n_cycles >= k, 5.0)
    assert ros_graph.spin_until(lambda: len(collector.msgs["/traffic/estimate"]) >= 12, 5.0)
    last = collector.msgs["/traffic/estimate"][-1]
    assert last.n_measurements > 0 and last.n_reports_rejected == 7
    assert all(math.isfinite(x) for x in last.density_veh_per_m + last.speed_mps)
    # the diagnostics of the 12th cycle: one bad report of each kind per cycle
    assert ros_graph.spin_until(lambda: collector.diag_values().get("cycles") == "12", 30.0), \
        collector.diag_values()
    diag = collector.diag_values()
    for reason in ("outside_corridor", "speed_out_of_range", "lane_out_of_range", "stale", "duplicate"):
        assert int(diag[f"reports_dropped_{reason}"]) == 12, (reason, diag)
    assert int(diag["reports_dropped_nonfinite"]) == 24   # NaN and inf
    # out of order: an older report of cv1 after a newer one
    fake.send(17.0, [report("cv1", 15.5, x=155.0)])
    assert ros_graph.spin_until(lambda: "reports_dropped_out_of_order" in collector.diag_values(), 3.0)


def test_without_reports_it_keeps_predicting_and_says_so(ros_graph):
    collector = ros_graph.add(Collector)
    node = ros_graph.add(EstimatorNode, parameter_overrides=[Parameter("use_sim_time", value=True),
                                                             Parameter("v2v_source_node", value="fake_bridge")])
    fake = ros_graph.add(FakeBridge)
    t = 5.0
    # only /clock: the estimator's timer must run predict-only cycles
    while not ros_graph.spin_until(lambda: node.n_predict_only >= 3, 0.05) and t < 60.0:
        t += 0.25
        fake.clock.publish(Clock(clock=to_time_msg(t)))
    assert node.n_predict_only >= 3
    ros_graph.spin_until(lambda: collector.diag_values().get("_message", "").startswith("no usable"), 3.0)
    assert collector.diag_values()["_message"] == "no usable V2V reports: predicting only"
    assert all(m.n_measurements == 0 for m in collector.msgs["/traffic/estimate"])


class FakeBridgeWithEgo(FakeBridge):
    """FakeBridge that also publishes the CAV's /ego/state."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.ego = self.create_publisher(EgoState, "/ego/state", LOSSLESS_QOS)

    def send_ego(self, t_s):
        msg = EgoState(vehicle_id="cav", lane=1, position_m=100.0 + 10.0 * (t_s - 10.0), speed_mps=10.0,
                       accel_mps2=0.0, has_leader=False, gap_m=math.nan, leader_speed_mps=math.nan)
        msg.header.stamp = to_time_msg(t_s)
        self.ego.publish(msg)


def test_v2v_arriving_before_its_ego_state_waits_for_it_boundedly(ros_graph):
    """Across processes /ego/state may arrive after the /v2v array of the same step:
    the cycle waits (ego_wait_s of wall time) for it, and runs without it if it never comes."""
    collector = ros_graph.add(Collector)
    node = ros_graph.add(EstimatorNode, parameter_overrides=[Parameter("use_sim_time", value=True),
                                                             Parameter("ego_wait_s", value=2.0),
                                                             Parameter("v2v_source_node", value="fake_bridge")])
    fake = ros_graph.add(FakeBridgeWithEgo)
    assert ros_graph.spin_until(lambda: fake.v2v.get_subscription_count() >= 1
                                and fake.ego.get_subscription_count() >= 1, 5.0)
    cv = lambda t: [report("cv1", t, x=300.0 + 10.0 * (t - 10.0), lane=0)]   # noqa: E731

    def n_meas(k):
        assert ros_graph.spin_until(lambda: len(collector.msgs["/traffic/estimate"]) >= k, 5.0)
        return collector.msgs["/traffic/estimate"][k - 1].n_measurements

    fake.send_ego(10.5)                       # the usual order: ego state first
    ros_graph.spin_until(lambda: node.trigger.ego is not None, 2.0)
    fake.send(10.5, cv(10.5))
    with_ego = n_meas(1)
    assert node.trigger.n_ego_waits == 0

    fake.send(11.0, cv(11.0))                 # /v2v first: held until its ego state comes
    assert ros_graph.spin_until(lambda: node.trigger.n_ego_waits == 1, 2.0)
    assert node.n_cycles == 1
    fake.send_ego(11.0)
    assert n_meas(2) == with_ego and to_seconds(collector.msgs["/traffic/estimate"][1].header.stamp) == 11.0

    fake.send(11.5, cv(11.5))                 # the ego state never comes: cycle without it
    assert n_meas(3) < with_ego
    assert ros_graph.spin_until(lambda: collector.diag_values().get("ego_state_late") == "1", 3.0)
    for k, t in enumerate((12.0, 12.5, 13.0), start=4):   # ego states stopped: waits stop too
        fake.send(t, cv(t))
        n_meas(k)
    assert node.trigger.n_ego_waits == 3              # 11.0, 11.5 and 12.0 (last ego 11.0 is 2 periods old)
    assert node.n_cycles == 6

    # a vehicle's own clock: the ego state of 13.4 s joins the array of 13.5 s at once
    fake.send_ego(13.4)
    assert ros_graph.spin_until(lambda: node.trigger.ego.stamp_s == 13.4, 2.0)
    fake.send(13.5, cv(13.5))
    assert n_meas(7) == with_ego and node.trigger.n_ego_waits == 3 and node.trigger.ego_used_s == 13.4
