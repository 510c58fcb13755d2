"""The static road layout the vehicle side knows (no rclpy): which lane ends where.

A lane *ends* at ``end_m`` (a lane drop, the end of an on-ramp's merge lane): from there
to the corridor's end nobody drives in it. The layout is map data, like the stop line: the
predictor gets it as the ROS parameter ``road.lane_ends`` (items ``"<lane>:<end_m>"``, e.g.
``["0:350.0"]``; the empty default means no lane ends, the paper's world), the evaluation
runner derives it from the scenario (``ecolc_system.run_graph.road_lane_end_items``).

What the layout means for the traffic model (docs/method.md, "Lanes that end"):

* cells: a cell whose upstream edge lies at or past a lane's end is *closed*
  (:meth:`RoadLayout.closed_cells`): it receives nothing in eq. (eqmodifyrho) and holds
  no vehicles; the lane's last open cell is treated as a stop line that is always red
  (the speed cap of eq. eqVe's red-light treatment, :meth:`RoadLayout.end_speed_cap_mps`);
* lane changes: none into a lane that ends within the lookahead ahead of the vehicle,
  and a mandatory change out of an ending lane (:mod:`ecolc_model.lane_change_mandatory`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Optional, Tuple

import numpy as np


@dataclass(frozen=True)
class LaneEnd:
    """Lane ``lane`` (0 = rightmost) ends at ``end_m`` [m along the corridor]."""

    lane: int
    end_m: float

    def item(self) -> str:
        """The parameter item ``"<lane>:<end_m>"``."""
        return f"{self.lane}:{self.end_m!r}"


@dataclass(frozen=True)
class RoadLayout:
    """The lanes that end (at most one end per lane; none: the paper's world)."""

    lane_ends: Tuple[LaneEnd, ...] = ()

    def __post_init__(self) -> None:
        lanes = [e.lane for e in self.lane_ends]
        if len(set(lanes)) != len(lanes):
            raise ValueError("road.lane_ends: a lane may end only once")
        for e in self.lane_ends:
            if e.lane < 0 or not math.isfinite(e.end_m):
                raise ValueError(f"road.lane_ends: lane {e.lane} at {e.end_m}: the lane must be >= 0 "
                                 "and the end a finite position")
        object.__setattr__(self, "lane_ends", tuple(sorted(self.lane_ends, key=lambda e: e.lane)))

    @property
    def empty(self) -> bool:
        return not self.lane_ends

    @staticmethod
    def from_items(items: Iterable[str]) -> "RoadLayout":
        """Parse ``"<lane>:<end_m>"`` items (empty strings are ignored, so the ROS default
        ``[""]`` is no lane end). Raises ValueError naming the bad item."""
        ends = []
        for item in items:
            text = str(item).strip()
            if not text:
                continue
            lane_s, sep, end_s = text.partition(":")
            try:
                if not sep:
                    raise ValueError
                ends.append(LaneEnd(int(lane_s), float(end_s)))
            except ValueError:
                raise ValueError(f"road.lane_ends: {text!r} is not '<lane>:<end_m>' "
                                 "(e.g. '0:350.0')") from None
        return RoadLayout(tuple(ends))

    def items(self) -> list:
        """The ROS parameter value (``[""]`` for no lane end: ROS needs a typed array)."""
        return [e.item() for e in self.lane_ends] or [""]

    def end_m(self, lane: int) -> float:
        """Where ``lane`` ends [m]; +inf when it does not."""
        for e in self.lane_ends:
            if e.lane == lane:
                return e.end_m
        return math.inf

    def lane_end_m(self, n_lanes: int) -> np.ndarray:
        """End of each lane ``0..n_lanes-1`` [m] (+inf: the lane does not end)."""
        return np.array([self.end_m(lane) for lane in range(n_lanes)], dtype=float)

    def closed_cells(self, n_lanes: int, n_cells: int, origin_m: float, cell_length_m: float) -> np.ndarray:
        """``(n_lanes, n_cells)`` bool: the cell's upstream edge lies at or past its lane's
        end (the cell holding the end stays open: vehicles wait there)."""
        starts = origin_m + cell_length_m * np.arange(n_cells, dtype=float)
        ends = self.lane_end_m(n_lanes)
        return starts[None, :] >= ends[:, None] - 1e-9

    def end_speed_cap_mps(self, n_lanes: int, n_cells: int, origin_m: float, cell_length_m: float,
                          v0_mps: float, ramp_cells: int) -> np.ndarray:
        """``(n_lanes, n_cells)`` cap on V_e [m/s]: the red-light ramp of eq. (eqVe)
        (``v0 k / N``, k cells upstream of the lane's last open cell, N = ``ramp_cells``)
        before each lane's end, ``v0`` elsewhere (a lane end is a stop line that is
        always red)."""
        cap = np.full((n_lanes, n_cells), float(v0_mps))
        closed = self.closed_cells(n_lanes, n_cells, origin_m, cell_length_m)
        for lane in range(n_lanes):
            if not closed[lane].any():
                continue
            last_open = int(np.argmax(closed[lane])) - 1
            for k in range(int(ramp_cells)):
                j = last_open - k
                if 0 <= j < n_cells:
                    cap[lane, j] = v0_mps * k / ramp_cells
        return cap

    def open_target(self, lane: int, n_lanes: int) -> Optional[int]:
        """The adjacent lane a vehicle in the ending ``lane`` must change into: the
        neighbour that continues farthest past this lane's end (the right one on a tie),
        None when neither does (or the lane does not end)."""
        end = self.end_m(lane)
        if not math.isfinite(end):
            return None
        best, best_end = None, end
        for target in (lane - 1, lane + 1):
            if 0 <= target < n_lanes and self.end_m(target) > best_end + 1e-9:
                best, best_end = target, self.end_m(target)
        return best


__all__ = ("LaneEnd", "RoadLayout")
