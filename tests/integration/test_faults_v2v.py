"""Fault injection on V2V: loss, delay and jitter, duplicates, reordering, stale
reports, bad values and impossible jumps (docs/fault_injection.md).

The impairments (:mod:`ecolc_system.impairments`) run in a relay node between the
bridge (its ``/v2v`` remapped to ``/v2v_raw``) and the vehicle nodes. Node-level tests
feed hand-made arrays and check the estimator's ``/diagnostics`` counts exactly;
closed-loop tests run short eco-lc runs through SUMO at several loss rates.
"""
from __future__ import annotations

import math
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

from ecolc_common.qos import CLOCK_QOS, LOSSLESS_QOS
from ecolc_common.spat_conv import spat_intervals
from ecolc_common.timeconv import to_seconds, to_time_msg
from ecolc_estimator.node import EstimatorNode
from ecolc_system.domain_lease import lease_domain
from ecolc_msgs.msg import AccelCommand, GroundTruth, SPaT, TrafficState, V2VArray, V2VReport, VehicleTruth
from ecolc_system import impairments as imp
from ecolc_system.graph import InProcessGraph, start_when_matched
from ecolc_system.v2v_relay import RAW_TOPIC, V2VRelay, add_eco_graph, spec_params
from helpers.sumo_signal import cav_crossings, sumo_signal_log

pytestmark = [pytest.mark.dds]

RHO_JAM = 0.130   # veh/m
V_MAX = 15.0      # m/s (estimator's v0)


@pytest.fixture
def graph():
    """An InProcessGraph on a leased DDS domain (no cross-talk with parallel runs)."""
    with lease_domain(hint=41) as lease, InProcessGraph(domain_id=lease.domain_id) as g:
        yield g


class Collector(Node):
    """Keeps what the tests look at; estimates are checked on arrival, not kept."""

    def __init__(self, **kwargs):
        super().__init__("fault_collector", **kwargs)
        self.msgs = defaultdict(list)
        self.estimates = []            # (stamp, n_measurements, n_rejected)
        self.bad_estimates = []        # stamps of estimates with non-finite / out-of-bound values
        for topic, t in (("/diagnostics", DiagnosticArray), ("/ego/accel_cmd", AccelCommand),
                         ("/sim/ground_truth", GroundTruth), ("/spat", SPaT), ("/v2v", V2VArray)):
            self.create_subscription(t, topic, lambda m, k=topic: self.msgs[k].append(m), LOSSLESS_QOS)
        self.create_subscription(TrafficState, "/traffic/estimate", self._on_estimate, LOSSLESS_QOS)

    def _on_estimate(self, m: TrafficState) -> None:
        rho, v = np.asarray(m.density_veh_per_m), np.asarray(m.speed_mps)
        var = np.concatenate((np.asarray(m.density_var), np.asarray(m.speed_var)))
        ok = (np.all(np.isfinite(rho)) and np.all(np.isfinite(v)) and np.all(np.isfinite(var))
              and rho.min() >= 0.0 and rho.max() <= RHO_JAM + 1e-9 and v.min() >= 0.0
              and v.max() <= V_MAX + 1e-9 and var.min() >= 0.0)
        if not ok:
            self.bad_estimates.append(to_seconds(m.header.stamp))
        self.estimates.append((to_seconds(m.header.stamp), m.n_measurements, m.n_reports_rejected))

    def has_estimate(self, t_s: float) -> bool:
        return bool(self.estimates) and abs(self.estimates[-1][0] - t_s) < 1e-6

    def diag(self, name: str) -> dict:
        values = {}
        for array in self.msgs["/diagnostics"]:
            for status in array.status:
                if status.name == name:
                    values = {kv.key: kv.value for kv in status.values}
        return values


def dropped(diag: dict) -> Counter:
    """reports_dropped_<reason> counters of a node's /diagnostics."""
    prefix = "reports_dropped_"
    return Counter({k[len(prefix):]: int(v) for k, v in diag.items() if k.startswith(prefix)})


