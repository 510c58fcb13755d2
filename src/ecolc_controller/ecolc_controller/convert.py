"""Messages <-> the controller's core types: the one place of the controller package
that reads or builds ``ecolc_msgs`` (no rclpy import)."""
from __future__ import annotations

from typing import Optional

import numpy as np

from ecolc_common.spat_conv import spat_intervals
from ecolc_common.timeconv import to_seconds
from ecolc_controller.controller_cycle import Command, PredictionInput
from ecolc_model.preceding import PrecedingTrajectory
from ecolc_model.signal import SpatInfo
from ecolc_common.ego_conv import ego_state
from ecolc_controller.supervisor import FALLBACK, FILTERED, HOLD, OPTIMAL
from ecolc_model.ego import EgoState
from ecolc_msgs import msg as m

MODE_CODE = {OPTIMAL: m.AccelCommand.MODE_OPTIMAL, FALLBACK: m.AccelCommand.MODE_FALLBACK,
             HOLD: m.AccelCommand.MODE_HOLD, FILTERED: m.AccelCommand.MODE_FILTERED}


def leader_from_msg(p: m.PrecedingTrajectory) -> Optional[PrecedingTrajectory]:
    """The predicted preceding vehicle (samples with a vehicle), or None."""
    n = len(p.time_s)
    if n == 0 or not (len(p.position_m) == len(p.speed_mps) == len(p.sigma_m) == len(p.source) == n):
        return None
    present = np.frombuffer(bytes(p.source), dtype=np.uint8) != m.PrecedingTrajectory.SOURCE_NONE
    if not present.any():
        return None
    return PrecedingTrajectory(np.asarray(p.time_s), np.asarray(p.position_m), np.asarray(p.speed_mps),
                               np.asarray(p.sigma_m), present=present, length_m=0.0)


def prediction_from_msg(msg: m.TrafficPrediction) -> PredictionInput:
    lanes, cells = int(msg.n_lanes), int(msg.n_cells)
    density = np.asarray(msg.density_veh_per_m, dtype=float)
    now = density[:lanes * cells].reshape(lanes, cells) if lanes * cells and density.size >= lanes * cells \
        else None   # step 0 of steps x lanes x cells: the estimate the prediction starts from
    steps = int(msg.n_steps)
    # the cells are predicted at t0 + dt, ..., t0 + n dt (ecolc_model.cell_model.rollout)
    horizon = float(msg.dt_s) * steps if steps >= 1 else float("nan")
    return PredictionInput(to_seconds(msg.header.stamp), leader_from_msg(msg.preceding),
                           leader_from_msg(msg.cut_in), float(msg.cut_in_probability),
                           now, float(msg.origin_m), float(msg.cell_length_m), horizon)


def ego_from_msg(msg: m.EgoState) -> EgoState:
    return ego_state(msg)


def spat_from_msg(msg: m.SPaT) -> tuple[Optional[SpatInfo], float, float]:
    """(the signal plan or None when malformed, the stop line as sent, the stamp)."""
    stamp_s = to_seconds(msg.header.stamp)
    return spat_intervals(msg, stamp_s), float(msg.stop_line_position_m), stamp_s


def command_msg(cmd: Command, header, plan_dt_s: float) -> m.AccelCommand:
    out = m.AccelCommand(accel_mps2=cmd.accel_mps2, plan_dt_s=float(plan_dt_s),
                         planned_accel_mps2=cmd.planned_accels_mps2, mode=MODE_CODE[cmd.mode],
                         reason=cmd.reason, cause=cmd.cause, solve_time_s=cmd.solve_time_s)
    out.header = header
    return out
