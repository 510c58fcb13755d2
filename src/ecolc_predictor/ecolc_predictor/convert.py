"""Messages <-> the predictor's core types: the one place of the predictor package that
reads or builds ``ecolc_msgs`` (no rclpy import)."""
from __future__ import annotations

from typing import List, Optional

import numpy as np

from ecolc_common.spat_conv import spat_intervals
from ecolc_common.timeconv import to_seconds
from ecolc_model.lane_change import LaneChangeEvent
from ecolc_model.reports import V2VReport
from ecolc_model.signal import SpatInfo
from ecolc_msgs import msg as m
from ecolc_common.ego_conv import ego_state
from ecolc_model.ego import EgoState
from ecolc_model.grid import CellGrid
from ecolc_predictor.ego_plan import EgoPlan
from ecolc_predictor.predictor_cycle import EstimateInput
from ecolc_predictor.predictor_core import Prediction
from ecolc_predictor.predictor_inputs import V2VInput


def estimate_from_msg(msg: m.TrafficState) -> EstimateInput:
    grid = CellGrid(int(msg.n_lanes), int(msg.n_cells), float(msg.cell_length_m), float(msg.origin_m))
    return EstimateInput(to_seconds(msg.header.stamp), grid, msg.density_veh_per_m, msg.speed_mps, msg.speed_var)


def v2v_from_msg(msg: m.V2VArray) -> V2VInput:
    return V2VInput(to_seconds(msg.header.stamp),
                    tuple(V2VReport.from_msg(r, to_seconds(r.stamp)) for r in msg.reports))


def ego_from_msg(e: m.EgoState) -> EgoState:
    return ego_state(e)


def spat_from_msg(msg: m.SPaT) -> Optional[SpatInfo]:
    """The corridor movement's intervals; None for a malformed message."""
    return spat_intervals(msg, to_seconds(msg.header.stamp))


def plan_from_msg(msg: m.AccelCommand) -> Optional[EgoPlan]:
    """The CAV's last plan of an ``/ego/accel_cmd`` (None when it holds none)."""
    return EgoPlan.from_command(to_seconds(msg.header.stamp), float(msg.plan_dt_s), msg.planned_accel_mps2)


def lane_changes_from_msg(msg: m.TrafficPrediction) -> List[LaneChangeEvent]:
    """The lane changes of a ``TrafficPrediction`` (the oracle's true future ones)."""
    return [LaneChangeEvent(float(e.time_s), float(e.position_m), int(e.from_lane), int(e.to_lane),
                            float(e.speed_mps), str(e.vehicle_id), float(e.probability)) for e in msg.lane_changes]


def prediction_msg(pred: Prediction, est_msg: m.TrafficState, lc_enabled: bool) -> m.TrafficPrediction:
    """``/traffic/prediction`` of one cycle, with the estimate's header and grid."""
    msg = m.TrafficPrediction()
    msg.header = est_msg.header
    msg.dt_s = float(pred.times_s[1] - pred.times_s[0]) if len(pred.times_s) > 1 else 1.0
    msg.n_steps = len(pred.times_s)
    msg.n_lanes, msg.n_cells = est_msg.n_lanes, est_msg.n_cells
    msg.cell_length_m, msg.origin_m = est_msg.cell_length_m, est_msg.origin_m
    msg.density_veh_per_m = pred.rho.ravel().tolist()
    msg.speed_mps = pred.v.ravel().tolist()
    msg.lane_changes = [
        m.LaneChangeEvent(time_s=float(e.time_s), position_m=float(e.position_m), from_lane=int(e.from_lane),
                          to_lane=int(e.to_lane), speed_mps=float(e.speed_mps), vehicle_id=str(e.vehicle_id),
                          in_front_of_ego=bool(f), probability=float(e.probability))
        for e, f in zip(pred.events, pred.in_front_of_ego)]
    for field, p in (("preceding", pred.preceding), ("cut_in", pred.cut_in)):
        if p is not None:
            setattr(msg, field, m.PrecedingTrajectory(
                time_s=p.t_s.tolist(), position_m=p.position_m.tolist(), speed_mps=p.speed_mps.tolist(),
                sigma_m=p.sigma_m.tolist(), source=bytes(p.source.astype(np.uint8).tolist())))
    msg.cut_in_probability = float(pred.cut_in_probability)
    msg.lane_change_model_enabled = bool(lc_enabled)
    return msg