# --------------------------------------------------------------------------- pure functions
def make_reports(n: int, t_s: float) -> list[V2VReport]:
    """n connected vehicles 90 m apart over both lanes, all at 10 m/s (5 m per 0.5 s)."""
    return [V2VReport(vehicle_id=f"cv{i}", lane=i % 2, position_m=50.0 + 90.0 * i + 10.0 * (t_s - 10.0),
                      speed_mps=10.0, accel_mps2=0.0, stamp=to_time_msg(t_s), has_leader=False,
                      gap_m=math.nan, leader_speed_mps=math.nan) for i in range(n)]


def test_impairments_are_seeded_and_never_modify_their_input():
    reports = make_reports(8, 12.0)
    before = [(r.vehicle_id, r.position_m, r.speed_mps, r.stamp.sec) for r in reports]
    spec = imp.ImpairmentSpec(drop_p=0.3, stale_p=0.2, corrupt_p=0.3, jump_p=0.2, jump_position_m=100.0,
                              duplicate_p=0.3, delay_steps=1, jitter_steps=2, reorder=True)
    runs = []
    for _ in range(2):
        im = imp.V2VImpairer(spec, seed=7)
        out = [[(r.vehicle_id, r.position_m, r.stamp.sec) for r in im.process(reports)] for _ in range(10)]
        runs.append((out, dict(im.counts)))
    assert runs[0] == runs[1]                                     # same seed, same faults
    assert [(r.vehicle_id, r.position_m, r.speed_mps, r.stamp.sec) for r in reports] == before
    c = runs[0][1]
    assert c["received"] == 80 and 0 < c["dropped"] < 80 and c["duplicated"] > 0 and c["jumped"] > 0


def test_each_impairment_does_what_it_says():
    rng = np.random.default_rng(0)
    reports = make_reports(200, 12.0)
    assert len(imp.drop(reports, 0.0, rng)) == 200 and imp.drop(reports, 1.0, rng) == []
    assert 60 < len(imp.drop(reports, 0.5, rng)) < 140
    assert len(imp.duplicate(reports, 1.0, rng)) == 400
    assert sorted(r.vehicle_id for r in imp.reorder(reports, rng)) == sorted(r.vehicle_id for r in reports)
    stale = imp.make_stale(reports, 1.0, 5.0, rng)
    assert all(to_seconds(r.stamp) == pytest.approx(7.0) for r in stale)
    for kind, (field, value) in imp.CORRUPTIONS.items():
        bad = imp.corrupt_report(reports[3], kind)
        if field == "stamp":
            assert to_seconds(bad.stamp) == pytest.approx(22.0)
        else:
            got = getattr(bad, field)
            assert got == value or (math.isnan(value) and math.isnan(got))
    jumped = imp.jump(reports[:5], 1.0, rng, position_m=100.0, speed_mps=30.0)
    assert all(j.position_m == r.position_m + 100.0 and j.speed_mps == 24.0 for j, r in zip(jumped, reports))
    line = imp.DelayLine(delay_steps=2)
    assert line.push(reports[:1], rng) == [] and line.push(reports[1:2], rng) == []
    assert line.push([], rng) == reports[:1] and line.n_held == 1
    with pytest.raises(ValueError):
        imp.ImpairmentSpec(corrupt_kinds=("no_such_kind",))


# --------------------------------------------------------------------------- node level
class FakeBridge(Node):
    """Publishes /clock and hand-made arrays on /v2v_raw (or /v2v)."""

    def __init__(self, topic: str = RAW_TOPIC, **kwargs):
        super().__init__("fake_bridge", **kwargs)
        self.clock = self.create_publisher(Clock, "/clock", CLOCK_QOS)
        self.v2v = self.create_publisher(V2VArray, topic, LOSSLESS_QOS)

    def send(self, t_s: float, reports) -> None:
        self.clock.publish(Clock(clock=to_time_msg(t_s)))
        msg = V2VArray(reports=list(reports))
        msg.header.stamp = to_time_msg(t_s)
        self.v2v.publish(msg)


