"""Turn the SUMO session's dataclasses into ecolc_msgs messages (no rclpy import).

Field mapping follows docs/architecture.md; signal states map to SAE J2735 MovementPhaseState.
"""
from __future__ import annotations

import math

from ecolc_common.timeconv import to_time_msg
from ecolc_msgs.msg import (EgoState, GroundTruth, LaneChangeEvent, MovementState, PhaseInterval, SPaT,
                            TrafficPrediction, V2VArray, V2VReport, VehicleTruth)

#: SUMO-side signal state names -> J2735 event states.
J2735_STATE = {
    "green": MovementState.PROTECTED_MOVEMENT_ALLOWED,
    "yellow": MovementState.PROTECTED_CLEARANCE,
    "red": MovementState.STOP_AND_REMAIN,
}

VEHICLE_TYPE = {
    "hv": VehicleTruth.TYPE_HV,
    "cv": VehicleTruth.TYPE_CV,
    "slow": VehicleTruth.TYPE_SLOW,
    "cav": VehicleTruth.TYPE_CAV,
}


def _nan_if_none(x) -> float:
    return float("nan") if x is None else float(x)


def v2v_array_msg(reports, t_s: float) -> V2VArray:
    msg = V2VArray()
    msg.header.stamp = to_time_msg(t_s)
    msg.header.frame_id = "corridor"
    msg.reports = [
        V2VReport(
            vehicle_id=r.vehicle_id, lane=int(r.lane), position_m=float(r.position_m),
            speed_mps=float(r.speed_mps), accel_mps2=float(r.accel_mps2),
            stamp=to_time_msg(r.stamp_s), has_leader=bool(r.has_leader),
            gap_m=_nan_if_none(r.gap_m) if r.has_leader else math.nan,
            leader_speed_mps=_nan_if_none(r.leader_speed_mps) if r.has_leader else math.nan)
        for r in reports
    ]
    return msg


def ego_state_msg(ego, vehicle_id: str, t_s: float) -> EgoState:
    msg = EgoState()
    msg.header.stamp = to_time_msg(t_s)
    msg.header.frame_id = "corridor"
    msg.vehicle_id = vehicle_id
    msg.lane = int(ego.lane)
    msg.position_m = float(ego.position_m)
    msg.speed_mps = float(ego.speed_mps)
    msg.accel_mps2 = float(ego.accel_mps2)
    msg.has_leader = bool(ego.has_leader)
    msg.gap_m = _nan_if_none(ego.gap_m) if ego.has_leader else math.nan
    msg.leader_speed_mps = _nan_if_none(ego.leader_speed_mps) if ego.has_leader else math.nan
    msg.leader_id = (ego.leader_id or "") if ego.has_leader else ""
    return msg


def spat_msg(step, intersection_id: str, t_s: float | None = None) -> SPaT:
    """The SPaT of a :class:`~sumo_bridge.records.StepResult` with ``spat`` (and so the
    CAV) present, stamped ``t_s`` (None: the step's time). One movement, the CAV's: its
    state and end times are those of the first interval (min = max = likely end: a
    fixed-time plan), its distance is the CAV's to the stop line."""
    spat = step.spat
    current = spat.phases[0]
    msg = SPaT()
    msg.header.stamp = to_time_msg(step.time_s if t_s is None else t_s)
    msg.header.frame_id = "corridor"
    msg.intersection_id = str(intersection_id)
    msg.stop_line_position_m = float(spat.stop_line_m)
    msg.distance_to_stop_line_m = float(spat.stop_line_m - step.ego.position_m)
    movement = MovementState(
        signal_group=int(step.spat_signal_group), event_state=J2735_STATE[current.state],
        min_end_time_s=float(current.end_s), max_end_time_s=float(current.end_s),
        likely_end_time_s=float(current.end_s))
    movement.upcoming = [
        PhaseInterval(event_state=J2735_STATE[p.state], start_time_s=float(p.start_s),
                      end_time_s=float(p.end_s))
        for p in spat.phases
    ]
    msg.movements = [movement]
    return msg


def ground_truth_msg(truth, t_s: float) -> GroundTruth:
    msg = GroundTruth()
    msg.header.stamp = to_time_msg(t_s)
    msg.header.frame_id = "corridor"
    msg.vehicles = [
        VehicleTruth(vehicle_id=v.vehicle_id, vehicle_type=VEHICLE_TYPE[v.vtype], lane=int(v.lane),
                     position_m=float(v.position_m), speed_mps=float(v.speed_mps),
                     accel_mps2=float(v.accel_mps2))
        for v in truth
    ]
    return msg


def future_lane_changes_msg(events, t_s: float) -> TrafficPrediction:
    """Evaluation only (eco-oracle): the true lane changes ``events``
    (:class:`~ecolc_model.lane_change_truth.TrueLaneChange`) as a TrafficPrediction that
    carries only ``lane_changes``, each with probability 1."""
    msg = TrafficPrediction()
    msg.header.stamp = to_time_msg(t_s)
    msg.lane_change_model_enabled = True
    msg.lane_changes = [LaneChangeEvent(time_s=e.time_s, position_m=e.position_m, from_lane=e.from_lane,
                                        to_lane=e.to_lane, speed_mps=e.speed_mps, vehicle_id=e.vehicle_id,
                                        probability=1.0) for e in events]
    return msg
