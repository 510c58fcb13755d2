"""The lane-change model's equations (no rclpy): safe speed, benefit, benefit memory, the
modification factor and the lane-change density, and the one-change-per-cell rule.

Paper, section "Lane change model" (an adaptation of Krajzewicz's model):

* safe speed, eq. (eqsafespeed)::

      v_safe = min(v_max, -tau b + sqrt((tau b)^2 + v_leader^2 + 2 b g))

  with tau the reaction time, b the maximum deceleration, v_leader and g the
  leader's speed and bumper-to-bumper gap one step earlier. A missing leader, or
  one beyond ``leader_range_m``, gives v_safe = v_max.
* benefit, eq. (eqbenefit): ``b = (v_safe(target) - v_safe(current)) / v_max``.

  Worked example (docs/method.md and the paper): leader 15 m/s, gap 15 m,
  tau = 0.9 s, b = 4.5 m/s^2: tau b = 4.05, sqrt(4.05^2 + 15^2 + 2*4.5*15) =
  sqrt(16.4025 + 225 + 135) = sqrt(376.4025) = 19.4011, so v_safe = 15.351 m/s;
  against a free adjacent lane (v_safe = v_max = 20 m/s):
  (20 - 15.351) / 20 = 0.2325 ~ 0.233 per step. This is eq. (eqsafespeed) as
  printed; no other term is needed to reproduce the paper's numbers.
* benefit memory: each step a positive benefit is added to the vehicle's memory
  for that direction; with no benefit (<= 0) the memory is halved. A lane change
  is predicted when the memory exceeds ``threshold`` *and* the target lane has
  room (gap check); otherwise it is postponed to the next step and happens then
  if the memory is still above the threshold.
* gap check: the vehicle's footprint in the target lane, ``[x - L - g_min,
  x + g_min]`` (x its front bumper), must be free, i.e. the space between the
  target-lane neighbours is at least ``L + 2 g_min`` and the vehicle sits in it.
* LC density, eq. (rhoLCestimation): ``rho_LC = I alpha / dx`` with I = +1 in the
  target lane, -1 in the source lane, ``alpha = dt / lc_duration``; at most one LC
  per cell and step (the paper's assumption; the one with the larger memory wins).

The vehicles these act on are :mod:`ecolc_model.lane_change_vehicles`, LC2013's variant
of the memory and gap test :mod:`ecolc_model.lane_change_lc2013`, the prediction that
runs them step by step :mod:`ecolc_model.lane_change`.
"""

from __future__ import annotations

import math
from typing import Sequence, Tuple

import numpy as np
from numba import njit

from .grid import cell_index
from .params import CellModelParams, LaneChangeParams


@njit(cache=True, inline="always")
def safe_speed_kernel(v_leader: float, gap_m: float, tb: float, two_b: float, v_max: float) -> float:
    """eq. (eqsafespeed) for one vehicle: the one implementation (``tb`` = tau b, ``two_b`` = 2 b)."""
    g = gap_m if (gap_m >= 0.0 or gap_m != gap_m) else 0.0
    v = -tb + math.sqrt(tb * tb + v_leader * v_leader + two_b * g)
    return v_max if (v_max <= v or v_max != v_max) else v


@njit(cache=True)
def safe_speeds_kernel(v_leader, gap_m, tb, two_b, v_max, out):
    for i in range(out.shape[0]):
        out[i] = safe_speed_kernel(v_leader[i], gap_m[i], tb, two_b, v_max)


def safe_speed_mps(leader_speed_mps, gap_m, params: LaneChangeParams = LaneChangeParams(),
                   v_max_mps: float = 15.0) -> np.ndarray:
    """Safe speed [m/s], eq. (eqsafespeed); negative gaps count as zero."""
    vl, g = np.broadcast_arrays(np.asarray(leader_speed_mps, dtype=float), np.asarray(gap_m, dtype=float))
    out = np.empty(vl.shape)
    safe_speeds_kernel(np.ascontiguousarray(vl).reshape(-1), np.ascontiguousarray(g).reshape(-1),
                 params.reaction_time_s * params.decel_mps2, 2.0 * params.decel_mps2, float(v_max_mps),
                 out.reshape(-1))
    return out


def lane_change_benefit(v_safe_target_mps, v_safe_current_mps, v_max_mps: float) -> np.ndarray:
    """Benefit of changing to the target lane, eq. (eqbenefit), per step."""
    return (np.asarray(v_safe_target_mps, float) - np.asarray(v_safe_current_mps, float)) * (1.0 / v_max_mps)


def update_benefit_memory(memory, benefit) -> np.ndarray:
    """Cumulative benefit memory: add a positive benefit, halve the memory otherwise."""
    memory = np.asarray(memory, dtype=float)
    benefit = np.asarray(benefit, dtype=float)
    return np.where(benefit > 0.0, memory + benefit, 0.5 * memory)


