"""One accuracy run (:mod:`ecolc_eval.studies.accuracy`): SUMO + the vehicle's estimation and prediction
cores, no rclpy.

Per simulation step (0.5 s, the estimator period) the run feeds the V2V reports and
the CAV's own report to :class:`ecolc_estimator.estimator_core.EstimatorCore` (the
class the estimator node wraps) and records the estimate and the ground truth on
the cell grid. Every prediction period (1 s) from ``t_first_prediction_s`` on it

* runs one :class:`ecolc_predictor.predictor_core.TrafficPredictorCore` (the predictor
  node's core, LC model on) per LC threshold on the estimate and collects the
  predicted lane changes, and
* keeps the estimate, so that after the run - when the lane changes of the next
  10 s are known - the standard PW rollout (what the predictor core runs with the
  LC model off) and the modified PW rollout with the true lane changes as rho_LC
  (:func:`ecolc_model.lane_change_equations.events_to_lane_change_density`, eq.
  rhoLCestimation) can be compared with the truth (paper, "Traffic prediction
  accuracy evaluation": "the LC density ... is given for cells").

The signal: the estimator and predictor get the fixed-time plan's red intervals from
the start (the plan SPaT announces; the CAV, whose SPaT the bridge forwards, departs
late in these runs). Every SPaT the session produces is checked against it.
"""
from __future__ import annotations

import dataclasses

import tempfile
import time
from dataclasses import dataclass, field, replace
from typing import Dict, List, Optional, Tuple

import numpy as np

from ecolc_estimator.estimator_core import EstimatorCore
from ecolc_estimator.ukf_core import UKFParams
from ecolc_eval.studies.accuracy_metrics import (LaneChangeDetector, MatchResult, MatchTolerance,
                                         PredictedLaneChange, SquaredError, lane_change_cells,
                                         match_lane_changes, signal_red_intervals, truth_on_cells)
from ecolc_model import cell_model as cm
from ecolc_model.grid import CellGrid
from ecolc_model.lane_change import LaneChangeEvent
from ecolc_model.lane_change_equations import events_to_lane_change_density
from ecolc_model.report_filter import ReportLimits
from ecolc_model.lane_change_truth import TrueLaneChange
from ecolc_model.params import CellModelParams, LaneChangeParams
from ecolc_model.ego import EgoState
from ecolc_predictor.predictor_cycle import EstimateInput, PredictorCycle
from ecolc_predictor.predictor_core import PredictorSettings


#: The signal plan is laid out this far beyond the end of the run [s].
PLAN_MARGIN_S = 200.0


@dataclass(frozen=True)
class RunSpec:
    """What one run simulates and measures."""

    seed: int
    mpr: float = 0.7
    volume_vphpl: float = 1300.0
    end_s: float = 200.0
    demand_window_s: float = 190.0
    thresholds: Tuple[float, ...] = (2.5,)
    predict: bool = True                  # parts (a) and (b); False: estimation only
    t_first_prediction_s: float = 20.0
    t_first_estimate_s: float = 20.0      # estimation RMSE from this time on
    horizon_s: float = 10.0
    prediction_dt_s: float = 1.0
    prior_veh_per_m: float = 0.02         # constant prior the estimate is compared with
    scenario: Optional[str] = None        # YAML path; None = shipped default
    extra_overrides: Tuple[Tuple[str, object], ...] = ()

    def overrides(self) -> Dict[str, object]:
        ov = {"seed": int(self.seed), "demand.mpr": float(self.mpr),
              "demand.volumes_vphpl": [float(self.volume_vphpl)] * 2,
              "demand.window_s": float(self.demand_window_s), "simulation.end_s": float(self.end_s)}
        ov.update(dict(self.extra_overrides))
        return ov


@dataclass
class PredictionErrors:
    """Squared errors of one rollout variant over the selected cells."""

    density_all: SquaredError = field(default_factory=SquaredError)
    density_lc: SquaredError = field(default_factory=SquaredError)
    density_lc_next: SquaredError = field(default_factory=SquaredError)
    speed_all: SquaredError = field(default_factory=SquaredError)
    speed_lc: SquaredError = field(default_factory=SquaredError)
    speed_lc_next: SquaredError = field(default_factory=SquaredError)
    density_by_step: List[SquaredError] = field(default_factory=list)
    speed_by_step: List[SquaredError] = field(default_factory=list)