def run_relay_stream(graph, spec: imp.ImpairmentSpec, n_steps: int = 20, n_vehicles: int = 8):
    """FakeBridge -> V2VRelay(spec) -> estimator for n_steps arrays (lockstep on the
    estimator's cycles); returns (relay, estimator, collector)."""
    collector = graph.add(Collector)
    est = graph.add(EstimatorNode, parameter_overrides=[Parameter("use_sim_time", value=True),
                                                        Parameter("v2v_source_node", value="v2v_relay")])
    relay = graph.add(V2VRelay, parameter_overrides=spec_params(spec, seed=3))
    fake = graph.add(FakeBridge)
    assert graph.spin_until(lambda: fake.v2v.get_subscription_count() >= 1
                            and relay.pub.get_subscription_count() >= 2, 10.0)
    for k in range(1, n_steps + 1):
        t = 10.0 + 0.5 * k
        fake.send(t, make_reports(n_vehicles, t))
        assert graph.spin_until(lambda: collector.has_estimate(t), 10.0), f"no estimate for t={t}"
    assert len(collector.estimates) == n_steps
    # /diagnostics counters are cumulative: wait until the last cycle's have arrived
    graph.spin_until(lambda: dropped(collector.diag("ecolc_estimator")) == est_drops(est), 5.0)
    return relay, est, collector


def est_drops(est: EstimatorNode) -> Counter:
    """What the estimator node itself counted (to compare with what /diagnostics said)."""
    return dropped(dict(est.diagnostics.counters))


def test_bad_values_of_every_kind_are_rejected_and_counted_by_reason(graph):
    relay, est, col = run_relay_stream(graph, imp.ImpairmentSpec(corrupt_p=0.4))
    expected = relay.impairer.expected_rejections()
    assert sum(expected.values()) > 20 and len(expected) >= 6        # most kinds were injected
    assert dropped(col.diag("ecolc_estimator")) == est_drops(est) == expected
    assert not col.bad_estimates and col.estimates[-1][1] > 0


@pytest.mark.parametrize("name, spec, check", [
    ("duplicated", imp.ImpairmentSpec(duplicate_p=0.3),
     lambda c, d: d == Counter(duplicate=c["duplicated"]) and c["duplicated"] > 10),
    ("stale", imp.ImpairmentSpec(stale_p=0.3, stale_age_s=5.0),
     lambda c, d: d == Counter(stale=c["stale"]) and c["stale"] > 10),
    ("delayed 1 s (within max_age_s)", imp.ImpairmentSpec(delay_steps=2),
     lambda c, d: not d and c["delivered"] == c["received"] - 16),
    ("delayed 2 s (older than max_age_s)", imp.ImpairmentSpec(delay_steps=4),
     lambda c, d: d == Counter(stale=c["delivered"])),
    ("jitter and reorder", imp.ImpairmentSpec(jitter_steps=3, reorder=True),
     lambda c, d: d["out_of_order"] > 0 and set(d) <= {"out_of_order", "stale"}),
    ("50 % loss", imp.ImpairmentSpec(drop_p=0.5),
     lambda c, d: not d and 0.3 < c["dropped"] / c["received"] < 0.7),
], ids=lambda x: x if isinstance(x, str) else "")
def test_channel_impairments_are_accounted_for(graph, name, spec, check):
    relay, est, col = run_relay_stream(graph, spec)
    counts, drops = relay.impairer.counts, dropped(col.diag("ecolc_estimator"))
    assert check(counts, drops), (name, dict(counts), dict(drops))
    assert not col.bad_estimates
    if name.startswith("delayed 2 s"):
        assert all(n_meas == 0 for _, n_meas, _ in col.estimates)   # predicting only
    else:
        assert col.estimates[-1][1] > 0


