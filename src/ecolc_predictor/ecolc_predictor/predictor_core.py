"""Traffic prediction for the controller (no rclpy): cell states, lane changes, and
the trajectory of the vehicle the CAV will follow.

One call of :meth:`TrafficPredictorCore.predict` (every 1 s, docs/method.md):

1. cell states over the horizon (10 s, 1 s steps) with the modified PW model and
   the lane-change model (:class:`ecolc_model.lane_change.LaneChangePredictor`,
   eqs. eqmodifyrho, eqmodifyv, eqbenefit, eqsafespeed, rhoLCestimation); with the
   lane-change model off, the standard PW model (rho_LC = 0), the paper's baseline;
2. the predicted lane changes, each flagged when it lands in the CAV's lane between
   the CAV and its leader ("in front of ego");
3. the preceding-vehicle trajectories: ``preceding``, the leader measured by the
   CAV's sensor, moved with the predicted cell speeds of its lane over the whole
   horizon; and ``cut_in``, the first predicted entrant between the CAV and that
   leader, from its predicted entry time on (SOURCE_NONE / NaN before), with
   ``cut_in_probability`` (the event's ``probability``; 1.0 while the lane-change
   model gives none). This is how the LC prediction reaches the controller, which
   either composes the two (the paper: the entrant replaces the leader from its time
   on) or keeps both. Position sigma grows with the estimate's speed variance:
   ``sigma(t_k)^2 = sigma0^2 + sum_i dt^2 var_v(x_i)``, ``var_v`` the UKF speed
   variance of the cell the vehicle is in (at the estimate's time; the rollout does
   not propagate covariance); a cut-in starts with the cell-position uncertainty
   ``dx / sqrt(12)`` on top.

The CAV itself never changes lanes in the model (``frozen_ids``), and its future
position, needed to tell "in front of ego", is taken at constant speed (with told
cut-ins in ``cut_ins`` mode: along its last plan, below).

Lanes that end (``road``, :class:`ecolc_model.road_layout.RoadLayout`; map data, the
node's ``road.lane_ends``): every rollout (with or without the lane-change model, told
lane changes too) treats the cells past a lane's end as closed (empty, receiving nothing
in eq. eqmodifyrho), and the lane-change model predicts the mandatory changes out of an
ending lane and no change into a lane near its end (:mod:`ecolc_model.lane_change_mandatory`).
Without lane ends (the default) every prediction is the paper's, bit for bit.

Told lane changes (evaluation only, the oracle; ``PredictorSettings.oracle_mode``):

* ``full`` -- every told lane change acts on the modified PW model through eq.
  (rhoLCestimation), as a predicted one would, and a told entrant starts with the
  cell-position uncertainty: the oracle of the paper's method;
* ``cut_ins`` -- only the told cut-ins in front of the CAV are used: the cells roll out
  with the standard PW model (rho_LC = 0, eco-nolc's prediction), the other told lane
  changes are dropped, and the entrant starts with the measured position's sigma
  (``leader_sigma0_m``; its position is known). A run with no told cut-in is then
  predicted exactly as eco-nolc predicts it, so the oracle's difference to eco-nolc is
  the foresight of cut-ins alone. "In front" is tested against the CAV's own last plan
  (``ego_plan``, :mod:`ecolc_predictor.ego_plan`; constant speed while none is known) and
  the leader at the lane change's own time; the entrant's trajectory carries a sample at
  its exact entry time (SUMO's 0.5 s steps, the MPC's resolution, ``entry_step_s``) and an
  empty one a step before it, besides the 1 s grid, so the controller sees it from the
  first MPC step at or after the entry, and the step before the entry has the old leader
  alone (``ecolc_controller.cut_in_entry`` composes on the MPC's steps).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional, Sequence

import numpy as np
from numba import njit

from ecolc_model import cell_model as cm
from ecolc_model.ego import EgoState
from ecolc_model.grid import value_at
from ecolc_model.lane_change import LaneChangeEvent, LaneChangePredictor
from ecolc_model.lane_change_equations import events_to_lane_change_density
from ecolc_model.params import CellModelParams, LaneChangeParams
from ecolc_model.preceding import SOURCE_MEASURED_LEADER, SOURCE_NONE, SOURCE_PREDICTED_CUT_IN, PrecedingTrajectory
from ecolc_model.reports import VehicleReport
from ecolc_model.road_layout import RoadLayout
from ecolc_predictor.ego_plan import EgoPlan, ego_position_at

#: How told lane changes are used (module docstring).
ORACLE_MODES = ("full", "cut_ins")


@dataclass(frozen=True)
class PredictorSettings:
    """Horizon and trajectory settings (paper: 10 s horizon at 1 s, LC 4-6 s ahead)."""
    horizon_s: float = 10.0
    dt_s: float = 1.0
    lane_change_model: bool = True
    vehicle_length_m: float = 5.0
    leader_sigma0_m: float = 0.5          # ego sensor's gap accuracy
    integration_substep_s: float = 0.25   # to move the preceding vehicle along cell speeds
    oracle_mode: str = "full"             # told lane changes: "full" or "cut_ins" (module docstring)
    entry_step_s: float = 0.5             # time resolution of told lane changes (SUMO's step, the MPC's)

    def __post_init__(self) -> None:
        if self.oracle_mode not in ORACLE_MODES:
            raise ValueError(f"PredictorSettings.oracle_mode must be one of {', '.join(ORACLE_MODES)}, "
                             f"got {self.oracle_mode!r}")


@dataclass
class Prediction:
    t0_s: float
    times_s: np.ndarray             # (K,)
    rho: np.ndarray                 # (K, lanes, cells)
    v: np.ndarray
    events: list = field(default_factory=list)          # LaneChangeEvent
    in_front_of_ego: list = field(default_factory=list)  # bool per event
    preceding: Optional[PrecedingTrajectory] = None     # the measured leader
    cut_in: Optional[PrecedingTrajectory] = None        # the first predicted entrant
    cut_in_probability: float = 0.0                     # its event's probability


@njit(cache=True)
def move_along_speed_field(fields, var_field, lane, x_m, t_from, t_to, t0_s, dt_s, substep_s,
                           origin_m, cell_length_m):
    """Integrate ``dx/dt = V(x)`` from ``t_from`` to ``t_to`` in sub-steps of at most
    ``substep_s`` (explicit Euler), ``V`` the cell speed interpolated at ``x`` in
    ``fields[k]`` (``(K, lanes, cells)``, in force during step k of ``dt_s`` from ``t0_s``).

    Returns (position [m], speed at ``t_to`` [m/s], sum of h sqrt(var_v(x)) [m])."""
    t, x, spread_m = t_from, x_m, 0.0
    n = fields.shape[0]
    while t < t_to - 1e-9:
        h = min(substep_s, t_to - t)
        k = min(int((t - t0_s) / dt_s + 1e-9), n - 1)
        x += value_at(fields[k], lane, x, origin_m, cell_length_m, 0.5) * h
        spread_m += h * math.sqrt(max(value_at(var_field, lane, x, origin_m, cell_length_m, 0.5), 0.0))
        t += h
    k = min(int((t_to - t0_s) / dt_s + 1e-9), n - 1)
    return x, value_at(fields[k], lane, x, origin_m, cell_length_m, 0.5), spread_m


class TrafficPredictorCore:
    """Stateful predictor (the LC model keeps each vehicle's benefit memory between calls)."""

    def __init__(self, cell_params: CellModelParams = CellModelParams(),
                 lc_params: LaneChangeParams = LaneChangeParams(),
                 settings: PredictorSettings = PredictorSettings(), origin_m: float = 0.0,
                 road: RoadLayout = RoadLayout()):
        self.cell_params = cell_params
        self.lc_params = lc_params
        self.settings = settings
        self.origin_m = origin_m
        self.road = road
        self._lc = LaneChangePredictor(cell_params, lc_params, origin_m, road)

    def _lane_end(self, rho: np.ndarray) -> Optional[cm.LaneEndCells]:
        """The closed cells of ``self.road`` on the estimate's grid (None: no lane ends)."""
        if self.road.empty:
            return None
        return cm.LaneEndCells.of(self.road, rho.shape[0], rho.shape[1], self.origin_m, self.cell_params)

    def reset(self) -> None:
        self._lc.reset()

    def predict(self, t0_s: float, rho: np.ndarray, v: np.ndarray, v_var: np.ndarray, *,
                reports: Sequence[VehicleReport] = (), ego: Optional[EgoState] = None,
                signal: Optional[cm.SignalTiming] = None,
                lane_change_override: Optional[Sequence[LaneChangeEvent]] = None,
                ego_plan: Optional[EgoPlan] = None) -> Prediction:
        """One prediction at ``t0_s``. ``lane_change_override`` (evaluation only, the
        oracle controller): these lane changes, e.g. the true ones of the next
        ``lc_params.horizon_s``, replace the LC model's prediction; with ``oracle_mode``
        ``full`` they act on the modified PW model through eq. (rhoLCestimation) like
        predicted ones, with ``cut_ins`` only the cut-ins in front of the CAV are kept,
        found against ``ego_plan`` (the CAV's last plan; module docstring)."""
        s = self.settings
        frozen = (ego.vehicle_id,) if ego is not None and ego.vehicle_id else ()
        told_only_cut_ins = lane_change_override is not None and s.oracle_mode == "cut_ins"
        lane_end = self._lane_end(rho)
        if told_only_cut_ins:
            out = cm.rollout(rho, v, self.cell_params, horizon_s=s.horizon_s, dt_s=s.dt_s,
                             t0_s=t0_s, signal=signal, lane_end=lane_end)
            times, rho_k, v_k = out.times_s, out.rho, out.v
            events = self._told_in_window(t0_s, lane_change_override)
        elif lane_change_override is not None:
            times, rho_k, v_k, events = self._given_lane_changes(t0_s, rho, v, signal, lane_change_override,
                                                                 lane_end)
        elif s.lane_change_model:
            out = self._lc.predict(rho, v, t0_s, reports=reports, signal=signal, frozen_ids=frozen,
                                   horizon_s=s.horizon_s, dt_s=s.dt_s)
            times, rho_k, v_k, events = out.times_s, out.rho, out.v, list(out.events)
        else:
            out = cm.rollout(rho, v, self.cell_params, horizon_s=s.horizon_s, dt_s=s.dt_s,
                             t0_s=t0_s, signal=signal, lane_end=lane_end)
            times, rho_k, v_k, events = out.times_s, out.rho, out.v, []
        pred = Prediction(t0_s, times, rho_k, v_k, events)
        if ego is not None:
            v0 = np.clip(v, 0.0, self.cell_params.v0_mps)
            pred.preceding, pred.cut_in, pred.cut_in_probability, pred.in_front_of_ego = \
                self._preceding(t0_s, v0, v_k, v_var, ego, events, located=told_only_cut_ins,
                                ego_plan=ego_plan)
        else:
            pred.in_front_of_ego = [False] * len(events)
        if told_only_cut_ins:
            kept = [(ev, f) for ev, f in zip(pred.events, pred.in_front_of_ego) if f]
            pred.events, pred.in_front_of_ego = [ev for ev, _ in kept], [True] * len(kept)
        return pred

    def _told_in_window(self, t0_s, given) -> list:
        """The told lane changes within the LC horizon, in time order."""
        t_hi = t0_s + self.lc_params.horizon_s + 1e-9
        return sorted((ev for ev in given if t0_s - 1e-9 <= ev.time_s <= t_hi), key=lambda e: e.time_s)

    def _given_lane_changes(self, t0_s, rho, v, signal, given, lane_end=None):
        s = self.settings
        n_lanes, n_cells = rho.shape
        k_steps = int(round(s.horizon_s / s.dt_s))
        events = self._told_in_window(t0_s, given)
        rho_lc, v_lc = events_to_lane_change_density(events, n_lanes, n_cells, k_steps, s.dt_s, t0_s=t0_s,
                                                     origin_m=self.origin_m, cell_params=self.cell_params,
                                                     lc_params=self.lc_params)
        out = cm.rollout(rho, v, self.cell_params, horizon_s=s.horizon_s, dt_s=s.dt_s, t0_s=t0_s,
                         rho_lc_steps=rho_lc, v_lc_steps=v_lc, signal=signal, lane_end=lane_end)
        return out.times_s, out.rho, out.v, list(events)

    # -- preceding vehicle ------------------------------------------------------------
    def _move(self, lane: int, x_m: float, fields: np.ndarray, t_from: float, t_to: float, t0_s: float,
              var_field: np.ndarray) -> tuple[float, float, float]:
        """Move a vehicle from ``t_from`` to ``t_to`` with the speed field of each step
        (``fields[k]`` in force during step k): :func:`move_along_speed_field`.

        Returns (position [m], speed at ``t_to`` [m/s], sum of h * sigma_v [m])."""
        s = self.settings
        return move_along_speed_field(fields, var_field, int(lane), float(x_m), float(t_from), float(t_to),
                                      float(t0_s), float(s.dt_s), float(s.integration_substep_s),
                                      float(self.origin_m), float(self.cell_params.cell_length_m))

    def _preceding(self, t0_s, v_now, v_k, v_var, ego: EgoState, events, located: bool = False,
                   ego_plan: Optional[EgoPlan] = None):
        """(measured leader, first cut-in, its probability, in-front flag per event).
        ``located``: the entrant's position and time are known (a told one in ``cut_ins``
        mode), so it starts with the measured position's sigma, not the cell-position
        uncertainty, "in front" is tested against ``ego_plan`` and the leader at the lane
        change's time, and the entrant gets a sample at its exact entry time."""
        s = self.settings
        n = len(v_k)
        times = t0_s + s.dt_s * np.arange(n + 1)
        # speed field in force during step k (k = 0: the estimate itself)
        fields = np.ascontiguousarray(np.concatenate((v_now[None], v_k[:n - 1])), dtype=float)
        v_var = np.ascontiguousarray(v_var, dtype=float)
        pos = np.full(n + 1, np.nan)
        spd = np.full(n + 1, np.nan)
        sig = np.full(n + 1, np.nan)
        src = np.full(n + 1, SOURCE_NONE, dtype=np.uint8)
        leader_ok = (ego.has_leader and math.isfinite(ego.gap_m) and math.isfinite(ego.leader_speed_mps))
        if leader_ok:
            x = ego.position_m + ego.gap_m          # leader's rear bumper
            pos[0], spd[0], sig[0], src[0] = x, ego.leader_speed_mps, s.leader_sigma0_m, SOURCE_MEASURED_LEADER
            sigma0_sq, spread = s.leader_sigma0_m ** 2, 0.0
            for k in range(1, n + 1):
                x, speed, d_spread = self._move(ego.lane, x, fields, times[k - 1], times[k], t0_s, v_var)
                spread += d_spread
                pos[k], spd[k], src[k] = x, speed, SOURCE_MEASURED_LEADER
                sig[k] = math.sqrt(sigma0_sq + spread ** 2)
        in_front = []
        cut_in: Optional[tuple[int, LaneChangeEvent]] = None
        for ev in events:
            flag = False
            if ev.to_lane == ego.lane and ev.vehicle_id != ego.vehicle_id and located:
                t_ego = ego.time_s if math.isfinite(ego.time_s) else t0_s
                ego_x = ego_position_at(ego.position_m, ego.speed_mps, t_ego, ev.time_s, ego_plan)
                leader_x = float(np.interp(ev.time_s, times, pos)) if leader_ok else math.inf
                rear = ev.position_m - s.vehicle_length_m
                flag = ego_x < rear and ev.position_m < leader_x + s.vehicle_length_m
            elif ev.to_lane == ego.lane and ev.vehicle_id != ego.vehicle_id:
                ego_x = ego.position_m + ego.speed_mps * (ev.time_s - t0_s)
                k_ev = int(round((ev.time_s - t0_s) / s.dt_s))
                leader_x = pos[min(k_ev, n)] if leader_ok else math.inf
                rear = ev.position_m - s.vehicle_length_m
                flag = ego_x < rear and ev.position_m < leader_x + s.vehicle_length_m
            in_front.append(flag)
            if flag and (cut_in is None or ev.time_s < cut_in[1].time_s):
                cut_in = (int(round((ev.time_s - t0_s) / s.dt_s)), ev)
        leader = PrecedingTrajectory.from_sources(times, pos, spd, sig, src) if leader_ok else None
        if cut_in is None:
            return leader, None, 0.0, in_front
        k_ev, ev = cut_in
        probability = float(np.clip(getattr(ev, "probability", 1.0), 0.0, 1.0))
        if located:
            return leader, self._located_entrant(t0_s, times, fields, v_var, ev), probability, in_front
        k_ev = min(max(k_ev, 0), n)
        cpos, cspd, csig = np.full(n + 1, np.nan), np.full(n + 1, np.nan), np.full(n + 1, np.nan)
        csrc = np.full(n + 1, SOURCE_NONE, dtype=np.uint8)
        x = ev.position_m - s.vehicle_length_m
        sigma0_sq = s.leader_sigma0_m ** 2 + self.cell_params.cell_length_m ** 2 / 12.0
        spread = 0.0
        cpos[k_ev], cspd[k_ev], csig[k_ev], csrc[k_ev] = x, ev.speed_mps, math.sqrt(sigma0_sq), SOURCE_PREDICTED_CUT_IN
        for k in range(k_ev + 1, n + 1):
            x, speed, d_spread = self._move(ev.to_lane, x, fields, times[k - 1], times[k], t0_s, v_var)
            spread += d_spread
            cpos[k], cspd[k], csrc[k] = x, speed, SOURCE_PREDICTED_CUT_IN
            csig[k] = math.sqrt(sigma0_sq + spread ** 2)
        return leader, PrecedingTrajectory.from_sources(times, cpos, cspd, csig, csrc), probability, in_front

    def _located_entrant(self, t0_s, times, fields, v_var, ev: LaneChangeEvent) -> PrecedingTrajectory:
        """A told entrant: absent before its lane change, at its told position and speed at
        its exact time (a sample of its own between the grid's), then moved along the cell
        speeds; sigma from the measured position's (module docstring)."""
        s = self.settings
        t_entry = min(max(float(ev.time_s), float(times[0])), float(times[-1]))
        before = t_entry - s.entry_step_s            # the last step without the entrant
        empty = [before] if before > times[0] + 1e-9 and not np.any(np.abs(times - before) < 1e-9) else []
        ts = np.sort(np.concatenate((times[times < t_entry - 1e-9], empty, [t_entry], times[times > t_entry + 1e-9])))
        src = np.where(ts < t_entry - 1e-9, SOURCE_NONE, SOURCE_PREDICTED_CUT_IN).astype(np.uint8)
        pos, spd, sig = np.full(ts.size, np.nan), np.full(ts.size, np.nan), np.full(ts.size, np.nan)
        i = int(np.argmax(src == SOURCE_PREDICTED_CUT_IN))
        x, spread = ev.position_m - s.vehicle_length_m, 0.0
        pos[i], spd[i], sig[i] = x, ev.speed_mps, s.leader_sigma0_m
        for j in range(i + 1, ts.size):
            x, speed, d_spread = self._move(ev.to_lane, x, fields, ts[j - 1], ts[j], t0_s, v_var)
            spread += d_spread
            pos[j], spd[j] = x, speed
            sig[j] = math.sqrt(s.leader_sigma0_m ** 2 + spread ** 2)
        return PrecedingTrajectory.from_sources(ts, pos, spd, sig, src)
