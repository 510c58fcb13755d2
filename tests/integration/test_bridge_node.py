"""The sumo_bridge node over real DDS (in-process graph on a private domain) and as an executable."""
from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from collections import defaultdict

import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter

from ecolc_common.qos import LOSSLESS_QOS
from ecolc_common.timeconv import to_seconds
from ecolc_msgs.msg import AccelCommand, EgoState, GroundTruth, SPaT, V2VArray, VehicleTruth
from sumo_bridge.node import SumoBridge

pytestmark = [pytest.mark.sumo, pytest.mark.dds]

VEHICLE_LENGTH_M = 5.0
STEP_S = 0.5


class Collector(Node):
    """Keeps every message of the bridge's topics, by topic."""

    def __init__(self, **kwargs):
        super().__init__("collector", **kwargs)
        self.msgs = defaultdict(list)
        for topic, msg_type in (("/v2v", V2VArray), ("/ego/state", EgoState), ("/spat", SPaT),
                                ("/sim/ground_truth", GroundTruth)):
            self.create_subscription(msg_type, topic, lambda m, t=topic: self.msgs[t].append(m),
                                     LOSSLESS_QOS)


class Commander(Node):
    """Answers each ego state with +1 m/s^2 below 6 m/s and -1 m/s^2 above 9 m/s (else 0)."""

    def __init__(self, **kwargs):
        super().__init__("commander", **kwargs)
        self.pub = self.create_publisher(AccelCommand, "/ego/accel_cmd", LOSSLESS_QOS)
        self.create_subscription(EgoState, "/ego/state", self.on_state, LOSSLESS_QOS)
        self.sent = {}      # stamp [s] -> (speed at that step, commanded accel)
        self.accel = 0.0

    def on_state(self, msg: EgoState) -> None:
        if msg.speed_mps > 9.0:
            self.accel = -1.0
        elif msg.speed_mps < 6.0:
            self.accel = 1.0
        cmd = AccelCommand(accel_mps2=self.accel, plan_dt_s=STEP_S, planned_accel_mps2=[self.accel],
                           mode=AccelCommand.MODE_OPTIMAL)
        cmd.header.stamp = msg.header.stamp
        self.sent[to_seconds(msg.header.stamp)] = (msg.speed_mps, self.accel)
        self.pub.publish(cmd)


def bridge_params(run_dir, **extra):
    """Paused: ``start_when_matched`` starts it once every peer is matched."""
    values = {"run_dir": str(run_dir), "start_paused": True, "controller_node": "commander", **extra}
    return [Parameter(k, value=v) for k, v in values.items()]


@pytest.fixture(scope="module")
def krauss_run(tmp_path_factory):
    """One krauss run of the default scenario, every message collected over DDS."""
    from ecolc_system.graph import InProcessGraph, pick_domain_id, start_when_matched

    run_dir = tmp_path_factory.mktemp("krauss")
    with InProcessGraph(domain_id=pick_domain_id(31)) as graph:
        collector = graph.add(Collector)
        bridge = graph.add(SumoBridge, parameter_overrides=bridge_params(run_dir, cav_mode="krauss"))
        assert not start_when_matched(graph, bridge), "the collector sees every step"
        assert graph.spin_until(lambda: bridge.summary is not None, timeout_s=120.0)
        graph.spin_until(lambda: len(collector.msgs["/v2v"]) >= bridge.summary["bridge"]["steps"], 30.0)
        yield bridge, collector.msgs, run_dir


def test_every_step_is_published_and_summary_written(krauss_run):
    bridge, msgs, run_dir = krauss_run
    steps = bridge.summary["bridge"]["steps"]
    assert bridge.exit_code == 0 and bridge.summary["cav_state"] == "done"
    assert len(msgs["/v2v"]) == steps and len(msgs["/sim/ground_truth"]) == steps
    stamps = [to_seconds(m.header.stamp) for m in msgs["/v2v"]]
    assert stamps == sorted(stamps) and len(set(stamps)) == steps
    on_disk = json.loads((run_dir / "summary.json").read_text())
    assert on_disk["energy_road_load_J"] > 0 and on_disk["collisions"] == 0


def test_v2v_reports_exactly_the_connected_vehicles_and_share_matches_mpr(krauss_run):
    bridge, msgs, _ = krauss_run
    truth_by_stamp = {to_seconds(m.header.stamp): m for m in msgs["/sim/ground_truth"]}
    seen_cv, seen_other = set(), set()
    for v2v in msgs["/v2v"]:
        truth = truth_by_stamp[to_seconds(v2v.header.stamp)]
        cvs = {v.vehicle_id for v in truth.vehicles if v.vehicle_type == VehicleTruth.TYPE_CV}
        assert {r.vehicle_id for r in v2v.reports} == cvs
        seen_cv |= cvs
        seen_other |= {v.vehicle_id for v in truth.vehicles
                       if v.vehicle_type in (VehicleTruth.TYPE_HV, VehicleTruth.TYPE_SLOW)}
    # connected share (the CAV counts as connected, docs/method.md) against the scenario's MPR
    mpr = bridge.scenario.demand.mpr
    n = len(seen_cv) + len(seen_other) + 1
    share = (len(seen_cv) + 1) / n
    sigma = math.sqrt(mpr * (1 - mpr) / n)
    assert abs(share - mpr) < 3 * sigma + 0.02, (share, mpr, n)


