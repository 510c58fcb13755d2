"""Lane-change (LC) model: speed-gain lane changes predicted from cell states.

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

Vehicles are located from cell occupancy (section "LC model for cell occupancy
estimation"): per lane the cumulative count from the downstream end,
``N(x) = integral rho dx``, places the k-th vehicle where N = k - 1/2, and its speed
is the interpolated cell speed. V2V reports then replace the located vehicles they
match (a CV and, through its sensors, its leader) with their measured positions
and speeds. Over the horizon the located vehicles are carried as particles moving
with the predicted cell speeds (no overtaking within a lane), so each keeps its
benefit memory; vehicles that enter the corridor during the horizon are not
represented (the LC horizon is only 4-6 s). Works for any number of lanes >= 2;
lane ``l`` has neighbours ``l-1`` (right) and ``l+1`` (left).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Collection, Dict, List, NamedTuple, Optional, Sequence, Tuple

import numpy as np
from numba import njit

from . import cell_model as cm
from .grid import cell_index, interp_field
from .params import CellModelParams, LaneChangeParams
from .reports import VehicleReport, report_columns

_KEY_STRIDE_M = 1.0e6      # sort key = lane * stride + position (corridors < 1000 km)
_DIRECTIONS = (-1, +1)     # column 0: towards lane-1 (right), column 1: towards lane+1 (left)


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


@dataclass
class Vehicles:
    """Struct of arrays, one entry per vehicle, sorted by (lane, position)."""

    lane: np.ndarray            # int64
    position_m: np.ndarray      # front bumper [m]
    speed_mps: np.ndarray
    vehicle_id: np.ndarray      # object array of str ('' = located from occupancy)
    measured: np.ndarray        # bool: position/speed come from V2V
    memory: np.ndarray          # (N, 2) benefit memory towards lane-1, lane+1 (paper);
    #                             "lc2013": column 1 is LC2013's signed memory, column 0 unused
    hold_until_s: Optional[np.ndarray] = None   # no change predicted before this time [s]

    def __post_init__(self) -> None:
        if self.hold_until_s is None:
            self.hold_until_s = np.full(self.lane.shape[0], -np.inf)

    def __len__(self) -> int:
        return int(self.lane.shape[0])

    def sorted(self) -> "Vehicles":
        order = np.lexsort((self.position_m, self.lane))
        return self.take(order)

    def take(self, idx: np.ndarray) -> "Vehicles":
        return Vehicles(self.lane[idx], self.position_m[idx], self.speed_mps[idx],
                        self.vehicle_id[idx], self.measured[idx], self.memory[idx],
                        self.hold_until_s[idx])

    def keys(self) -> np.ndarray:
        return self.lane * _KEY_STRIDE_M + self.position_m

    @staticmethod
    def empty() -> "Vehicles":
        return Vehicles(np.zeros(0, np.int64), np.zeros(0), np.zeros(0), np.zeros(0, object),
                        np.zeros(0, bool), np.zeros((0, 2)))

    @staticmethod
    def concat(parts: Sequence["Vehicles"]) -> "Vehicles":
        return Vehicles(*(np.concatenate([getattr(p, f) for p in parts])
                          for f in ("lane", "position_m", "speed_mps", "vehicle_id",
                                    "measured", "memory", "hold_until_s")))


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


# ----------------------------------------------------------------------------- equations

@njit(cache=True, inline="always")
def _safe_speed(v_leader: float, gap_m: float, tb: float, two_b: float, v_max: float) -> float:
    """eq. (eqsafespeed) for one vehicle: the one implementation (``tb`` = tau b, ``two_b`` = 2 b)."""
    g = gap_m if (gap_m >= 0.0 or gap_m != gap_m) else 0.0
    v = -tb + math.sqrt(tb * tb + v_leader * v_leader + two_b * g)
    return v_max if (v_max <= v or v_max != v_max) else v


@njit(cache=True)
def _safe_speeds(v_leader, gap_m, tb, two_b, v_max, out):
    for i in range(out.shape[0]):
        out[i] = _safe_speed(v_leader[i], gap_m[i], tb, two_b, v_max)


def safe_speed_mps(leader_speed_mps, gap_m, params: LaneChangeParams = LaneChangeParams(),
                   v_max_mps: float = 15.0) -> np.ndarray:
    """Safe speed [m/s], eq. (eqsafespeed); negative gaps count as zero."""
    vl, g = np.broadcast_arrays(np.asarray(leader_speed_mps, dtype=float), np.asarray(gap_m, dtype=float))
    out = np.empty(vl.shape)
    _safe_speeds(np.ascontiguousarray(vl).reshape(-1), np.ascontiguousarray(g).reshape(-1),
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
    _lc2013_memory_kernel(*flat, float(dt_s), float(params.relgain_min_speed_mps), 0.5 ** dt_s, 0.8 ** dt_s,
                          out[0], out[1], out[2])
    p, rel_r, rel_l = (a.reshape(shape) for a in out)
    return p, rel_r, rel_l


@njit(cache=True)
def _lc2013_memory_kernel(v0, vr, vl, has_right, has_left, memory, dt_s, vmin, decay_half, decay_equal,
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


def lane_change_alpha(dt_s: float, lc_duration_s: float) -> float:
    """Modification factor alpha = dt / lane-change duration (eq. rhoLCestimation)."""
    return dt_s / lc_duration_s


# ----------------------------------------------------------------------------- vehicles

def _v_max(cell_params: CellModelParams, lc: LaneChangeParams) -> float:
    return cell_params.v0_mps if lc.v_max_mps is None else lc.v_max_mps


def _match_nearest(keys_sorted: np.ndarray, lanes_sorted: np.ndarray, q_lane: np.ndarray,
                   q_pos: np.ndarray, radius_m: np.ndarray) -> np.ndarray:
    """Index (into the sorted arrays) of the nearest same-lane entry within radius, or -1."""
    n = keys_sorted.shape[0]
    if n == 0 or q_lane.shape[0] == 0:
        return np.full(q_lane.shape[0], -1, np.int64)
    qk = q_lane * _KEY_STRIDE_M + q_pos
    idx = np.searchsorted(keys_sorted, qk)
    best = np.full(q_lane.shape[0], -1, np.int64)
    best_d = np.full(q_lane.shape[0], np.inf)
    for cand in (idx - 1, idx):
        ok = (cand >= 0) & (cand < n)
        c = np.where(ok, cand, 0)
        ok &= lanes_sorted[c] == q_lane
        d = np.abs(keys_sorted[c] - qk)
        better = ok & (d < best_d) & (d <= radius_m)
        best = np.where(better, c, best)
        best_d = np.where(better, d, best_d)
    return best


def locate_vehicles(rho: np.ndarray, v: np.ndarray, cell_params: CellModelParams = CellModelParams(),
                    lc_params: LaneChangeParams = LaneChangeParams(), *,
                    reports: Sequence[VehicleReport] = (), origin_m: float = 0.0) -> Vehicles:
    """Vehicles located from cell occupancy, refined by V2V reports.

    Per lane, the k-th vehicle from the downstream end is put where the cumulative
    count ``integral rho dx`` from the downstream end reaches ``k - 1/2`` (fractional
    densities spread a vehicle over neighbouring cells); its speed is the
    interpolated cell speed. Each reported CV, and the leader it reports (at
    ``x + gap + L`` with the reported leader speed), replaces the nearest located
    vehicle in its lane within half the local spacing (at least ``match_radius_m``,
    at most 30 m), or is added if none is that close.
    """
    dx = cell_params.cell_length_m
    n_lanes, n_cells = rho.shape
    x_rev = origin_m + dx * (n_cells - np.arange(n_cells + 1, dtype=float))   # downstream -> upstream
    lanes, pos = [], []
    for lane in range(n_lanes):
        counts_rev = np.clip(rho[lane, ::-1], 0.0, None) * dx
        cum = np.concatenate(([0.0], np.cumsum(counts_rev)))
        n_veh = int(math.floor(cum[-1] + 0.5))
        if n_veh == 0:
            continue
        targets = 0.5 + np.arange(n_veh, dtype=float)
        p = np.interp(targets, cum, x_rev)
        lanes.append(np.full(n_veh, lane, np.int64))
        pos.append(p[::-1])
    if lanes:
        lane_a = np.concatenate(lanes)
        pos_a = np.concatenate(pos)
    else:
        lane_a = np.zeros(0, np.int64)
        pos_a = np.zeros(0)
    speed = interp_field(v, lane_a, pos_a, origin_m, dx) if lane_a.size else np.zeros(0)
    anon = Vehicles(lane_a, pos_a, speed, np.full(lane_a.shape[0], "", object),
                    np.zeros(lane_a.shape[0], bool), np.zeros((lane_a.shape[0], 2))).sorted()

    known = _known_from_reports(reports, n_lanes, lc_params)
    if len(known) == 0:
        return anon
    local_rho = np.maximum(interp_field(rho, known.lane, known.position_m, origin_m, dx), 1e-6)
    radius = np.clip(0.5 / local_rho, lc_params.match_radius_m, 30.0)
    hit = _match_nearest(anon.keys(), anon.lane, known.lane, known.position_m, radius)
    keep = np.ones(len(anon), bool)
    keep[hit[hit >= 0]] = False
    return Vehicles.concat([anon.take(np.nonzero(keep)[0]), known]).sorted()


def _known_from_reports(reports: Sequence[VehicleReport], n_lanes: int,
                        lc_params: LaneChangeParams) -> Vehicles:
    """CVs and the leaders they report; a reported leader that is itself a reporting
    CV (same lane, within match_radius_m) is not added twice."""
    if len(reports) == 0:
        return Vehicles.empty()
    lane, pos, spd, has, gap, lspd, _, ids = report_columns(reports, n_lanes)
    lead_pos = pos + np.where(has, gap, 0.0) + lc_params.vehicle_length_m
    dup = ((lane[:, None] == lane[None, :])
           & (np.abs(pos[None, :] - lead_pos[:, None]) <= lc_params.match_radius_m)).any(axis=1)
    use = has & ~dup
    n_cv, n_lead = lane.shape[0], int(use.sum())
    veh = Vehicles(np.concatenate((lane, lane[use])), np.concatenate((pos, lead_pos[use])),
                   np.concatenate((np.maximum(spd, 0.0), lspd[use])),
                   np.concatenate((ids, np.full(n_lead, "", dtype=object))),
                   np.ones(n_cv + n_lead, bool), np.zeros((n_cv + n_lead, 2)))
    return veh.sorted()


# ----------------------------------------------------------------------------- one LC step

@dataclass
class _StepDecision:
    changer: np.ndarray     # indices (into the sorted vehicles) that change lanes now
    to_lane: np.ndarray


@njit(cache=True)
def _neighbours(lane, pos, keys, speed, n_lanes, length_m, leader_range_m, tb, two_b, v_max):
    """Per vehicle (sorted by lane, position) and row (0 own lane, 1 lane-1, 2 lane+1):
    the lane exists, the leader (first vehicle ahead, -1 none) and follower (-1 none)
    there, the gap to that leader, and the safe speed behind it (eq. eqsafespeed;
    v_max without a leader within ``leader_range_m``)."""
    n = lane.shape[0]
    valid = np.zeros((3, n), np.bool_)
    leader = np.full((3, n), -1, np.int64)
    follower = np.full((3, n), -1, np.int64)
    gap = np.empty((3, n))
    v_safe = np.empty((3, n))
    for r in range(3):
        d = 0 if r == 0 else (-1 if r == 1 else 1)
        for i in range(n):
            target = lane[i] + d
            ok = 0 <= target < n_lanes
            valid[r, i] = ok
            if r == 0:
                idx = i + 1                            # own lane: the next vehicle
            else:                                      # first key >= the query (searchsorted left)
                q = target * _KEY_STRIDE_M + pos[i]
                lo, hi = 0, n
                while lo < hi:
                    mid = (lo + hi) // 2
                    if keys[mid] < q:
                        lo = mid + 1
                    else:
                        hi = mid
                idx = lo
            li = min(idx, n - 1)
            if ok and idx < n and lane[li] == target:
                leader[r, i] = li
            fi = max(idx - 1, 0)
            if ok and idx >= 1 and lane[fi] == target:
                follower[r, i] = fi
            ls = leader[r, i] if leader[r, i] >= 0 else 0
            gap[r, i] = pos[ls] - length_m - pos[i]
            if leader[r, i] >= 0 and gap[r, i] <= leader_range_m:
                v_safe[r, i] = _safe_speed(speed[ls], gap[r, i], tb, two_b, v_max)
            else:
                v_safe[r, i] = v_max
    return valid, leader, follower, gap, v_safe


def lane_change_step(veh: Vehicles, n_lanes: int, cell_params: CellModelParams,
                     lc: LaneChangeParams, frozen: Optional[np.ndarray] = None,
                     allow_change: bool = True, origin_m: float = 0.0, *, dt_s: float = 1.0,
                     t_s: float = 0.0, first_step: bool = False) -> _StepDecision:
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
    LC2013's (:func:`lc2013_memory_update`, :func:`secure_gap_m`) over a step of
    ``dt_s``; vehicles with ``hold_until_s > t_s`` do not change.
    """
    n = len(veh)
    empty = _StepDecision(np.zeros(0, np.int64), np.zeros(0, np.int64))
    if n == 0:
        return empty
    v_max = _v_max(cell_params, lc)
    L, g = lc.vehicle_length_m, lc.min_gap_m
    lane, pos = veh.lane, veh.position_m
    # rows: 0 = own lane, 1 = lane-1, 2 = lane+1
    valid, leader, follower, gap, v_safe = _neighbours(
        np.ascontiguousarray(lane, dtype=np.int64), np.ascontiguousarray(pos, dtype=float), veh.keys(),
        np.ascontiguousarray(veh.speed_mps, dtype=float), int(n_lanes), float(L), float(lc.leader_range_m),
        lc.reaction_time_s * lc.decel_mps2, 2.0 * lc.decel_mps2, float(v_max))
    lsafe = np.maximum(leader, 0)
    if lc.variant == "lc2013":
        return _lc2013_decide(veh, lc, v_safe, valid, leader, follower, gap, frozen, allow_change,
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
    to_lane = lane[cand] + np.asarray(_DIRECTIONS)[col]
    strength = mem[cand, col]
    cell = cell_index(pos[cand], origin_m, cell_params.cell_length_m)
    keep = _one_per_cell(to_lane, cell, strength) & _one_per_cell(lane[cand], cell, strength)
    return _StepDecision(cand[keep], to_lane[keep])


def _lc2013_decide(veh: Vehicles, lc: LaneChangeParams, v_safe, valid, leader, follower, gap,
                   frozen, allow_change: bool, dt_s: float, t_s: float,
                   cell_params: CellModelParams, origin_m: float, first_step: bool = False) -> _StepDecision:
    """The "lc2013" variant of :func:`lane_change_step` (rows: 0 own, 1 right, 2 left)."""
    empty = _StepDecision(np.zeros(0, np.int64), np.zeros(0, np.int64))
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
    to_lane = veh.lane[cand] + np.asarray(_DIRECTIONS)[col]
    strength = np.abs(p[cand])
    cell = cell_index(pos[cand], origin_m, cell_params.cell_length_m)
    keep = _one_per_cell(to_lane, cell, strength) & _one_per_cell(veh.lane[cand], cell, strength)
    return _StepDecision(cand[keep], to_lane[keep])


def _one_per_cell(lane: np.ndarray, cell: np.ndarray, strength: np.ndarray) -> np.ndarray:
    """Mask keeping, for each (lane, cell), only the entry with the largest strength."""
    if lane.size <= 1:
        return np.ones(lane.size, bool)
    order = np.lexsort((-strength, cell, lane))
    first = np.ones(lane.size, bool)
    first[1:] = (lane[order][1:] != lane[order][:-1]) | (cell[order][1:] != cell[order][:-1])
    keep = np.zeros(lane.size, bool)
    keep[order[first]] = True
    return keep


# ----------------------------------------------------------------------------- events -> rho_LC

def events_to_lane_change_density(events: Sequence[LaneChangeEvent], n_lanes: int, n_cells: int,
                                  n_steps: int, dt_s: float, *, t0_s: float = 0.0,
                                  origin_m: float = 0.0,
                                  cell_params: CellModelParams = CellModelParams(),
                                  lc_params: LaneChangeParams = LaneChangeParams()
                                  ) -> Tuple[np.ndarray, np.ndarray]:
    """rho_LC [veh/m] and V_LC [m/s] arrays ``(n_steps, n_lanes, n_cells)`` from events,
    eq. (rhoLCestimation): +I alpha/dx in the target lane, -I alpha/dx in the source lane.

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


# ----------------------------------------------------------------------------- rollout

def _advance(veh: Vehicles, dt_s: float, lc: LaneChangeParams, end_m: float,
             next_speed_mps: Optional[np.ndarray] = None) -> Vehicles:
    """Move vehicles by speed * dt; keep order and >= L spacing within a lane; drop
    vehicles that left the corridor. ``next_speed_mps`` (one per vehicle) becomes their
    speed after the move."""
    pos = veh.position_m + veh.speed_mps * dt_s
    n = len(veh)
    if n:
        # within a lane: x_i <= x_{i+1} - L, i.e. u_i = x_i - i L non-decreasing
        rank = np.arange(n, dtype=float)
        u = pos - rank * lc.vehicle_length_m
        starts = np.ones(n, bool)
        starts[1:] = veh.lane[1:] != veh.lane[:-1]
        for s, e in _segments(starts):
            u[s:e] = np.minimum.accumulate(u[s:e][::-1])[::-1]
        pos = u + rank * lc.vehicle_length_m
    out = replace(veh, position_m=pos)
    if next_speed_mps is not None:
        out = replace(out, speed_mps=np.asarray(next_speed_mps, float))
    inside = pos < end_m
    return out if inside.all() else out.take(np.nonzero(inside)[0])


def _follow_speeds(veh: Vehicles, dt_s: float, lc: LaneChangeParams, v_max: float,
                   stop_m: Optional[float] = None) -> np.ndarray:
    """Next speeds of the particles with ``lc.particle_motion == "krauss"``: each keeps
    its own speed, accelerates by at most ``lc.accel_mps2 dt`` up to v_max, and never
    exceeds its safe speed behind the next particle of its lane (eq. eqsafespeed with
    that leader's speed and gap) - the car following of SUMO's Krauss drivers without
    their random dawdling. ``stop_m`` (a red signal's stop line) acts as a stopped
    leader for the vehicles before it. ``veh`` is sorted by (lane, position)."""
    n = len(veh)
    spd = np.minimum(veh.speed_mps + lc.accel_mps2 * dt_s, v_max)
    if n > 1:
        same = veh.lane[1:] == veh.lane[:-1]
        gap = veh.position_m[1:] - lc.vehicle_length_m - lc.min_gap_m - veh.position_m[:-1]
        vs = safe_speed_mps(veh.speed_mps[1:], gap, lc, v_max)
        spd[:-1] = np.where(same, np.minimum(spd[:-1], vs), spd[:-1])
    if stop_m is not None:
        before = veh.position_m < stop_m
        spd = np.where(before, np.minimum(spd, safe_speed_mps(0.0, stop_m - veh.position_m, lc, v_max)), spd)
    return np.maximum(spd, 0.0)


def _segments(starts: np.ndarray):
    idx = list(np.nonzero(starts)[0]) + [starts.shape[0]]
    return zip(idx[:-1], idx[1:])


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
                    dec = _StepDecision(dec.changer[np.asarray(keep_ev, bool)],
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
                v_next = _follow_speeds(veh, dt_s, lc_params, _v_max(cell_params, lc_params), stop_m)
                veh = _advance(replace(veh, speed_mps=0.5 * (veh.speed_mps + v_next)), dt_s, lc_params,
                               end_m, next_speed_mps=v_next)
            else:
                veh = _advance(veh, dt_s, lc_params, end_m)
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
            hit = _match_nearest(anon_prev.keys(), anon_prev.lane, veh.lane[anon_new],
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


__all__ = (
    "LaneChangeEvent", "Vehicles", "LaneChangeRollout", "safe_speed_mps", "lane_change_benefit",
    "update_benefit_memory", "lc2013_memory_update", "secure_gap_m", "lane_change_alpha", "locate_vehicles", "lane_change_step",
    "events_to_lane_change_density", "predict_with_lane_changes", "LaneChangePredictor",
)
