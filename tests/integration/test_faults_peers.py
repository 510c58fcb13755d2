"""Fault injection: the estimator and then the predictor killed mid-run (docs/fault_injection.md).

One closed-loop eco-lc run in lockstep with a recorder: the estimator is taken out
of the graph (``graph.remove``: destroyed, like a crashed process) at t ≈ 20 s and a
new instance added at t ≈ 24 s; the predictor likewise at t ≈ 30 s and 34 s. The
controller must fall back to its safe law within one control period (1 s) and return
to optimal control when the peer is back; the bridge and the recorder keep running.
"""
from __future__ import annotations

import math
from collections import defaultdict

import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message

from ecolc_bag.bag_reader import BagReader
from ecolc_bag.recorder_node import Recorder
from ecolc_common.qos import LOSSLESS_QOS
from ecolc_common.timeconv import to_seconds
from ecolc_system.domain_lease import lease_domain
from ecolc_msgs.msg import AccelCommand, TrafficPrediction
from ecolc_system.graph import InProcessGraph, start_when_matched
from ecolc_system.v2v_relay import add_eco_graph, vehicle_node_factory

pytestmark = [pytest.mark.sumo, pytest.mark.dds]

CONTROL_PERIOD_S = 1.0
OUTAGES = {"estimator": (20.0, 24.0), "predictor": (30.0, 34.0)}   # (kill at, re-add at) [sim s]
#: wall-clock waits while a peer is down (the fault under test): the controller gives up
#: on the prediction after 1 s, the bridge on a step's answers a little later. While
#: every peer runs, the lockstep waits of ``run_graph.LOCKSTEP_NODE_PARAMS`` (10 s, 60 s)
#: hold, so that a prediction late on a loaded machine is waited for, not a fallback.
DOWN_WAITS = {"controller": ("prediction_wait_s", 1.0), "bridge": ("clock.lockstep.timeout_s", 1.2)}


def wait_attribute(node, path: str):
    """The object and attribute name that a dotted ``path`` of DOWN_WAITS names on ``node``."""
    *parents, name = path.split(".")
    for parent in parents:
        node = getattr(node, parent)
    return node, name
RECORDED = ["/clock", "/ego/accel_cmd", "/traffic/prediction", "/diagnostics"]


class Commands(Node):
    def __init__(self, **kwargs):
        super().__init__("command_collector", **kwargs)
        self.msgs = defaultdict(list)
        for topic, t in (("/ego/accel_cmd", AccelCommand), ("/traffic/prediction", TrafficPrediction)):
            self.create_subscription(t, topic, lambda m, k=topic: self.msgs[k].append(m), LOSSLESS_QOS)


@pytest.fixture(scope="module")
def outage_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("peers")
    events = {}
    with lease_domain(hint=63) as lease, InProcessGraph(domain_id=lease.domain_id) as g:
        recorder = g.add(Recorder, output=str(tmp / "bag"), topics=RECORDED)
        nodes = add_eco_graph(g, tmp / "run", overrides={"simulation.end_s": 40.0, "demand.window_s": 10.0})
        col = g.add(Commands)
        bridge = nodes["bridge"]
        long_waits = {role: getattr(*wait_attribute(nodes[role], name)) for role, (name, _) in DOWN_WAITS.items()}
        assert not start_when_matched(g, bridge, recorder), "recorder and collector see every step"
        for role, (t_kill, t_back) in OUTAGES.items():
            assert g.spin_until(lambda: bridge._t_s >= t_kill, 300.0)
            for peer, (name, value) in DOWN_WAITS.items():
                setattr(*wait_attribute(nodes[peer], name), value)
            events[f"{role}_killed"] = bridge._t_s
            g.remove(nodes[role])
            recorded_at_kill = sum(recorder.counts.values())
            assert g.spin_until(lambda: bridge._t_s >= t_back, 300.0)
            events[f"{role}_recorded_during_outage"] = sum(recorder.counts.values()) - recorded_at_kill
            cls, extra = vehicle_node_factory("eco-lc", role)
            events[f"{role}_back"] = bridge._t_s
            nodes[role] = g.add(cls, parameter_overrides=[
                Parameter(k, value=v) for k, v in {"use_sim_time": True, **extra}.items()])
            # the lockstep waits again once the new peer has answered its first step
            assert g.spin_until(lambda: nodes[role].n_cycles >= 1, 300.0)
            for peer, name in ((p, n) for p, (n, _) in DOWN_WAITS.items()):
                setattr(*wait_attribute(nodes[peer], name), long_waits[peer])
        assert g.spin_until(lambda: bridge.summary is not None, 300.0, poll_s=0.05)
        # the controller answers the last ego state too: wait for that answer in both
        # the collector and the recorder before the bag is closed
        t_end = bridge._t_s
        g.spin_until(lambda: any(to_seconds(c.header.stamp) >= t_end - 1e-6 for c in col.msgs["/ego/accel_cmd"])
                     and recorder.counts.get("/ego/accel_cmd", 0) >= len(col.msgs["/ego/accel_cmd"]), 5.0)
        g.remove(recorder)   # closes the bag
    return {"events": events, "summary": bridge.summary, "exit_code": bridge.exit_code,
            "commands": sorted(col.msgs["/ego/accel_cmd"], key=lambda c: to_seconds(c.header.stamp)),
            "bag": tmp / "bag"}


