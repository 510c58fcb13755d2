"""LC2013's variant of the lane-change model (no rclpy), ``LaneChangeParams.variant ==
"lc2013"``: SUMO's speed-gain memory (``MSLCM_LC2013::_wantsChange``), its secure gaps and
the decision of one step built on them. The paper's own memory and gap check are
:mod:`ecolc_model.lane_change_equations` and :func:`ecolc_model.lane_change.lane_change_step`.
"""

from __future__ import annotations

from typing import Tuple

import numpy as np
from numba import njit

from .grid import cell_index
from .lane_change_equations import one_per_cell
from .lane_change_vehicles import DIRECTIONS, StepDecision, Vehicles
from .params import CellModelParams, LaneChangeParams


def lc2013_memory_update(memory, v_safe_own_mps, v_safe_right_mps, v_safe_left_mps, has_right,
                         has_left, dt_s: float, params: LaneChangeParams = LaneChangeParams()
                         ) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One action step of LC2013's speed-gain memory (SUMO ``MSLCM_LC2013::_wantsChange``).

    ``memory`` is the signed memory [s of relative gain], > 0 towards the left (lane+1).
    As in SUMO the right neighbour is considered first, then the left one, per step of
    ``dt_s``:

    * right: if the own lane is more than 5 km/h faster, a negative memory decays by
      0.5^dt; otherwise, if the memory is negative or the right gain is positive, it
      decreases by ``dt * rel_right``;
    * left: own lane better -> a positive memory decays by 0.5^dt; equal -> by 0.8^dt;
      left better -> it increases by ``dt * rel_left``;

    with ``rel = (v_safe,neigh - v_safe,own) / max(v_safe,neigh, relgain_min_speed_mps)``.
    Returns (new memory, rel_right, rel_left); rel is 0 where there is no such lane.
    """
    v0, vr, vl, has_right, has_left, p = np.broadcast_arrays(
        np.asarray(v_safe_own_mps, float), np.asarray(v_safe_right_mps, float),
        np.asarray(v_safe_left_mps, float), np.asarray(has_right, bool), np.asarray(has_left, bool),
        np.asarray(memory, dtype=float))
    shape = p.shape
    flat = [np.ascontiguousarray(a).reshape(-1) for a in (v0, vr, vl, has_right, has_left, p)]
    out = np.empty((3, flat[0].shape[0]))
    lc2013_memory_kernel(*flat, float(dt_s), float(params.relgain_min_speed_mps), 0.5 ** dt_s, 0.8 ** dt_s,
                          out[0], out[1], out[2])
    p, rel_r, rel_l = (a.reshape(shape) for a in out)
    return p, rel_r, rel_l


@njit(cache=True)
def lc2013_memory_kernel(v0, vr, vl, has_right, has_left, memory, dt_s, vmin, decay_half, decay_equal,
                          p_out, rel_r_out, rel_l_out):
    """Element loop of :func:`lc2013_memory_update` (``decay_half = 0.5^dt``,
    ``decay_equal = 0.8^dt``); the same comparisons and operations per element."""
    for i in range(v0.shape[0]):
        p = memory[i]
        rel_r = (vr[i] - v0[i]) / (vr[i] if (vr[i] >= vmin or vr[i] != vr[i]) else vmin) if has_right[i] else 0.0
        rel_l = (vl[i] - v0[i]) / (vl[i] if (vl[i] >= vmin or vl[i] != vl[i]) else vmin) if has_left[i] else 0.0
        if has_right[i]:
            if v0[i] - 5.0 / 3.6 > vr[i]:
                if p < 0.0:
                    p = p * decay_half
            elif p < 0.0 or rel_r > 0.0:
                p = p - dt_s * rel_r
        if has_left[i]:
            equal = abs(v0[i] - vl[i]) <= 1e-9
            if not equal and v0[i] > vl[i] and p > 0.0:
                p = p * decay_half
            if equal and p > 0.0:
                p = p * decay_equal
            if not equal and v0[i] < vl[i]:
                p = p + dt_s * rel_l
        p_out[i] = p
        rel_r_out[i] = rel_r
        rel_l_out[i] = rel_l


def secure_gap_m(v_follower_mps, v_leader_mps, reaction_time_s, decel_mps2: float,
                 assertive: float = 1.0) -> np.ndarray:
    """Secure gap [m] (bumper to bumper, beyond the minimum gap) a follower at
    ``v_follower`` needs behind a leader at ``v_leader``: SUMO's Krauss secure gap
    ``max(0, v_f tau + v_f^2/(2b) - v_l^2/(2b))``, scaled by 1/lcAssertive as in LC2013."""
    vf = np.asarray(v_follower_mps, float)
    vl = np.asarray(v_leader_mps, float)
    tau = np.asarray(reaction_time_s, float)
    g = vf * tau + (vf * vf - vl * vl) / (2.0 * decel_mps2)
    return np.maximum(g, 0.0) / assertive


def lc2013_decide(veh: Vehicles, lc: LaneChangeParams, v_safe, valid, leader, follower, gap,
                   frozen, allow_change: bool, dt_s: float, t_s: float,
                   cell_params: CellModelParams, origin_m: float, first_step: bool = False) -> StepDecision:
    """The "lc2013" variant of :func:`ecolc_model.lane_change.lane_change_step` (rows of
    :func:`~ecolc_model.lane_change_vehicles.neighbours`: 0 own, 1 right, 2 left)."""
    empty = StepDecision(np.zeros(0, np.int64), np.zeros(0, np.int64))
    mem = veh.memory
    p, _rel_r, rel_l = lc2013_memory_update(mem[:, 1], v_safe[0], v_safe[1], v_safe[2],
                                            valid[1], valid[2], dt_s, lc)
    mem[:, 1] = p
    mem[:, 0] = 0.0
    if not allow_change:
        return empty
    want = np.stack((valid[1] & (p < -lc.right_threshold_s),
                     valid[2] & (p > lc.left_threshold_s) & (rel_l > 1e-12)), axis=1)
    want &= (veh.hold_until_s <= t_s + 1e-9)[:, None]
    if frozen is not None:
        want &= ~frozen[:, None]
    if not want.any():
        return empty
    L, g_min, b = lc.vehicle_length_m, lc.min_gap_m, lc.decel_mps2
    pos, spd = veh.position_m, veh.speed_mps
    lsafe = np.maximum(leader[1:], 0)
    fsafe = np.maximum(follower[1:], 0)
    lead_gap = gap[1:] - g_min
    # the gaps of the first step are the estimate's own (CVs and the CAV's sensor measured
    # them); later steps are predicted: their own (fitted) assertiveness
    assertive = lc.assertive_first_step if first_step else lc.assertive
    need_lead = secure_gap_m(spd[None, :], spd[lsafe], lc.reaction_time_s, b, assertive)
    lead_ok = (leader[1:] < 0) | ((lead_gap >= need_lead) & (lead_gap >= 0.0))
    foll_gap = pos[None, :] - L - pos[fsafe] - g_min
    tau_f = np.full(fsafe.shape, lc.follower_reaction_time_s)
    if frozen is not None:
        tau_f = np.where(frozen[fsafe], lc.cav_reaction_time_s, tau_f)
    need_foll = secure_gap_m(spd[fsafe], spd[None, :], tau_f, b, assertive)
    foll_ok = (follower[1:] < 0) | ((foll_gap >= need_foll) & (foll_gap >= 0.0))
    ok_dir = want & (lead_ok & foll_ok).T
    any_ok = ok_dir.any(axis=1)
    if not any_ok.any():
        return empty
    cand = np.nonzero(any_ok)[0]
    col = np.argmax(ok_dir[cand], axis=1)          # one direction can be wanted at a time
    to_lane = veh.lane[cand] + np.asarray(DIRECTIONS)[col]
    strength = np.abs(p[cand])
    cell = cell_index(pos[cand], origin_m, cell_params.cell_length_m)
    keep = one_per_cell(to_lane, cell, strength) & one_per_cell(veh.lane[cand], cell, strength)
    return StepDecision(cand[keep], to_lane[keep])


__all__ = ("lc2013_memory_update", "lc2013_memory_kernel", "secure_gap_m", "lc2013_decide")