def test_cv_leader_gap_and_speed_match_ground_truth(krauss_run):
    _, msgs, _ = krauss_run
    truth_by_stamp = {to_seconds(m.header.stamp): m for m in msgs["/sim/ground_truth"]}
    checked = 0
    for v2v in msgs["/v2v"]:
        truth = truth_by_stamp[to_seconds(v2v.header.stamp)].vehicles
        for r in v2v.reports:
            ahead = [v for v in truth if v.lane == r.lane and v.position_m > r.position_m]
            if not r.has_leader:
                assert math.isnan(r.gap_m)
                continue
            leader = min(ahead, key=lambda v: v.position_m)
            assert r.gap_m == pytest.approx(leader.position_m - VEHICLE_LENGTH_M - r.position_m, abs=0.15)
            assert r.leader_speed_mps == pytest.approx(leader.speed_mps, abs=1e-6)
            checked += 1
    assert checked > 100


def test_spat_only_within_v2i_range_and_consistent(krauss_run):
    bridge, msgs, _ = krauss_run
    assert msgs["/spat"], "the CAV passes through the V2I range"
    for m in msgs["/spat"]:
        assert 0.0 <= m.distance_to_stop_line_m <= bridge.scenario.v2i.range_m
        (movement,) = m.movements
        t = to_seconds(m.header.stamp)
        first = movement.upcoming[0]
        assert first.start_time_s <= t + 1e-6 < first.end_time_s
        assert movement.event_state == first.event_state
        assert all(a.end_time_s == pytest.approx(b.start_time_s)
                   for a, b in zip(movement.upcoming, movement.upcoming[1:]))


def test_accel_command_changes_the_cav_trajectory_as_commanded(tmp_path, krauss_run):
    from ecolc_system.graph import InProcessGraph, pick_domain_id, start_when_matched

    with InProcessGraph(domain_id=pick_domain_id(53)) as graph:
        commander = graph.add(Commander)
        collector = graph.add(Collector)
        bridge = graph.add(SumoBridge, parameter_overrides=bridge_params(
            tmp_path, cav_mode="external", lockstep_timeout_s=30.0))
        assert not start_when_matched(graph, bridge), "commander and collector see every step"
        assert graph.spin_until(lambda: bridge.summary is not None, timeout_s=120.0)
        ego = list(collector.msgs["/ego/state"])
    stats = bridge.summary["bridge"]
    assert stats["lockstep_timeouts"] == 0, "lockstep: every step waited for its command"
    assert stats["commands_received"] == len(ego)
    # speed change over step k follows the command answering step k, unless SUMO overrode it
    followed = overridden = 0
    for prev, nxt in zip(ego, ego[1:]):
        v, a = commander.sent[to_seconds(prev.header.stamp)]
        expected = max(0.0, v + a * STEP_S)
        if abs(nxt.speed_mps - expected) < 0.02:
            followed += 1
        else:
            overridden += 1
            assert nxt.speed_mps < expected, "SUMO only ever slows the CAV down (safety)"
    assert followed >= 0.8 * (len(ego) - 1)
    assert bridge.summary["overrides"] >= overridden - 1
    # the commanded CAV stays in the 6..9 m/s band, unlike Krauss at up to 15 m/s
    speeds = [m.speed_mps for m in ego[len(ego) // 4:]]
    assert max(speeds) < 9.6
    krauss_ego = krauss_run[1]["/ego/state"]
    assert max(m.speed_mps for m in krauss_ego) > 12.0


def _bridge_cmd(*ros_args):
    return [sys.executable, "-m", "sumo_bridge.node", "--ros-args", *ros_args]


def test_executable_exits_cleanly_on_sigterm_and_writes_summary(tmp_path, ros_graph):
    from rosgraph_msgs.msg import Clock

    from ecolc_common.qos import CLOCK_QOS

    clocks = []
    listener = ros_graph.add(Node, "clock_listener")
    listener.create_subscription(Clock, "/clock", lambda m: clocks.append(to_seconds(m.clock)), CLOCK_QOS)
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_graph.domain_id))
    started = time.monotonic()
    proc = subprocess.Popen(_bridge_cmd("-p", f"run_dir:={tmp_path}", "-p", "cav_mode:=external",
                                        "-p", "clock_mode:=realtime"),
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        # stop it once it has run (seen from outside: its /clock), not after a guessed sleep
        assert ros_graph.spin_until(lambda: clocks and clocks[-1] >= 1.0, 60.0), "no /clock from the bridge"
        proc.send_signal(signal.SIGTERM)
        out, _ = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    wall_s = time.monotonic() - started
    assert proc.returncode == 0, out
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["interrupted"] is True
    sim_s = summary["bridge"]["sim_time_s"]
    assert sim_s >= clocks[-1], "the summary counts every step that was published"
    # real time never runs ahead of the wall clock (it may lag under load; it catches
    # up at most 1 s, see sumo_bridge.lockstep.RealtimePacer): an upper bound that no load can break
    assert sim_s <= wall_s + 1.0 + STEP_S, (sim_s, wall_s)


def test_bad_scenario_gives_a_clear_error_and_nonzero_exit(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("demand:\n  mpr: 1.7\n")
    proc = subprocess.run(_bridge_cmd("-p", f"scenario:={bad}", "-p", f"run_dir:={tmp_path / 'r'}"),
                          capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2
    assert "demand.mpr" in proc.stderr and "[0, 1]" in proc.stderr