def test_impossible_position_and_speed_jumps_are_rejected_as_implausible(graph):
    collector = graph.add(Collector)
    est = graph.add(EstimatorNode, parameter_overrides=[Parameter("use_sim_time", value=True),
                                                        Parameter("v2v_source_node", value="fake_bridge")])
    fake = graph.add(FakeBridge, topic="/v2v")
    assert graph.spin_until(lambda: fake.v2v.get_subscription_count() >= 1, 10.0)

    def jumper(t, k):
        x, v = 200.0 + 10.0 * (t - 10.0), 10.0
        if k == 5:
            x += 150.0           # teleported 150 m ahead in 0.5 s
        if k == 9:
            v = 24.0             # 10 -> 24 m/s in 0.5 s with 0 m/s^2 reported
        if k == 13:
            x -= 40.0            # moved 40 m backwards
        return V2VReport(vehicle_id="jumper", lane=1, position_m=x, speed_mps=v, stamp=to_time_msg(t),
                         gap_m=math.nan, leader_speed_mps=math.nan)

    for k in range(1, 17):
        t = 10.0 + 0.5 * k
        fake.send(t, make_reports(4, t) + [jumper(t, k)])
        assert graph.spin_until(lambda: collector.has_estimate(t), 10.0)
    assert graph.spin_until(lambda: dropped(collector.diag("ecolc_estimator")) == est_drops(est), 5.0)
    assert dropped(collector.diag("ecolc_estimator")) == Counter(implausible_jump=3)
    # every other report of the jumper (and of the others) was accepted
    assert est.core.filter.rejected == Counter(implausible_jump=3)
    assert not collector.bad_estimates


# --------------------------------------------------------------------------- closed loop
SHORT_RUN = {"simulation.end_s": 60.0, "demand.window_s": 10.0}   # the CAV reaches the signal at ~57 s


def red_light_crossings(col: Collector) -> list:
    """Signal state at each stop-line crossing of the CAV (ground truth vs the last SPaT)."""
    spats = sorted(((to_seconds(m.header.stamp), m) for m in col.msgs["/spat"]), key=lambda p: p[0])
    crossings, prev_x, i, last = [], None, 0, None
    for gt in sorted(col.msgs["/sim/ground_truth"], key=lambda m: to_seconds(m.header.stamp)):
        t = to_seconds(gt.header.stamp)
        while i < len(spats) and spats[i][0] <= t:
            last = spat_intervals(spats[i][1], spats[i][0])
            i += 1
        cav = [v for v in gt.vehicles if v.vehicle_type == VehicleTruth.TYPE_CAV]
        if not cav or last is None:
            continue
        x = cav[0].position_m
        if prev_x is not None and prev_x < last.stop_line_m <= x:
            state = next((s for s, a, b in last.intervals if a <= t < b), None)
            crossings.append(state)
        prev_x = x
    return crossings


def closed_loop(tmp: Path, spec: imp.ImpairmentSpec, seed: int, hint: int):
    with sumo_signal_log() as signal_log, lease_domain(hint=hint) as lease, \
            InProcessGraph(domain_id=lease.domain_id) as g:
        nodes = add_eco_graph(g, tmp, overrides=SHORT_RUN, impairment=spec, seed=seed)
        col = g.add(Collector)
        bridge = nodes["bridge"]
        assert not start_when_matched(g, bridge), "the collector sees every step"
        assert g.spin_until(lambda: bridge.summary is not None, timeout_s=240.0, poll_s=0.05)
        g.spin_until(lambda: len(col.estimates) >= bridge.summary["bridge"]["steps"] - 1, 3.0)
        return {"summary": bridge.summary, "exit_code": bridge.exit_code, "col": col, "signal": signal_log,
                "injected": dict(nodes["relay"].impairer.counts),
                "expected": nodes["relay"].impairer.expected_rejections()}


LOSS_RATES = (0.0, 0.25, 0.5)


@pytest.fixture(scope="module")
def loss_runs(tmp_path_factory):
    return {p: closed_loop(tmp_path_factory.mktemp(f"loss{int(100 * p)}"), imp.ImpairmentSpec(drop_p=p),
                           seed=11, hint=50 + i) for i, p in enumerate(LOSS_RATES)}


