"""Messages <-> the estimator's core types: the one place of the estimator package that
reads or builds ``ecolc_msgs`` (no rclpy import)."""
from __future__ import annotations

from typing import List

from ecolc_common.spat_conv import spat_intervals
from ecolc_common.timeconv import to_seconds, to_time_msg
from ecolc_estimator.estimator_core import Estimate
from ecolc_model.grid import CellGrid
from ecolc_model.reports import V2VReport
from ecolc_model.signal import SpatInfo
from ecolc_msgs.msg import EgoState, SPaT, TrafficState, V2VArray


def reports_from_msg(msg: V2VArray) -> List[V2VReport]:
    """The reports of a ``/v2v`` array, each with its own stamp."""
    return [V2VReport.from_msg(r, to_seconds(r.stamp)) for r in msg.reports]


def ego_report_from_msg(msg: EgoState) -> V2VReport:
    """The CAV's ``/ego/state`` as one more report, stamped with its header."""
    return V2VReport.from_msg(msg, to_seconds(msg.header.stamp))


def spat_from_msg(msg: SPaT) -> SpatInfo | None:
    """The corridor movement's intervals; None for a malformed message."""
    return spat_intervals(msg, to_seconds(msg.header.stamp))


def traffic_state_msg(est: Estimate, grid: CellGrid) -> TrafficState:
    """``/traffic/estimate`` of one cycle's :class:`Estimate`."""
    msg = TrafficState()
    msg.header.stamp = to_time_msg(est.t_s)
    msg.header.frame_id = "corridor"
    msg.cell_length_m = float(grid.cell_length_m)
    msg.origin_m = float(grid.origin_m)
    msg.n_lanes, msg.n_cells = est.rho_veh_per_m.shape
    msg.density_veh_per_m = est.rho_veh_per_m.ravel().tolist()
    msg.speed_mps = est.v_mps.ravel().tolist()
    msg.density_var = est.rho_var.ravel().tolist()
    msg.speed_var = est.v_var.ravel().tolist()
    msg.n_measurements = int(est.n_measurements)
    msg.n_reports_rejected = int(sum(est.rejected.values()))
    return msg