def lane_change_alpha(dt_s: float, lc_duration_s: float) -> float:
    """Modification factor alpha = dt / lane-change duration (eq. rhoLCestimation)."""
    return dt_s / lc_duration_s


def one_per_cell(lane: np.ndarray, cell: np.ndarray, strength: np.ndarray) -> np.ndarray:
    """Mask keeping, for each (lane, cell), only the entry with the largest strength."""
    if lane.size <= 1:
        return np.ones(lane.size, bool)
    order = np.lexsort((-strength, cell, lane))
    first = np.ones(lane.size, bool)
    first[1:] = (lane[order][1:] != lane[order][:-1]) | (cell[order][1:] != cell[order][:-1])
    keep = np.zeros(lane.size, bool)
    keep[order[first]] = True
    return keep


def events_to_lane_change_density(events: Sequence, n_lanes: int, n_cells: int,
                                  n_steps: int, dt_s: float, *, t0_s: float = 0.0,
                                  origin_m: float = 0.0,
                                  cell_params: CellModelParams = CellModelParams(),
                                  lc_params: LaneChangeParams = LaneChangeParams()
                                  ) -> Tuple[np.ndarray, np.ndarray]:
    """rho_LC [veh/m] and V_LC [m/s] arrays ``(n_steps, n_lanes, n_cells)`` from events,
    eq. (rhoLCestimation): +I alpha/dx in the target lane, -I alpha/dx in the source lane.
    ``events`` are :class:`~ecolc_model.lane_change.LaneChangeEvent` (their ``time_s``,
    ``position_m``, ``from_lane``, ``to_lane``, ``speed_mps`` and ``probability``).

    An event at ``time_s`` acts from the step containing it, during
    ``max(1, ceil(lc_duration/dt))`` steps with ``alpha = dt / lc_duration`` each (the
    last one takes the remainder, so alpha sums to 1 when dt <= lc_duration; with
    dt > lc_duration the single step has alpha = dt / lc_duration > 1, as in the
    paper). With ``lc_params.transfer == "one_vehicle"`` the alphas sum to 1 and
    rho_LC = I alpha / (V_LC dt), so each event moves exactly one vehicle.
    Coincident events in a cell add up; V_LC is their |rho_LC|-weighted mean speed.
    Events outside the horizon or the corridor are ignored.

    With ``lc_params.probability_gating`` each event's rho_LC is multiplied by its
    ``probability`` (the expected lane-change density: a change predicted with
    probability p moves p of a vehicle), so a low-probability prediction changes the
    predicted densities and, through the LC term of eq. (eqmodifyv), the predicted
    speeds less than a certain one; events with probability 1.0 (the paper variant,
    true lane changes) are unchanged.
    """
    dx = cell_params.cell_length_m
    t_lc = cell_params.lc_duration_s
    shape = (n_steps, n_lanes, n_cells)
    acc_r = np.zeros(shape)
    acc_w = np.zeros(shape)
    acc_wv = np.zeros(shape)
    n_active = max(1, int(math.ceil(t_lc / dt_s - 1e-9)))
    for ev in events:
        k0 = int(math.floor((ev.time_s - t0_s) / dt_s + 1e-9))
        j = int(cell_index(ev.position_m, origin_m, dx))
        if not (0 <= j < n_cells and 0 <= ev.from_lane < n_lanes and 0 <= ev.to_lane < n_lanes):
            continue
        remaining = 1.0
        for i in range(n_active):
            k = k0 + i
            alpha = dt_s / t_lc
            if n_active > 1 or lc_params.transfer == "one_vehicle":
                alpha = min(alpha, remaining)
            remaining -= alpha
            if not 0 <= k < n_steps or alpha <= 0.0:
                continue
            if lc_params.transfer == "one_vehicle":
                r = alpha / (dt_s * max(ev.speed_mps, 0.1))
            else:
                r = alpha / dx
            if lc_params.probability_gating:
                r *= min(max(float(ev.probability), 0.0), 1.0)
                if r <= 0.0:
                    continue
            for lane, sign in ((ev.to_lane, 1.0), (ev.from_lane, -1.0)):
                acc_r[k, lane, j] += sign * r
                acc_w[k, lane, j] += r
                acc_wv[k, lane, j] += r * ev.speed_mps
    v_lc = np.divide(acc_wv, acc_w, out=np.zeros(shape), where=acc_w > 0.0)
    return acc_r, v_lc


__all__ = ("safe_speed_kernel", "safe_speeds_kernel", "safe_speed_mps", "lane_change_benefit", "update_benefit_memory",
           "lane_change_alpha", "one_per_cell", "events_to_lane_change_density")