def assert_safe_run(run):
    s = run["summary"]
    assert run["exit_code"] == 0 and s["error"] is None, s["error"]
    assert s["collisions"] == 0 and s["cav_collisions"] == 0
    assert s["bridge"]["lockstep_timeouts"] == 0 and s["bridge"]["commands_rejected"] == 0
    crossings = red_light_crossings(run["col"])
    assert crossings and all(c in ("green", "yellow") for c in crossings), crossings
    # and by SUMO's own letters (not through our SUMO -> SPaT map)
    cav = sorted((to_seconds(gt.header.stamp), v.position_m, v.lane) for gt in run["col"].msgs["/sim/ground_truth"]
                 for v in gt.vehicles if v.vehicle_type == VehicleTruth.TYPE_CAV)
    letters = cav_crossings(run["signal"], cav)
    assert len(letters) == 1 and letters[0] in "Ggy", letters
    commands = run["col"].msgs["/ego/accel_cmd"]
    assert len(commands) >= 90
    assert all(math.isfinite(c.accel_mps2) and -4.5 - 1e-9 <= c.accel_mps2 <= 2.6 + 1e-9 for c in commands)
    assert not run["col"].bad_estimates
    assert "spat_rejected" not in run["col"].diag("ecolc_controller")


@pytest.mark.sumo
@pytest.mark.parametrize("loss", LOSS_RATES)
def test_closed_loop_survives_v2v_loss(loss_runs, loss):
    run = loss_runs[loss]
    assert_safe_run(run)
    inj = run["injected"]
    assert inj["dropped"] / max(inj["received"], 1) == pytest.approx(loss, abs=0.08)
    # a lost report is simply absent: nothing is rejected (vehicles driving off the end
    # of the estimated corridor are the only natural rejections)
    assert set(dropped(run["col"].diag("ecolc_estimator"))) <= {"outside_corridor"}


@pytest.mark.sumo
def test_estimator_keeps_measuring_with_what_arrives(loss_runs):
    """Lost reports never reach the estimator, so it cannot count them; it uses the
    reports that do arrive, in every cycle (none predict-only once the corridor fills)."""
    for p in LOSS_RATES:
        meas = [n for t, n, _ in loss_runs[p]["col"].estimates if t >= 10.0]
        assert len(meas) >= 99 and min(meas) > 0, (p, min(meas))
    mean_meas = [np.mean([n for t, n, _ in loss_runs[p]["col"].estimates if t >= 10.0]) for p in LOSS_RATES]
    assert mean_meas[-1] <= mean_meas[0], mean_meas   # fewer reports, no more rows


@pytest.mark.sumo
def test_closed_loop_with_every_v2v_fault_at_once(tmp_path):
    spec = imp.ImpairmentSpec(drop_p=0.2, stale_p=0.05, corrupt_p=0.1, jump_p=0.05, jump_position_m=120.0,
                              jump_speed_mps=12.0, duplicate_p=0.1, delay_steps=1, jitter_steps=2,
                              reorder=True)
    run = closed_loop(tmp_path, spec, seed=5, hint=57)
    assert_safe_run(run)
    drops = dropped(run["col"].diag("ecolc_estimator"))
    inj = run["injected"]
    assert inj["jumped"] > 0 and drops["implausible_jump"] > 0
    assert drops["duplicate"] > 0 and drops["out_of_order"] > 0 and drops["stale"] > 0
    # Every kind of bad value shows up under its reason. Exact counts are checked at
    # node level: here a report can be both stale and corrupted (counted once) or
    # still be in the delay line when the run ends.
    expected = run["expected"]
    assert all(drops[reason] > 0 for reason in expected), (dict(expected), dict(drops))
    assert sum(drops[r] for r in expected) >= 0.9 * sum(expected.values()), (dict(expected), dict(drops))
