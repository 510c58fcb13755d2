"""Lane-change (LC) model: speed-gain lane changes predicted from cell states, and the
modified-PW prediction that runs it step by step (no rclpy).

Paper, section "Lane change model" (an adaptation of Krajzewicz's model). The model is
four modules:

* :mod:`ecolc_model.lane_change_equations` - the paper's equations: safe speed
  (eqsafespeed), benefit (eqbenefit), benefit memory, the lane-change density
  (rhoLCestimation) and the one-change-per-cell rule;
* :mod:`ecolc_model.lane_change_lc2013` - LC2013's variant of memory and gap test;
* :mod:`ecolc_model.lane_change_vehicles` - the vehicles located from cell occupancy and
  V2V reports, carried as particles over the horizon;
* this module - the predicted lane change (:class:`LaneChangeEvent`), one LC step
  (:func:`lane_change_step`: benefits, memory, threshold, gap check, postponement) and
  the rollout (:func:`predict_with_lane_changes`, :class:`LaneChangePredictor`, which
  carries each vehicle's memory from one call to the next).

A lane change is predicted when the memory exceeds ``threshold`` *and* the target lane
has room (gap check); otherwise it is postponed to the next step and happens then if the
memory is still above the threshold. Works for any number of lanes >= 2; lane ``l`` has
neighbours ``l-1`` (right) and ``l+1`` (left).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Collection, Dict, List, NamedTuple, Optional, Sequence

import numpy as np

from . import cell_model as cm
from .grid import cell_index, interp_field
from .lane_change_equations import (events_to_lane_change_density, lane_change_benefit, one_per_cell,
                                    safe_speed_mps, update_benefit_memory)
from .lane_change_lc2013 import lc2013_decide
from .lane_change_vehicles import (DIRECTIONS, StepDecision, Vehicles, advance, follow_speeds, locate_vehicles,
                                   match_nearest, neighbours)
from .params import CellModelParams, LaneChangeParams
from .reports import VehicleReport


@dataclass(frozen=True)
class LaneChangeEvent:
    """A predicted lane change.

    time_s: time of the lane change [s] (same clock as ``t0_s``).
    position_m: front-bumper position along the corridor [m].
    from_lane, to_lane: lane indices (0 = rightmost).
    speed_mps: speed of the changing vehicle [m/s] (V_LC).
    vehicle_id: id when known from V2V, '' when located from cell occupancy.
    probability: the predictor's probability in [0, 1] that this change happens as
        predicted (``LaneChangeParams.event_probability`` of its lead time; 1.0 for
        true or given lane changes).
    """

    time_s: float
    position_m: float
    from_lane: int
    to_lane: int
    speed_mps: float
    vehicle_id: str = ""
    probability: float = 1.0


class LaneChangeRollout(NamedTuple):
    """Prediction with the LC model: states at ``times_s`` (initial excluded), events,
    the vehicles at the start with their memory after the first step's update
    (used to carry memory to the next call), and the rho_LC / V_LC applied."""

    times_s: np.ndarray
    rho: np.ndarray               # (K, n_lanes, n_cells)
    v: np.ndarray                 # (K, n_lanes, n_cells)
    events: List[LaneChangeEvent]
    vehicles_t0: Vehicles
    rho_lc: np.ndarray            # (K, n_lanes, n_cells)
    v_lc: np.ndarray              # (K, n_lanes, n_cells)


def _v_max(cell_params: CellModelParams, lc: LaneChangeParams) -> float:
    return cell_params.v0_mps if lc.v_max_mps is None else lc.v_max_mps


def lane_change_step(veh: Vehicles, n_lanes: int, cell_params: CellModelParams,
                     lc: LaneChangeParams, frozen: Optional[np.ndarray] = None,
                     allow_change: bool = True, origin_m: float = 0.0, *, dt_s: float = 1.0,
                     t_s: float = 0.0, first_step: bool = False) -> StepDecision:
    """Update ``veh.memory`` in place with this step's benefits and decide who changes.

    ``veh`` must be sorted by (lane, position). For every vehicle: v_safe in its
    lane and in each adjacent lane (eq. eqsafespeed, leader = first vehicle ahead
    in that lane), benefit (eq. eqbenefit), memory update (add if > 0, else
    halve). A vehicle changes towards the direction whose memory exceeds the
    threshold (the larger one if both) when its footprint ``[x - L - g_min,
    x + g_min]`` in that lane is free (with ``lc.gap_check == "safe_speed"`` also safe
    at the current speeds, see LaneChangeParams); otherwise it waits (postponement). At most one
    change per (target lane, cell) and per (source lane, cell) in a step: the larger
    memory wins.

    With ``lc.variant == "lc2013"`` the memory update, thresholds and gap test are
    LC2013's (:mod:`ecolc_model.lane_change_lc2013`) over a step of
    ``dt_s``; vehicles with ``hold_until_s > t_s`` do not change.
    """
    n = len(veh)
    empty = StepDecision(np.zeros(0, np.int64), np.zeros(0, np.int64))
    if n == 0:
        return empty
    v_max = _v_max(cell_params, lc)
    L, g = lc.vehicle_length_m, lc.min_gap_m
    lane, pos = veh.lane, veh.position_m
    # rows: 0 = own lane, 1 = lane-1, 2 = lane+1
    valid, leader, follower, gap, v_safe = neighbours(
        np.ascontiguousarray(lane, dtype=np.int64), np.ascontiguousarray(pos, dtype=float), veh.keys(),
        np.ascontiguousarray(veh.speed_mps, dtype=float), int(n_lanes), float(L), float(lc.leader_range_m),
        lc.reaction_time_s * lc.decel_mps2, 2.0 * lc.decel_mps2, float(v_max))
    lsafe = np.maximum(leader, 0)
    if lc.variant == "lc2013":
        return lc2013_decide(veh, lc, v_safe, valid, leader, follower, gap, frozen, allow_change,
                              dt_s, t_s, cell_params, origin_m, first_step)
    ben = lane_change_benefit(v_safe[1:], v_safe[0][None, :], v_max)   # eq. (eqbenefit), (2, N)
    ben = np.where(valid[1:], ben, 0.0).T
    mem = veh.memory
    np.copyto(mem, update_benefit_memory(mem, ben))              # memory: add or halve
    if not allow_change:
        return empty
    want = (valid[1:].T) & (mem > lc.threshold)
    if frozen is not None:
        want &= ~frozen[:, None]
    if not want.any():
        return empty
    lead_ok = (leader[1:] < 0) | (gap[1:] >= g)
    fsafe = np.maximum(follower[1:], 0)
    foll_gap = pos[None, :] - L - pos[fsafe]
    foll_ok = (follower[1:] < 0) | (foll_gap >= g)
    if lc.gap_check == "safe_speed":
        # eq. (eqsafespeed) as a gap-acceptance test: behind the target-lane leader the
        # changer must keep its speed safely, and the target-lane follower must be able
        # to keep its speed safely behind the changer
        spd = veh.speed_mps
        lead_ok &= (leader[1:] < 0) | (safe_speed_mps(spd[lsafe[1:]], gap[1:], lc, np.inf)
                                       >= spd[None, :] - 1e-9)
        foll_ok &= (follower[1:] < 0) | (safe_speed_mps(spd[None, :], foll_gap, lc, np.inf)
                                         >= spd[fsafe] - 1e-9)
    ok_dir = want & (lead_ok & foll_ok).T
    any_ok = ok_dir.any(axis=1)
    if not any_ok.any():
        return empty
    cand = np.nonzero(any_ok)[0]
    col = np.argmax(np.where(ok_dir[cand], mem[cand], -np.inf), axis=1)
    to_lane = lane[cand] + np.asarray(DIRECTIONS)[col]
    strength = mem[cand, col]
    cell = cell_index(pos[cand], origin_m, cell_params.cell_length_m)
    keep = one_per_cell(to_lane, cell, strength) & one_per_cell(lane[cand], cell, strength)
    return StepDecision(cand[keep], to_lane[keep])


def predict_with_lane_changes(rho: np.ndarray, v: np.ndarray,
                              cell_params: CellModelParams = CellModelParams(),
                              lc_params: LaneChangeParams = LaneChangeParams(), *,
                              horizon_s: float = 10.0, dt_s: float = 1.0, t0_s: float = 0.0,
                              origin_m: float = 0.0, reports: Sequence[VehicleReport] = (),
                              signal: Optional[cm.SignalTiming] = None,
                              vehicles: Optional[Vehicles] = None,
                              frozen_ids: Collection[str] = (),
                              inflow_rho=None, inflow_v=None, outflow_rho=None) -> LaneChangeRollout:
    """Modified-PW prediction with lane changes predicted on the way.

    At each step k (time ``t0 + k dt``) with ``k dt <= lc_params.horizon_s`` the LC
    model runs on the predicted state of step k: benefits, memory, threshold, gap
    check; the resulting events act on the cell model during the step k -> k+1 as
    rho_LC / V_LC (:func:`events_to_lane_change_density`; with the default dt =
    lc_duration = 1 s an event acts in exactly one step). ``vehicles`` (e.g. with
    memory carried over by :class:`LaneChangePredictor`) replaces the located ones.
    ``frozen_ids`` never change lanes (the controlled CAV). The LC step is the
    prediction step ``dt_s``: the threshold counts memory per step of that length.
    """
    rho, v = cm.clip_state(rho, v, cell_params)
    n_lanes, n_cells = rho.shape
    if n_lanes < 2:
        raise ValueError("the lane-change model needs at least two lanes")
    n_steps = int(round(horizon_s / dt_s))
    if vehicles is None:
        vehicles = locate_vehicles(rho, v, cell_params, lc_params, reports=reports, origin_m=origin_m)
    veh = vehicles.sorted()
    veh = replace(veh, memory=veh.memory.copy(), hold_until_s=veh.hold_until_s.copy())
    frozen_set = set(frozen_ids)
    end_m = origin_m + n_cells * cell_params.cell_length_m
    n_lc_steps = int(math.floor(lc_params.horizon_s / dt_s + 1e-9)) + 1
    n_active = max(1, int(math.ceil(cell_params.lc_duration_s / dt_s - 1e-9)))

    out_rho = np.empty((n_steps, n_lanes, n_cells))
    out_v = np.empty((n_steps, n_lanes, n_cells))
    rho_lc_all = np.zeros((n_steps, n_lanes, n_cells))
    v_lc_all = np.zeros((n_steps, n_lanes, n_cells))
    events: List[LaneChangeEvent] = []
    vehicles_t0 = veh
    n_sub = cm.substeps_for(dt_s, cell_params)
    for k in range(n_steps):
        t_k = t0_s + k * dt_s
        if k < n_lc_steps and len(veh):
            if not frozen_set:
                frozen = None
            elif len(frozen_set) == 1:      # the CAV: one elementwise comparison
                frozen = np.asarray(veh.vehicle_id == next(iter(frozen_set)), bool)
            else:
                frozen = np.fromiter((i in frozen_set for i in veh.vehicle_id), bool, len(veh))
            dec = lane_change_step(veh, n_lanes, cell_params, lc_params, frozen, origin_m=origin_m,
                                   dt_s=dt_s, t_s=t_k, first_step=k == 0)
            if k == 0:
                mem0 = veh.memory.copy()
                hold0 = veh.hold_until_s.copy()
                if lc_params.variant == "lc2013":
                    # SUMO keeps the memory of a blocked vehicle; if the next call still
                    # finds it in its lane, the "change now" is not repeated for a while
                    hold0[dec.changer] = t0_s + lc_params.blocked_holdoff_s
                elif lc_params.reset_carried_memory_on_change:
                    mem0[dec.changer] = 0.0      # the decision "change now" was taken
                # own lane array: the changes applied below must not move the t0 vehicles
                vehicles_t0 = replace(veh, lane=veh.lane.copy(), memory=mem0, hold_until_s=hold0)
            if dec.changer.size:
                new_events = [LaneChangeEvent(t_k, float(veh.position_m[i]), int(veh.lane[i]),
                                              int(tl), float(veh.speed_mps[i]), str(veh.vehicle_id[i]),
                                              float(lc_params.event_probability(t_k - t0_s,
                                                                                bool(veh.vehicle_id[i]))))
                              for i, tl in zip(dec.changer, dec.to_lane)]
                if lc_params.min_probability > 0.0:
                    # decision threshold: a change this unlikely is not predicted (the
                    # vehicle stays in its lane in the model)
                    keep_ev = [ev.probability >= lc_params.min_probability for ev in new_events]
                    new_events = [ev for ev, k_ in zip(new_events, keep_ev) if k_]
                    dec = StepDecision(dec.changer[np.asarray(keep_ev, bool)],
                                        dec.to_lane[np.asarray(keep_ev, bool)])
                events.extend(new_events)
                rl, vl = events_to_lane_change_density(
                    new_events, n_lanes, n_cells, min(n_active, n_steps - k), dt_s, t0_s=t_k,
                    origin_m=origin_m, cell_params=cell_params, lc_params=lc_params)
                w_old = np.abs(rho_lc_all[k:k + rl.shape[0]])
                w_new = np.abs(rl)
                mixed = np.divide(w_old * v_lc_all[k:k + rl.shape[0]] + w_new * vl, w_old + w_new,
                                  out=np.zeros_like(vl), where=(w_old + w_new) > 0)
                rho_lc_all[k:k + rl.shape[0]] += rl
                v_lc_all[k:k + rl.shape[0]] = mixed
                veh.lane[dec.changer] = dec.to_lane
                veh.memory[dec.changer] = 0.0
                veh.hold_until_s[dec.changer] = -np.inf
                veh = veh.sorted()
        rho_lc_k = rho_lc_all[k] if np.any(rho_lc_all[k]) else None
        rho_n, v_n = cm.step(rho, v, dt_s, cell_params, rho_lc=rho_lc_k, v_lc=v_lc_all[k],
                             signal=signal, t_s=t_k, inflow_rho=inflow_rho, inflow_v=inflow_v,
                             outflow_rho=outflow_rho, n_substeps=n_sub)
        if k + 1 < n_lc_steps and len(veh):
            if lc_params.particle_motion == "krauss" and lc_params.variant == "lc2013":
                stop_m = None
                if signal is not None and (signal.is_red(t_k) or signal.is_red(t_k + dt_s)):
                    stop_m = origin_m + (signal.stop_line_cell + 1) * cell_params.cell_length_m
                v_next = follow_speeds(veh, dt_s, lc_params, _v_max(cell_params, lc_params), stop_m)
                veh = advance(replace(veh, speed_mps=0.5 * (veh.speed_mps + v_next)), dt_s, lc_params,
                               end_m, next_speed_mps=v_next)
            else:
                veh = advance(veh, dt_s, lc_params, end_m)
                if len(veh):
                    veh.speed_mps = interp_field(v_n, veh.lane, veh.position_m, origin_m,
                                                 cell_params.cell_length_m)
        rho, v = rho_n, v_n
        out_rho[k] = rho
        out_v[k] = v
    times = t0_s + dt_s * np.arange(1, n_steps + 1)
    return LaneChangeRollout(times, out_rho, out_v, events, vehicles_t0, rho_lc_all, v_lc_all)


class LaneChangePredictor:
    """Stateful wrapper that carries each vehicle's benefit memory between calls.

    CVs are matched by id; vehicles located from occupancy by position: the
    previous call's vehicles are advanced by their speed over the elapsed time and
    each new vehicle inherits the memory of the nearest one in the same lane
    within ``max(match_radius_m, 0.25 spacing)``. The memory carried is the one
    after the first step's update of the previous call (before any predicted lane
    change reset it: if that change really happened the vehicle is found in the
    other lane and starts from zero). With
    ``LaneChangeParams.reset_carried_memory_on_change`` the memory of a vehicle whose
    change the previous call predicted at its first step is carried as zero instead.
    """

    def __init__(self, cell_params: CellModelParams = CellModelParams(),
                 lc_params: LaneChangeParams = LaneChangeParams(), origin_m: float = 0.0) -> None:
        self.cell_params = cell_params
        self.lc_params = lc_params
        self.origin_m = origin_m
        self._prev: Optional[Vehicles] = None
        self._prev_t: Optional[float] = None

    def reset(self) -> None:
        self._prev = None
        self._prev_t = None

    def _carry_memory(self, veh: Vehicles, t_s: float) -> Vehicles:
        prev = self._prev
        if prev is None or len(prev) == 0 or len(veh) == 0 or self._prev_t is None:
            return veh
        elapsed = max(0.0, t_s - self._prev_t)
        moved = replace(prev, position_m=prev.position_m + prev.speed_mps * elapsed).sorted()
        mem = veh.memory.copy()
        hold = veh.hold_until_s.copy()
        lc2013 = self.lc_params.variant == "lc2013"
        by_id: Dict[str, int] = {vid: i for i, vid in enumerate(moved.vehicle_id) if vid}
        named = np.array([bool(vid) and vid in by_id for vid in veh.vehicle_id], bool)
        for i in np.nonzero(named)[0]:
            j = by_id[veh.vehicle_id[i]]
            if lc2013 and moved.lane[j] != veh.lane[i]:
                mem[i] = 0.0           # the change was executed: LC2013 resets its memory
                continue
            mem[i] = moved.memory[j]
            if lc2013:
                hold[i] = moved.hold_until_s[j]
        anon_prev = moved.take(np.nonzero(moved.vehicle_id == "")[0])
        anon_new = np.nonzero(~named)[0]
        if len(anon_prev) and anon_new.size:
            spacing = np.diff(veh.position_m, append=np.inf)
            radius = np.clip(0.25 * spacing[anon_new], self.lc_params.match_radius_m, 10.0)
            hit = match_nearest(anon_prev.keys(), anon_prev.lane, veh.lane[anon_new],
                                 veh.position_m[anon_new], radius)
            ok = hit >= 0
            mem[anon_new[ok]] = anon_prev.memory[hit[ok]]
            if lc2013:
                hold[anon_new[ok]] = anon_prev.hold_until_s[hit[ok]]
        return replace(veh, memory=mem, hold_until_s=hold)

    def predict(self, rho: np.ndarray, v: np.ndarray, t_s: float, *,
                reports: Sequence[VehicleReport] = (), signal: Optional[cm.SignalTiming] = None,
                frozen_ids: Collection[str] = (), horizon_s: float = 10.0, dt_s: float = 1.0,
                inflow_rho=None, inflow_v=None, outflow_rho=None) -> LaneChangeRollout:
        """Locate vehicles, inherit their memory, and run :func:`predict_with_lane_changes`."""
        veh = locate_vehicles(rho, v, self.cell_params, self.lc_params, reports=reports,
                              origin_m=self.origin_m)
        veh = self._carry_memory(veh, t_s)
        out = predict_with_lane_changes(rho, v, self.cell_params, self.lc_params,
                                        horizon_s=horizon_s, dt_s=dt_s, t0_s=t_s,
                                        origin_m=self.origin_m, signal=signal, vehicles=veh,
                                        frozen_ids=frozen_ids, inflow_rho=inflow_rho,
                                        inflow_v=inflow_v, outflow_rho=outflow_rho)
        self._prev = out.vehicles_t0
        self._prev_t = t_s
        return out


__all__ = ("LaneChangeEvent", "LaneChangeRollout", "lane_change_step", "predict_with_lane_changes",
           "LaneChangePredictor")
