"""Inputs the predictor node keeps between cycles (no rclpy): the V2V array of the current
step, merged by vehicle id, and the oracle's true future lane changes.

* :func:`merge_v2v`: a second array of the bound source with the stamp of the one in
  hand is merged into it by vehicle id (newest report wins, on equal stamps the second
  array's; ``v2v_arrays_merged``); an array of another stamp replaces it;
* :class:`FutureLaneChanges` (evaluation only, the eco-oracle): the true lane changes
  the bridge publishes on ``/eval/future_lane_changes`` for each step, kept by stamp
  (to the millisecond) for :data:`FutureLaneChanges.KEEP_MS`; a cycle whose step has
  none uses no lane changes at all and says so (``oracle_future_missing``).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence, Tuple

from ecolc_common.source_gate import merge_by_key
from ecolc_model.lane_change import LaneChangeEvent
from ecolc_model.reports import V2VReport


@dataclass(frozen=True)
class V2VInput:
    """One step's V2V array: its stamp and its reports (each with its own stamp)."""
    stamp_s: float
    reports: Tuple[V2VReport, ...] = ()


def merge_v2v(held: Optional[V2VInput], new: V2VInput) -> Tuple[V2VInput, bool]:
    """The array to keep after ``new`` arrived, and whether it was merged into ``held``."""
    if held is None or held.stamp_s != new.stamp_s:
        return new, False
    merged = merge_by_key(held.reports, new.reports, lambda r: r.vehicle_id, lambda r: r.stamp_s)
    return V2VInput(new.stamp_s, tuple(merged)), True


class FutureLaneChanges:
    """The oracle's true future lane changes by step (module docstring)."""

    #: steps kept before the newest [ms]
    KEEP_MS = 5000

    def __init__(self) -> None:
        self._by_ms: Dict[int, List[LaneChangeEvent]] = {}

    def add(self, stamp_s: float, events: Sequence[LaneChangeEvent]) -> None:
        key = round(stamp_s * 1e3)
        self._by_ms = {k: v for k, v in self._by_ms.items() if k >= key - self.KEEP_MS}
        self._by_ms[key] = list(events)

    def at(self, t_s: float) -> Tuple[List[LaneChangeEvent], bool]:
        """(the lane changes of the step at ``t_s``, True if none came for it: then ``[]``)."""
        events = self._by_ms.get(round(t_s * 1e3))
        return ([], True) if events is None else (events, False)
