"""The vehicle particles of the lane-change model (no rclpy): where the vehicles are, their
neighbours, and how they move over the prediction horizon.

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

:func:`neighbours` finds each particle's leader and follower in its own and the adjacent
lanes and its safe speed behind each (eq. eqsafespeed,
:func:`ecolc_model.lane_change_equations.safe_speed_kernel`); :func:`advance` and
:func:`follow_speeds` move the particles one step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Optional, Sequence

import numpy as np
from numba import njit

from .grid import interp_field
from .lane_change_equations import safe_speed_kernel, safe_speed_mps
from .params import CellModelParams, LaneChangeParams
from .reports import VehicleReport, report_columns

KEY_STRIDE_M = 1.0e6      # sort key = lane * stride + position (corridors < 1000 km)
DIRECTIONS = (-1, +1)     # column 0: towards lane-1 (right), column 1: towards lane+1 (left)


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
        return self.lane * KEY_STRIDE_M + self.position_m

    @staticmethod
    def empty() -> "Vehicles":
        return Vehicles(np.zeros(0, np.int64), np.zeros(0), np.zeros(0), np.zeros(0, object),
                        np.zeros(0, bool), np.zeros((0, 2)))

    @staticmethod
    def concat(parts: Sequence["Vehicles"]) -> "Vehicles":
        return Vehicles(*(np.concatenate([getattr(p, f) for p in parts])
                          for f in ("lane", "position_m", "speed_mps", "vehicle_id",
                                    "measured", "memory", "hold_until_s")))


@dataclass
class StepDecision:
    changer: np.ndarray     # indices (into the sorted vehicles) that change lanes now
    to_lane: np.ndarray


def match_nearest(keys_sorted: np.ndarray, lanes_sorted: np.ndarray, q_lane: np.ndarray,
                   q_pos: np.ndarray, radius_m: np.ndarray) -> np.ndarray:
    """Index (into the sorted arrays) of the nearest same-lane entry within radius, or -1."""
    n = keys_sorted.shape[0]
    if n == 0 or q_lane.shape[0] == 0:
        return np.full(q_lane.shape[0], -1, np.int64)
    qk = q_lane * KEY_STRIDE_M + q_pos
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
    hit = match_nearest(anon.keys(), anon.lane, known.lane, known.position_m, radius)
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


@njit(cache=True)
def neighbours(lane, pos, keys, speed, n_lanes, length_m, leader_range_m, tb, two_b, v_max):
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
                q = target * KEY_STRIDE_M + pos[i]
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
                v_safe[r, i] = safe_speed_kernel(speed[ls], gap[r, i], tb, two_b, v_max)
            else:
                v_safe[r, i] = v_max
    return valid, leader, follower, gap, v_safe


def advance(veh: Vehicles, dt_s: float, lc: LaneChangeParams, end_m: float,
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
        for s, e in segments(starts):
            u[s:e] = np.minimum.accumulate(u[s:e][::-1])[::-1]
        pos = u + rank * lc.vehicle_length_m
    out = replace(veh, position_m=pos)
    if next_speed_mps is not None:
        out = replace(out, speed_mps=np.asarray(next_speed_mps, float))
    inside = pos < end_m
    return out if inside.all() else out.take(np.nonzero(inside)[0])


def follow_speeds(veh: Vehicles, dt_s: float, lc: LaneChangeParams, v_max: float,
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


def segments(starts: np.ndarray):
    idx = list(np.nonzero(starts)[0]) + [starts.shape[0]]
    return zip(idx[:-1], idx[1:])


__all__ = ("KEY_STRIDE_M", "DIRECTIONS", "Vehicles", "StepDecision", "match_nearest", "locate_vehicles", "neighbours",
           "advance", "follow_speeds")