@dataclass
class RunResult:
    """Everything one run measured (plain data; merged over seeds by the caller)."""

    spec: RunSpec
    estimation_density: SquaredError = field(default_factory=SquaredError)
    estimation_speed: SquaredError = field(default_factory=SquaredError)
    prior_density: SquaredError = field(default_factory=SquaredError)
    prediction: Dict[str, PredictionErrors] = field(default_factory=dict)
    lc_match: Dict[float, MatchResult] = field(default_factory=dict)
    n_true_lane_changes: int = 0
    n_predictions: int = 0
    n_lc_cell_samples: int = 0
    n_vehicles_mean: float = 0.0
    spat_mismatches: int = 0
    spat_checked: int = 0
    wall_s: Dict[str, float] = field(default_factory=dict)
    sim_steps: int = 0


def estimate_input(t_s: float, est, grid: CellGrid) -> EstimateInput:
    """The estimator core's output on ``grid`` as the predictor receives it (``/traffic/estimate``)."""
    return EstimateInput(t_s, grid, est.rho_veh_per_m.ravel().tolist(), est.v_mps.ravel().tolist(),
                         est.v_var.ravel().tolist())


def ego_input(ego: Optional[EgoState], t_s: float, vehicle_id: str) -> Optional[EgoState]:
    """The CAV's ``/ego/state`` as the predictor receives it (None before it drives)."""
    if ego is None:
        return None
    return dataclasses.replace(ego, vehicle_id=vehicle_id, time_s=t_s)


@dataclass
class _Snapshot:
    t_s: float
    rho: np.ndarray
    v: np.ndarray


