"""One predictor cycle from plain inputs (no rclpy): the glue the predictor node and the
evaluation (``ecolc_eval.studies.accuracy_run``, ``ecolc_eval.studies.calibrate_lc``) share, so that the
evaluation runs exactly the vehicle's code path.

:meth:`PredictorCycle.run` does, in this order:

1. schedule: a cycle runs on the estimate stamped ``n x period_s`` (the first estimate
   too; a time before the last cycle restarts the schedule); others are skipped
   (``status == "skipped"``);
2. validation: a negative stamp, a grid with fewer than 2 lanes or cells, arrays of the
   wrong size, non-finite values, a negative speed variance or a cell length other than
   the model's reject the estimate (``status`` names the reason, counted by the node);
3. the core (and its V2V report filter) is rebuilt when the grid origin changes or the
   clock went backwards (a new run);
4. clipping of density and speed to their physical bounds;
5. freshness: the V2V array is used if stamped no later than the estimate; the CAV's own
   state if it is at most ``period_s`` older than the estimate (then it is also a report);
6. the report filter (:class:`ecolc_model.report_filter.ReportFilter`), its drop counts
   returned in ``rejected``;
7. :meth:`TrafficPredictorCore.predict` with the signal from the SPaT (or a given one).

Before a due cycle, :func:`inputs_in_flight` says which of its inputs the node should wait
for: across processes DDS does not order the bridge's ``/ego/state`` and ``/v2v`` of a step
against the estimator's estimate of it, so a cycle run on arrival could take the previous
step's and give a result that depends on the machine's load.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Dict, Optional, Sequence

import numpy as np

from ecolc_common.schedule import TIME_EPS_S, is_due, on_grid
from ecolc_model import cell_model as cm
from ecolc_model.grid import CellGrid
from ecolc_model.lane_change import LaneChangeEvent
from ecolc_model.params import CellModelParams, LaneChangeParams
from ecolc_model.report_filter import ReportFilter, ReportLimits
from ecolc_model.reports import V2VReport
from ecolc_model.road_layout import RoadLayout
from ecolc_model.ego import EgoState
from ecolc_predictor.ego_plan import EgoPlan
from ecolc_predictor.predictor_core import Prediction, PredictorSettings, TrafficPredictorCore

STATUS_OK = "ok"
STATUS_SKIPPED = "skipped"
STATUS_NEGATIVE_STAMP = "estimates_rejected_negative_stamp"
STATUS_MALFORMED = "estimates_rejected_malformed"


def inputs_in_flight(t_s: float, ego_stamp_s: Optional[float], v2v_stamp_s: Optional[float],
                     window_s: float) -> tuple[str, ...]:
    """The inputs of the estimate of ``t_s`` still on their way: ``"ego"`` / ``"v2v"`` when
    that stream is flowing (its latest message stamped within ``window_s`` before ``t_s``)
    but its message of ``t_s`` has not come yet. A stream that never started or fell
    silent is not waited for (the cycle's freshness rules answer)."""
    return tuple(name for name, s in (("ego", ego_stamp_s), ("v2v", v2v_stamp_s))
                 if s is not None and t_s - window_s - TIME_EPS_S <= s < t_s - TIME_EPS_S)


@dataclass(frozen=True)
class EstimateInput:
    """The content of one ``/traffic/estimate``: its cells and flat row-major arrays over
    them (lanes x cells)."""
    t_s: float
    grid: CellGrid
    density_veh_per_m: Sequence[float]
    speed_mps: Sequence[float]
    speed_var: Sequence[float]


@dataclass
class CycleOutput:
    status: str
    prediction: Optional[Prediction] = None
    ego_used: bool = False
    rejected: Dict[str, int] = field(default_factory=dict)


class PredictorCycle:
    """The predictor node's decision logic between its messages and its core."""

    def __init__(self, cell_params: CellModelParams = CellModelParams(),
                 lc_params: LaneChangeParams = LaneChangeParams(),
                 settings: PredictorSettings = PredictorSettings(), period_s: float = 1.0,
                 road: RoadLayout = RoadLayout()) -> None:
        self.cell = cell_params
        self.lc = lc_params
        self.settings = settings
        self.road = road
        self.period_s = float(period_s)
        self.core: Optional[TrafficPredictorCore] = None
        self._origin: Optional[float] = None
        self._filter: Optional[ReportFilter] = None
        self.last_t_s: Optional[float] = None
        self.n_cycles = 0

    def grid_ok(self, est: EstimateInput) -> bool:
        g = est.grid
        n = g.n_lanes * g.n_cells
        sizes = {len(est.density_veh_per_m), len(est.speed_mps), len(est.speed_var)}
        return (g.n_lanes >= 2 and g.n_cells >= 2 and sizes == {n}
                and all(map(math.isfinite, est.density_veh_per_m)) and all(map(math.isfinite, est.speed_mps))
                and all(math.isfinite(x) and x >= 0.0 for x in est.speed_var) and math.isfinite(g.origin_m)
                and abs(g.cell_length_m - self.cell.cell_length_m) < 1e-9)

    def due(self, t_s: float) -> bool:
        return (on_grid(t_s, self.period_s) or self.last_t_s is None) and is_due(t_s, self.last_t_s, self.period_s)

    def run(self, est: EstimateInput, v2v: Sequence[V2VReport] = (), v2v_stamp_s: Optional[float] = None,
            ego: Optional[EgoState] = None, spat=None, signal: Optional[cm.SignalTiming] = None,
            lane_change_override: Optional[Sequence[LaneChangeEvent]] = None,
            ego_plan: Optional[EgoPlan] = None) -> CycleOutput:
        """One cycle (module docstring). ``signal`` is used when ``spat`` is None;
        ``lane_change_override`` (evaluation only: the oracle) replaces the predicted lane
        changes, whose cut-ins are found against ``ego_plan`` (the CAV's last plan)."""
        t_s = float(est.t_s)
        if t_s < 0.0:   # int32 seconds can be negative; no time of ours is
            return CycleOutput(STATUS_NEGATIVE_STAMP)
        if not self.due(t_s):
            return CycleOutput(STATUS_SKIPPED)
        if not self.grid_ok(est):
            return CycleOutput(STATUS_MALFORMED)
        grid = est.grid
        if self.core is None or self._origin != grid.origin_m or (self.last_t_s is not None and t_s < self.last_t_s):
            self._origin = grid.origin_m
            self.core = TrafficPredictorCore(self.cell, self.lc, self.settings, origin_m=grid.origin_m,
                                             road=self.road)
            self._filter = ReportFilter(ReportLimits(corridor_length_m=grid.end_m, n_lanes=grid.n_lanes))
        shape = (grid.n_lanes, grid.n_cells)
        # physical bounds (a corrupt density of 1e3 veh/m would make the lane-change model
        # place millions of vehicles)
        rho, v = cm.clip_state(np.asarray(est.density_veh_per_m, float).reshape(shape),
                               np.asarray(est.speed_mps, float).reshape(shape), self.cell)
        v_var = np.asarray(est.speed_var, float).reshape(shape)
        received = list(v2v) if v2v_stamp_s is not None and v2v_stamp_s <= t_s else []
        ego_info = None
        if ego is not None and 0.0 <= t_s - ego.time_s <= self.period_s:
            ego_info = ego
            received.append(ego.report())
        reports, rejected = self._filter.filter(received, now_s=t_s)
        if spat is not None:
            signal = cm.SignalTiming.at_stop_line(spat.stop_line_m, spat.red_intervals(), grid.origin_m,
                                                  grid.cell_length_m)
        pred = self.core.predict(t_s, rho, v, v_var, reports=reports, ego=ego_info, signal=signal,
                                 lane_change_override=lane_change_override, ego_plan=ego_plan)
        self.last_t_s = t_s
        self.n_cycles += 1
        return CycleOutput(STATUS_OK, pred, ego_info is not None, dict(rejected))
