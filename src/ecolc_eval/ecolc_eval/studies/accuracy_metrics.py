"""Pure helpers of the accuracy measurement (:mod:`ecolc_eval.studies.accuracy`): ground truth on the
cell grid, RMSE accumulators, true lane changes and the matching of predicted lane
changes to them. No SUMO, no rclpy: everything takes plain records.

Conventions (those of the estimator, docs/architecture.md): positions are front bumpers in
metres along the corridor, cell ``j`` covers ``[origin + j dx, origin + (j+1) dx)``,
lanes are SUMO indices.

* Truth density of a cell = the number of vehicles whose front bumper lies in it
  (veh/cell; the paper's Table tablestateperf unit). The estimate's veh/m times
  ``dx`` is compared with it.
* Truth speed of a cell = the mean speed of those vehicles; cells without a
  vehicle have no truth speed and are left out of the speed RMSE.
* RMSE, paper section "Traffic prediction accuracy evaluation":
  ``sqrt(1/N sum (x_i - x_hat_i)^2)`` over the N (time, lane, cell) samples selected.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Dict, Iterable, List, Sequence, Tuple

import numpy as np

from ecolc_model.lane_change_truth import TrueLaneChange


# ----------------------------------------------------------------------------- truth on cells

def truth_on_cells(lanes: Sequence[int], positions_m: Sequence[float], speeds_mps: Sequence[float],
                   n_lanes: int, n_cells: int, cell_length_m: float,
                   origin_m: float = 0.0) -> Tuple[np.ndarray, np.ndarray]:
    """(count, mean speed) per (lane, cell), each ``(n_lanes, n_cells)``.

    ``count`` is vehicles per cell (front bumper in the cell); ``mean speed`` is NaN
    in cells without a vehicle. Vehicles outside the grid or in other lanes are
    ignored.
    """
    lane = np.asarray(lanes, dtype=np.int64)
    pos = np.asarray(positions_m, dtype=float)
    spd = np.asarray(speeds_mps, dtype=float)
    j = np.floor((pos - origin_m) / cell_length_m).astype(np.int64)
    ok = (lane >= 0) & (lane < n_lanes) & (j >= 0) & (j < n_cells)
    flat = lane[ok] * n_cells + j[ok]
    size = n_lanes * n_cells
    count = np.bincount(flat, minlength=size).astype(float).reshape(n_lanes, n_cells)
    speed_sum = np.bincount(flat, weights=spd[ok], minlength=size).reshape(n_lanes, n_cells)
    mean_speed = np.divide(speed_sum, count, out=np.full((n_lanes, n_cells), np.nan), where=count > 0)
    return count, mean_speed


# ----------------------------------------------------------------------------- RMSE

@dataclass
class SquaredError:
    """Running sum of squared errors: ``add`` selected samples, read ``rmse``."""

    sum_sq: float = 0.0
    n: int = 0

    def add(self, predicted, truth, mask=None) -> None:
        """Add ``(predicted - truth)^2`` over ``mask`` (default: all finite truths)."""
        p = np.asarray(predicted, dtype=float)
        t = np.asarray(truth, dtype=float)
        sel = np.isfinite(t) & np.isfinite(p)
        if mask is not None:
            sel &= np.asarray(mask, dtype=bool)
        d = p[sel] - t[sel]
        self.sum_sq += float(np.dot(d, d))
        self.n += int(d.size)

    def merge(self, other: "SquaredError") -> None:
        self.sum_sq += other.sum_sq
        self.n += other.n

    @property
    def rmse(self) -> float:
        """Root mean square error, NaN with no sample."""
        return math.sqrt(self.sum_sq / self.n) if self.n else math.nan


def mean_population_std(values: Iterable[float]) -> Dict[str, float]:
    """Mean and (population) standard deviation of the finite values, with their count."""
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    if v.size == 0:
        return {"mean": math.nan, "std": math.nan, "n": 0}
    return {"mean": float(v.mean()), "std": float(v.std()), "n": int(v.size)}


def improvement_pct(baseline: float, method: float) -> float:
    """Relative error reduction of ``method`` against ``baseline`` in % (the paper's
    "% improvement": positive = smaller error)."""
    if not (math.isfinite(baseline) and math.isfinite(method)) or baseline == 0.0:
        return math.nan
    return 100.0 * (baseline - method) / baseline


# ----------------------------------------------------------------------------- true lane changes

class LaneChangeDetector:
    """Turns the per-step truth into lane-change events (lane index differs from the
    previous step's)."""

    def __init__(self, step_s: float) -> None:
        self.step_s = float(step_s)
        self._lane: Dict[str, int] = {}

    def observe(self, t_s: float, vehicles: Iterable) -> List[TrueLaneChange]:
        """Lane changes of the step ending at ``t_s``; ``vehicles`` have ``vehicle_id``,
        ``lane``, ``position_m``, ``speed_mps``."""
        out: List[TrueLaneChange] = []
        now: Dict[str, int] = {}
        for v in vehicles:
            now[v.vehicle_id] = v.lane
            before = self._lane.get(v.vehicle_id)
            if before is not None and before != v.lane:
                out.append(TrueLaneChange(t_s - 0.5 * self.step_s, float(v.position_m), int(before),
                                          int(v.lane), float(v.speed_mps), str(v.vehicle_id)))
        self._lane = now
        return out


def lane_change_cells(events: Sequence, t0_s: float, n_steps: int, dt_s: float, n_lanes: int,
                      n_cells: int, cell_length_m: float, origin_m: float = 0.0,
                      next_step_only: bool = False) -> np.ndarray:
    """Mask ``(n_steps, n_lanes, n_cells)`` of the "cells with a lane change" of one
    prediction from ``t0_s``: for every event in ``[t0, t0 + n_steps dt)``, acting in
    step ``k_e = floor((t - t0)/dt)``, the cell of its position in both its source
    and its target lane, at the predicted states ``k >= k_e`` (the state after the
    step in which it happened, index ``k`` = time ``t0 + (k+1) dt``), or only at
    ``k = k_e`` with ``next_step_only``."""
    mask = np.zeros((n_steps, n_lanes, n_cells), bool)
    for ev in events:
        k_e = int(math.floor((ev.time_s - t0_s) / dt_s + 1e-9))
        j = int(math.floor((ev.position_m - origin_m) / cell_length_m))
        if not (0 <= k_e < n_steps and 0 <= j < n_cells):
            continue
        ks = slice(k_e, k_e + 1) if next_step_only else slice(k_e, n_steps)
        for lane in (ev.from_lane, ev.to_lane):
            if 0 <= lane < n_lanes:
                mask[ks, lane, j] = True
    return mask


# ----------------------------------------------------------------------------- LC matching

@dataclass(frozen=True)
class PredictedLaneChange:
    """A lane change predicted by a call made at ``made_at_s`` for ``time_s``."""

    made_at_s: float
    time_s: float
    position_m: float
    from_lane: int
    to_lane: int


@dataclass(frozen=True)
class MatchTolerance:
    """A predicted event matches a true lane change of the same direction when its
    cell is within ``cells`` cells and its time within ``time_s`` seconds."""

    cells: int = 1
    time_s: float = 2.0
    cell_length_m: float = 15.0
    origin_m: float = 0.0

    def cell(self, x_m: float) -> int:
        return int(math.floor((x_m - self.origin_m) / self.cell_length_m))


@dataclass
class MatchResult:
    """Precision / recall / timing of predicted against true lane changes.

    * ``precision`` = predicted events that match a true lane change / all predicted
      events (every call's events count: an LC predicted by five successive calls
      gives five events);
    * ``recall`` = true lane changes matched by an event of a call made no later than
      the lane change (predicted in advance) / all true lane changes;
      ``recall_any`` drops the "in advance" condition;
    * ``timing_error_s`` = predicted minus true time over matched events (the closest
      true lane change in time for each), mean and mean absolute;
    * ``lead_time_s`` = true time minus the time of the earliest call that predicted
      it in advance, per recalled lane change.
    """

    n_predicted: int = 0
    n_true: int = 0
    n_matched_predicted: int = 0
    n_recalled: int = 0
    n_recalled_any: int = 0
    timing_errors_s: List[float] = field(default_factory=list)
    lead_times_s: List[float] = field(default_factory=list)

    def merge(self, other: "MatchResult") -> None:
        self.n_predicted += other.n_predicted
        self.n_true += other.n_true
        self.n_matched_predicted += other.n_matched_predicted
        self.n_recalled += other.n_recalled
        self.n_recalled_any += other.n_recalled_any
        self.timing_errors_s.extend(other.timing_errors_s)
        self.lead_times_s.extend(other.lead_times_s)

    @property
    def precision(self) -> float:
        return self.n_matched_predicted / self.n_predicted if self.n_predicted else math.nan

    @property
    def recall(self) -> float:
        return self.n_recalled / self.n_true if self.n_true else math.nan

    @property
    def recall_any(self) -> float:
        return self.n_recalled_any / self.n_true if self.n_true else math.nan

    def summary(self) -> Dict[str, float]:
        te = np.asarray(self.timing_errors_s, float)
        lt = np.asarray(self.lead_times_s, float)
        p, r = self.precision, self.recall
        f1 = 2 * p * r / (p + r) if (math.isfinite(p) and math.isfinite(r) and p + r > 0) else math.nan
        return {
            "n_predicted": self.n_predicted, "n_true": self.n_true,
            "n_matched_predicted": self.n_matched_predicted, "n_recalled": self.n_recalled,
            "precision": p, "recall": r, "recall_any": self.recall_any, "f1": f1,
            "timing_error_s_mean": float(te.mean()) if te.size else math.nan,
            "timing_error_s_mean_abs": float(np.abs(te).mean()) if te.size else math.nan,
            "lead_time_s_median": float(np.median(lt)) if lt.size else math.nan,
        }


def match_lane_changes(predicted: Sequence[PredictedLaneChange], true: Sequence[TrueLaneChange],
                       tol: MatchTolerance = MatchTolerance()) -> MatchResult:
    """Match predicted lane changes to true ones (see :class:`MatchResult`)."""
    res = MatchResult(n_predicted=len(predicted), n_true=len(true))
    by_dir: Dict[Tuple[int, int], List[int]] = {}
    for i, ev in enumerate(true):
        by_dir.setdefault((ev.from_lane, ev.to_lane), []).append(i)
    recalled_lead: Dict[int, float] = {}
    recalled_any = set()
    for pe in predicted:
        best, best_dt = -1, math.inf
        pc = tol.cell(pe.position_m)
        for i in by_dir.get((pe.from_lane, pe.to_lane), ()):
            te = true[i]
            dt = pe.time_s - te.time_s
            if abs(dt) <= tol.time_s + 1e-9 and abs(tol.cell(te.position_m) - pc) <= tol.cells:
                if abs(dt) < abs(best_dt):
                    best, best_dt = i, dt
                recalled_any.add(i)
                if pe.made_at_s <= te.time_s + 1e-9:
                    lead = te.time_s - pe.made_at_s
                    recalled_lead[i] = max(recalled_lead.get(i, -math.inf), lead)
        if best >= 0:
            res.n_matched_predicted += 1
            res.timing_errors_s.append(best_dt)
    res.n_recalled = len(recalled_lead)
    res.n_recalled_any = len(recalled_any)
    res.lead_times_s = [recalled_lead[i] for i in sorted(recalled_lead)]
    return res


def signal_red_intervals(green_s: float, yellow_s: float, red_s: float, offset_s: float,
                         t_end_s: float) -> Tuple[Tuple[float, float], ...]:
    """Red intervals (yellow counts as red, docs/method.md) ``[start, end)`` of a fixed-time
    green -> yellow -> red plan up to ``t_end_s``; the plan is at its start at
    ``t = -offset_s`` (SUMO's tlLogic offset)."""
    cycle = green_s + yellow_s + red_s
    out = []
    k = int(math.floor((0.0 + offset_s) / cycle)) - 1
    while True:
        start = -offset_s + k * cycle + green_s
        if start >= t_end_s:
            break
        end = start + yellow_s + red_s
        if end > 0.0:
            out.append((start, end))
        k += 1
    return tuple(out)