def commands_between(run, t0, t1):
    return [c for c in run["commands"] if t0 - 1e-6 <= to_seconds(c.header.stamp) < t1 - 1e-6]


@pytest.mark.parametrize("role", list(OUTAGES))
def test_controller_falls_back_within_one_control_period_and_recovers(outage_run, role):
    ev = outage_run["events"]
    t_kill, t_back = ev[f"{role}_killed"], ev[f"{role}_back"]
    before = commands_between(outage_run, t_kill - 3.0, t_kill)
    assert before and all(c.mode != AccelCommand.MODE_FALLBACK for c in before)
    down = commands_between(outage_run, t_kill, t_back)
    first_fallback = next(c for c in down if c.mode == AccelCommand.MODE_FALLBACK)
    t_fb = to_seconds(first_fallback.header.stamp)
    assert t_fb <= t_kill + CONTROL_PERIOD_S + 1e-6, (t_kill, t_fb)
    assert "prediction stale or missing" in first_fallback.reason
    # SPaT kept coming every step: judged on its own stamps, it is never called stale
    assert not any("SPaT stale" in c.reason for c in down), [c.reason for c in down]
    # from then on the safe law until the peer is back, with finite, bounded commands
    rest = [c for c in down if to_seconds(c.header.stamp) >= t_fb]
    assert all(c.mode == AccelCommand.MODE_FALLBACK for c in rest)
    assert all(math.isfinite(c.accel_mps2) and -4.5 - 1e-9 <= c.accel_mps2 <= 2.6 + 1e-9 for c in down)
    after = commands_between(outage_run, t_back, t_back + 3.0)
    recovered = [c for c in after if c.mode == AccelCommand.MODE_OPTIMAL]
    assert recovered, [(to_seconds(c.header.stamp), c.mode, c.reason) for c in after]
    assert to_seconds(recovered[0].header.stamp) <= t_back + 2.0 * CONTROL_PERIOD_S + 1e-6


def test_bridge_keeps_running_through_the_outages(outage_run):
    s = outage_run["summary"]
    assert outage_run["exit_code"] == 0 and s["error"] is None
    b = s["bridge"]
    assert b["steps"] == 80 and s["sim_time_s"] == pytest.approx(40.0)   # every step was taken
    assert b["lockstep_timeouts"] > 0          # logged and counted, not fatal
    assert s["collisions"] == 0
    # the controller answered every ego state once, also while it was in fallback
    stamps = [to_seconds(c.header.stamp) for c in outage_run["commands"]]
    assert len(set(stamps)) == len(stamps) >= 60


def test_recorder_keeps_recording_through_the_outages(outage_run):
    ev = outage_run["events"]
    for role in OUTAGES:
        assert ev[f"{role}_recorded_during_outage"] > 0
    reader = BagReader(outage_run["bag"])
    info = reader.info()
    assert info.complete
    stamps = [to_seconds(deserialize_message(m.data, AccelCommand).header.stamp)
              for m in reader.messages(topics=["/ego/accel_cmd"])]
    collected = [to_seconds(c.header.stamp) for c in outage_run["commands"]]
    assert sorted(stamps) == collected, sorted(set(collected) ^ set(stamps))
    for t_kill, t_back in OUTAGES.values():
        assert any(t_kill < t < t_back for t in stamps)   # commands of the outage are in the bag
    # no prediction was published while a peer was down
    preds = [to_seconds(deserialize_message(m.data, TrafficPrediction).header.stamp)
             for m in reader.messages(topics=["/traffic/prediction"])]
    kill, back = ev["estimator_killed"], ev["estimator_back"]
    assert not any(kill + 1.0 < t < back for t in preds)
