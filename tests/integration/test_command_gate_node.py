"""The bridge's command gate in a lockstep run: the controller goes silent for 10 s
and comes back. A commander node holds the speed (0 m/s^2), stops answering
at t = 20 s and answers again from t = 30 s. Hand-computed expectation: its last command
is stamped 19.5 s; with ``gate.command_timeout_s`` 1 s the safe action (-2 m/s^2, i.e.
-1 m/s per 0.5 s step, down to 0) applies for the steps from t = 21.0 to 29.5 s (18
steps, one timeout episode), and the commander drives again from t = 30 s."""
from __future__ import annotations

import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter

from ecolc_common.qos import LOSSLESS_QOS
from ecolc_common.timeconv import to_seconds
from ecolc_msgs.msg import AccelCommand, EgoState
from sumo_bridge.node import SumoBridge

pytestmark = [pytest.mark.sumo, pytest.mark.dds]

SILENT = (20.0, 30.0)


class IntermittentCommander(Node):
    def __init__(self, **kwargs):
        super().__init__("commander", **kwargs)
        self.pub = self.create_publisher(AccelCommand, "/ego/accel_cmd", LOSSLESS_QOS)
        self.states = []
        self.create_subscription(EgoState, "/ego/state", self.on_state, LOSSLESS_QOS)

    def on_state(self, msg: EgoState) -> None:
        self.states.append(msg)
        t = to_seconds(msg.header.stamp)
        if SILENT[0] - 1e-9 <= t < SILENT[1] - 1e-9:
            return
        cmd = AccelCommand(accel_mps2=0.0, plan_dt_s=0.5, planned_accel_mps2=[0.0], mode=AccelCommand.MODE_OPTIMAL)
        cmd.header.stamp = msg.header.stamp
        self.pub.publish(cmd)


def test_silent_controller_gets_the_safe_deceleration_and_recovers(tmp_path):
    from ecolc_system.graph import InProcessGraph, pick_domain_id

    with InProcessGraph(domain_id=pick_domain_id(47)) as graph:
        cmdr = graph.add(IntermittentCommander)
        bridge = graph.add(SumoBridge, parameter_overrides=[Parameter(k, value=v) for k, v in {
            "run_dir": str(tmp_path), "cav_mode": "external", "clock_mode": "lockstep", "controller_node": "commander",
            "lockstep_timeout_s": 0.1, "start_paused": True,
            "overrides": ["simulation.end_s=45.0", "demand.window_s=10.0"]}.items()])
        assert graph.spin_until(lambda: cmdr.pub.get_subscription_count() >= 1
                                and bridge.outputs.ego.get_subscription_count() >= 1, 30.0)
        bridge.start()
        assert graph.spin_until(lambda: bridge.summary is not None, 120.0, poll_s=0.05)
        assert graph.spin_until(lambda: len(cmdr.states) == bridge.summary["bridge"]["ego_states"], 10.0)
    s = bridge.summary
    assert bridge.exit_code == 0 and s["error"] is None
    g = s["gate"]
    assert g["command_timeouts"] == 1 and g["safe_action_steps"] == {"command_timeout": 18}
    assert g["commands_rejected"] == {} and s["bridge"]["lockstep_timeouts"] == 20
    v = {round(to_seconds(m.header.stamp), 1): m.speed_mps for m in cmdr.states}
    assert min(v) < 15.0 and v[20.0] > 5.0
    for t in (20.0, 20.5):                      # within the timeout the last command (0) holds
        assert v[t + 0.5] == pytest.approx(v[t], abs=1e-6)
    for k in range(18):                          # the safe deceleration: -1 m/s per step, down to 0
        t = 21.0 + 0.5 * k
        assert v[t + 0.5] == pytest.approx(max(0.0, v[t] - 1.0), abs=1e-6), t
    for t in (30.0, 30.5, 31.0):                # the controller is back: its command (0) drives again
        assert v[t + 0.5] == pytest.approx(v[t], abs=1e-6)