class AccuracyRun:
    """Runs :class:`RunSpec` once; ``run()`` returns a :class:`RunResult`."""

    VARIANTS = ("standard_pw", "modified_pw_true_lc", "modified_pw_true_lc_one_vehicle")

    def __init__(self, spec: RunSpec, cell_params: CellModelParams = CellModelParams(),
                 ukf_params: UKFParams = UKFParams(), lc_params: LaneChangeParams = LaneChangeParams(),
                 tolerance: Optional[MatchTolerance] = None, run_dir: Optional[str] = None,
                 record: Optional[list] = None) -> None:
        """``record``: a list that receives, per prediction cycle, the predictor's inputs
        ``(EstimateInput, V2V reports, EgoState)`` (for open-loop re-runs, calibrate_lc)."""
        self.spec = spec
        self.record = record
        self.cell = cell_params
        self.ukf_params = ukf_params
        self.lc = lc_params
        self.tol = tolerance or MatchTolerance(cell_length_m=cell_params.cell_length_m)
        self.run_dir = run_dir

    # ------------------------------------------------------------------ run
    def run(self) -> RunResult:
        from sumo_bridge.scenario import load_scenario
        from sumo_bridge.sim import SumoSession

        spec = self.spec
        scenario = load_scenario(spec.scenario, overrides=spec.overrides())
        corridor_m = scenario.geometry.approach_m + scenario.geometry.before_signal_m + scenario.geometry.after_signal_m
        grid = CellGrid.covering(scenario.geometry.lanes, corridor_m, self.cell.cell_length_m)
        # reports up to the corridor's end, as the estimator node limits them
        limits = ReportLimits(corridor_length_m=corridor_m, n_lanes=grid.n_lanes)
        core = EstimatorCore(grid, self.cell, self.ukf_params, limits, period_s=scenario.simulation.step_s)
        n_lanes, n_cells, dx = grid.n_lanes, core.n_cells, self.cell.cell_length_m
        sig = scenario.signal
        plan_end_s = spec.end_s + PLAN_MARGIN_S       # beyond every horizon and SPaT's 90 s
        red = signal_red_intervals(sig.green_s, sig.yellow_s, sig.red_s, sig.offset_s, plan_end_s)
        stop_line_m = scenario.geometry.approach_m + scenario.geometry.before_signal_m
        signal = cm.SignalTiming.at_stop_line(stop_line_m, red, grid.origin_m, self.cell.cell_length_m)
        cav_id = scenario.controlled_cav.vehicle_id
        settings = PredictorSettings(horizon_s=spec.horizon_s, dt_s=spec.prediction_dt_s)
        # the predictor node's own cycle (schedule, validation, clipping, freshness, report
        # filter, core): the evaluation runs the vehicle's code path
        # the threshold sweep is the paper's LC model (its memory threshold)
        predictors = {th: PredictorCycle(self.cell, replace(self.lc, threshold=th, variant="paper"), settings,
                                         period_s=spec.prediction_dt_s)
                      for th in (spec.thresholds if spec.predict else ())}
        detector = LaneChangeDetector(scenario.simulation.step_s)

        res = RunResult(spec)
        truth_count: Dict[float, np.ndarray] = {}
        truth_speed: Dict[float, np.ndarray] = {}
        snapshots: List[_Snapshot] = []
        true_lcs: List[TrueLaneChange] = []
        predicted: Dict[float, List[PredictedLaneChange]] = {th: [] for th in predictors}
        wall = {"sumo": 0.0, "estimator": 0.0, "lc_predictors": 0.0, "rollouts": 0.0}
        n_veh = []
        tmp = tempfile.TemporaryDirectory(prefix="ecolc_acc_") if self.run_dir is None else None
        run_dir = self.run_dir or tmp.name
        try:
            with SumoSession(scenario, run_dir, "krauss") as session:
                while session.time_s < spec.end_s - 1e-9:
                    w0 = time.perf_counter()
                    step = session.step()
                    t = round(step.time_s, 6)
                    w1 = time.perf_counter()
                    wall["sumo"] += w1 - w0
                    res.sim_steps += 1
                    truth = step.truth
                    count, speed = truth_on_cells([v.lane for v in truth], [v.position_m for v in truth],
                                                  [v.speed_mps for v in truth], n_lanes, n_cells, dx)
                    truth_count[t], truth_speed[t] = count, speed
                    n_veh.append(count.sum())
                    true_lcs.extend(detector.observe(t, truth))
                    if step.spat is not None:
                        res.spat_checked += 1
                        res.spat_mismatches += int(self._spat_disagrees(step.spat, signal, plan_end_s))
                    v2v = list(step.v2v)     # V2VReport, as the nodes receive them
                    received = list(v2v)
                    if step.ego is not None:   # the CAV's own report, as the estimator node adds it
                        received.append(ego_input(step.ego, t, cav_id).report())
                    w2 = time.perf_counter()
                    est = core.cycle(t, received, signal)
                    w3 = time.perf_counter()
                    wall["estimator"] += w3 - w2
                    if t >= spec.t_first_estimate_s - 1e-9:
                        res.estimation_density.add(est.rho_veh_per_m * dx, count)
                        res.estimation_speed.add(est.v_mps, speed)
                        res.prior_density.add(np.full_like(count, spec.prior_veh_per_m * dx), count)
                    due = (spec.predict and t >= spec.t_first_prediction_s - 1e-9
                           and t <= spec.end_s - spec.horizon_s + 1e-9
                           and abs(t / spec.prediction_dt_s - round(t / spec.prediction_dt_s)) < 1e-6)
                    if due:
                        snapshots.append(_Snapshot(t, est.rho_veh_per_m.copy(), est.v_mps.copy()))
                        est_in = estimate_input(t, est, grid)
                        ego = ego_input(step.ego, t, cav_id)
                        if self.record is not None:
                            self.record.append((est_in, v2v, ego))
                        for th, pc in predictors.items():
                            out = pc.run(est_in, v2v, t, ego, signal=signal)
                            if out.prediction is None:
                                continue
                            predicted[th].extend(PredictedLaneChange(t, float(ev.time_s), float(ev.position_m),
                                                                     int(ev.from_lane), int(ev.to_lane))
                                                 for ev in out.prediction.events)
                        wall["lc_predictors"] += time.perf_counter() - w3
        finally:
            if tmp is not None:
                tmp.cleanup()
        res.n_vehicles_mean = float(np.mean(n_veh)) if n_veh else 0.0
        if spec.predict and snapshots:
            w4 = time.perf_counter()
            self._score_rollouts(res, snapshots, true_lcs, truth_count, truth_speed, signal, n_lanes, n_cells)
            wall["rollouts"] += time.perf_counter() - w4
            self._score_lane_changes(res, snapshots, true_lcs, predicted)
        res.wall_s = wall
        return res

    # ------------------------------------------------------------------ checks
    @staticmethod
    def _spat_disagrees(spat, signal: cm.SignalTiming, plan_end_s: float) -> bool:
        """True if a SPaT interval within the plan contradicts it (checked at its middle)."""
        for iv in spat.phases:
            mid = 0.5 * (iv.start_s + iv.end_s)
            if iv.end_s <= plan_end_s and (iv.state != "green") != signal.is_red(mid):
                return True
        return False

    # ------------------------------------------------------------------ (a) rollouts
    def _score_rollouts(self, res: RunResult, snapshots, true_lcs, truth_count, truth_speed,
                        signal, n_lanes: int, n_cells: int) -> None:
        spec, dx = self.spec, self.cell.cell_length_m
        K = int(round(spec.horizon_s / spec.prediction_dt_s))
        errs = {name: PredictionErrors(density_by_step=[SquaredError() for _ in range(K)],
                                       speed_by_step=[SquaredError() for _ in range(K)])
                for name in self.VARIANTS}
        lc_one = replace(self.lc, transfer="one_vehicle")
        for snap in snapshots:
            t0 = snap.t_s
            times = [round(t0 + (k + 1) * spec.prediction_dt_s, 6) for k in range(K)]
            if any(t not in truth_count for t in times):
                continue
            tc = np.stack([truth_count[t] for t in times])
            ts = np.stack([truth_speed[t] for t in times])
            window = [LaneChangeEvent(ev.time_s, ev.position_m, ev.from_lane, ev.to_lane, ev.speed_mps,
                                      ev.vehicle_id)
                      for ev in true_lcs if t0 <= ev.time_s < t0 + spec.horizon_s]
            lc_mask = lane_change_cells(window, t0, K, spec.prediction_dt_s, n_lanes, n_cells, dx)
            lc_next = lane_change_cells(window, t0, K, spec.prediction_dt_s, n_lanes, n_cells, dx,
                                        next_step_only=True)
            res.n_predictions += 1
            res.n_lc_cell_samples += int(lc_mask.sum())
            rollouts = {"standard_pw": cm.rollout(snap.rho, snap.v, self.cell, horizon_s=spec.horizon_s,
                                                  dt_s=spec.prediction_dt_s, t0_s=t0, signal=signal)}
            for name, lcp in (("modified_pw_true_lc", self.lc), ("modified_pw_true_lc_one_vehicle", lc_one)):
                rho_lc, v_lc = events_to_lane_change_density(window, n_lanes, n_cells, K, spec.prediction_dt_s,
                                                             t0_s=t0, cell_params=self.cell, lc_params=lcp)
                rollouts[name] = cm.rollout(snap.rho, snap.v, self.cell, horizon_s=spec.horizon_s,
                                            dt_s=spec.prediction_dt_s, t0_s=t0, rho_lc_steps=rho_lc,
                                            v_lc_steps=v_lc, signal=signal)
            for name, ro in rollouts.items():
                e = errs[name]
                pr, pv = ro.rho * dx, ro.v
                e.density_all.add(pr, tc)
                e.speed_all.add(pv, ts)
                e.density_lc.add(pr, tc, lc_mask)
                e.speed_lc.add(pv, ts, lc_mask)
                e.density_lc_next.add(pr, tc, lc_next)
                e.speed_lc_next.add(pv, ts, lc_next)
                for k in range(K):
                    e.density_by_step[k].add(pr[k], tc[k])
                    e.speed_by_step[k].add(pv[k], ts[k])
        res.prediction = errs

    # ------------------------------------------------------------------ (b) LC prediction
    def _score_lane_changes(self, res: RunResult, snapshots, true_lcs, predicted) -> None:
        """True lane changes between the first call and the last call's LC horizon."""
        t_lo = snapshots[0].t_s
        t_hi = snapshots[-1].t_s + self.lc.horizon_s
        truth = [ev for ev in true_lcs if t_lo <= ev.time_s <= t_hi]
        res.n_true_lane_changes = len(truth)
        for th, events in predicted.items():
            res.lc_match[th] = match_lane_changes(events, truth, self.tol)
