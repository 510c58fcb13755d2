"""sumo_bridge.run_summary (the run's summary.json and lane_changes.json), the bridge's
parameters and the messages the bridge builds beside its node (no rclpy, no SUMO)."""
from __future__ import annotations

import json
import math

import pytest

from ecolc_model.ego import EgoState
from ecolc_model.lane_change_truth import TrueLaneChange
from ecolc_model.signal import PhaseInterval, SpatInfo
from ecolc_msgs.msg import MovementState
from sumo_bridge import convert
from sumo_bridge.bridge_params import BridgeParams
from sumo_bridge.interventions import InterventionLog
from sumo_bridge.records import CAV_DRIVING, StepResult
from sumo_bridge.run_summary import (BridgeCounts, bridge_section, close_session, oracle_events, run_summary,
                                     write_summary)

LANE_CHANGE = TrueLaneChange(time_s=12.5, position_m=310.0, from_lane=0, to_lane=1, speed_mps=8.25, vehicle_id="hv.7")


class FakeSession:
    def __init__(self, fail_summary=False, fail_close=False):
        self.fail_summary, self.fail_close, self.closed = fail_summary, fail_close, False
        self.lane_changes = [LANE_CHANGE]

    def summary(self):
        if self.fail_summary:
            raise RuntimeError("no metrics")
        return {"energy_road_load_J": 1234.5, "travel_time_s": 60.0}

    def close(self):
        self.closed = True
        if self.fail_close:
            raise RuntimeError("SUMO gone")


def test_closing_writes_the_lane_changes_and_survives_failures(tmp_path):
    warnings = []
    session = FakeSession()
    assert close_session(session, tmp_path, warnings.append) == {"energy_road_load_J": 1234.5, "travel_time_s": 60.0}
    assert session.closed and warnings == []
    assert json.loads((tmp_path / "lane_changes.json").read_text()) == [
        {"time_s": 12.5, "vehicle_id": "hv.7", "from_lane": 0, "to_lane": 1, "speed_mps": 8.25, "position_m": 310.0}]
    broken = FakeSession(fail_summary=True, fail_close=True)
    assert close_session(broken, tmp_path / "missing", warnings.append) == {"summary_error": "no metrics"}
    assert broken.closed                                   # closed although the file failed
    assert [w.split(":")[0] for w in warnings] == ["could not write lane_changes.json", "closing SUMO"]
    assert close_session(None, tmp_path, warnings.append) == {}


def test_the_summary_keys_and_their_order(tmp_path):
    counts = BridgeCounts(commands_received=140, steps=150, ego_states=141)
    counts.lockstep_timeouts += 1
    log = InterventionLog()
    for mode, cause in ((0, ""), (1, "no_plan"), (1, "no_plan"), (0, "")):
        log.observe(mode, cause)
    bridge = bridge_section(counts, BridgeParams(), wall_s=2.0, sim_time_s=75.0)
    assert bridge == {"commands_received": 140, "commands_rejected": 0, "commands_late": 0, "lockstep_timeouts": 1,
                      "steps": 150, "safe_action_steps": 0, "ego_states": 141, "cav_mode": "external",
                      "clock_mode": "lockstep", "wall_time_s": 2.0, "sim_time_s": 75.0,
                      "sim_seconds_per_wall_second": 37.5}
    assert bridge_section(counts, BridgeParams(), 0.0, 0.0)["sim_seconds_per_wall_second"] is None
    summary = run_summary({"energy_road_load_J": 1234.5}, bridge, log, {"command_timeouts": 0}, "default", 7,
                          {"controller_steps": 3}, None, False)
    assert list(summary) == ["energy_road_load_J", "bridge", "safety_interventions", "safety_interventions_by_cause",
                             "safety_intervention_steps_by_cause", "controller_mode_steps", "gate", "scenario",
                             "driven_by", "error", "interrupted"]
    assert summary["safety_interventions"] == 1 and summary["controller_mode_steps"] == {"fallback": 2, "optimal": 2}
    assert summary["scenario"] == {"name": "default", "seed": 7}
    path = write_summary(tmp_path, dict(summary, energy_road_load_J=float("nan")))
    assert path == tmp_path / "summary.json" and math.isnan(json.loads(path.read_text())["energy_road_load_J"])


def test_oracle_events_come_from_a_previous_runs_file(tmp_path):
    assert oracle_events(0.0, "") is None
    with pytest.raises(ValueError, match="oracle_horizon_s > 0 needs oracle_events_file"):
        oracle_events(6.0, "")
    (tmp_path / "lane_changes.json").write_text(json.dumps([LANE_CHANGE.to_dict()]))
    assert oracle_events(6.0, str(tmp_path / "lane_changes.json")) == [LANE_CHANGE]
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(ValueError):
        oracle_events(6.0, str(tmp_path / "bad.json"))
    with pytest.raises(OSError):
        oracle_events(6.0, str(tmp_path / "none.json"))


def test_bridge_params_refuse_unknown_modes():
    assert BridgeParams().lockstep and not BridgeParams(clock_mode="realtime").lockstep
    assert BridgeParams().overrides == [""] and BridgeParams().overrides is not BridgeParams().overrides
    with pytest.raises(ValueError, match="parameter cav_mode: 'sumo' is not one of external, krauss, glosa"):
        BridgeParams(cav_mode="sumo")
    with pytest.raises(ValueError, match="parameter clock_mode: 'fast' is not one of lockstep, realtime"):
        BridgeParams(clock_mode="fast")


def test_spat_message_of_a_step():
    phases = (PhaseInterval("red", 30.0, 40.5), PhaseInterval("green", 40.5, 71.0), PhaseInterval("yellow", 71.0, 74.0))
    ego = EgoState(position_m=412.25, speed_mps=9.0, accel_mps2=0.0, lane=1, has_leader=False,
                   gap_m=math.inf, leader_speed_mps=math.nan)
    step = StepResult(35.5, (), ego, SpatInfo(500.0, phases, 35.5), (), CAV_DRIVING, spat_signal_group=2)
    msg = convert.spat_msg(step, "tls")
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (35, 500_000_000)
    assert msg.intersection_id == "tls" and msg.stop_line_position_m == 500.0
    assert msg.distance_to_stop_line_m == 87.75
    (movement,) = msg.movements
    assert movement.signal_group == 2 and movement.event_state == MovementState.STOP_AND_REMAIN
    assert movement.min_end_time_s == movement.max_end_time_s == movement.likely_end_time_s == 40.5
    assert [(p.event_state, p.start_time_s, p.end_time_s) for p in movement.upcoming] == [
        (MovementState.STOP_AND_REMAIN, 30.0, 40.5), (MovementState.PROTECTED_MOVEMENT_ALLOWED, 40.5, 71.0),
        (MovementState.PROTECTED_CLEARANCE, 71.0, 74.0)]
    assert convert.spat_msg(step, "tls", t_s=99.0).header.stamp.sec == 99      # a replay's own time


def test_future_lane_changes_message():
    msg = convert.future_lane_changes_msg([LANE_CHANGE], 12.0)
    assert msg.header.stamp.sec == 12 and msg.lane_change_model_enabled
    (event,) = msg.lane_changes
    assert (event.time_s, event.position_m, event.from_lane, event.to_lane, event.speed_mps, event.vehicle_id,
            event.probability) == (12.5, 310.0, 0, 1, 8.25, "hv.7", 1.0)
    assert list(convert.future_lane_changes_msg([], 3.0).lane_changes) == []
