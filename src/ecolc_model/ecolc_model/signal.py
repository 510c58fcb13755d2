"""The signal plan of the corridor's signal as the cores see it (no rclpy): one type for
the bridge's SUMO side (:mod:`sumo_bridge.records`), the SPaT message reader
(:func:`ecolc_common.spat_conv.spat_intervals`), the estimator's and predictor's red
periods, the controller (its MPC, plan check and supervisor) and the evaluation.

Times are absolute ROS seconds; the stop line is metres along the corridor.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Tuple

__all__ = ["GREEN", "YELLOW", "RED", "PhaseInterval", "SpatInfo"]

GREEN, YELLOW, RED = "green", "yellow", "red"
_STATES = (GREEN, YELLOW, RED)


@dataclass(frozen=True)
class PhaseInterval:
    """One known interval of the signal plan: state over [start_s, end_s)."""

    state: str
    start_s: float
    end_s: float

    def __post_init__(self) -> None:
        if self.state not in _STATES:
            raise ValueError(f"phase state must be one of {_STATES}, got {self.state!r}")


@dataclass(frozen=True)
class SpatInfo:
    """SPaT of the corridor's signal: stop line, the known phase intervals (time-ordered)
    and the time the plan was sent (``stamp_s``, NaN when not known). No phase known
    counts as red where it matters (the controller's reading of a malformed SPaT)."""

    stop_line_m: float
    phases: Tuple[PhaseInterval, ...] = ()
    stamp_s: float = math.nan

    @property
    def intervals(self) -> Tuple[Tuple[str, float, float], ...]:
        """The phases as ``(state, start_s, end_s)``."""
        return tuple((p.state, p.start_s, p.end_s) for p in self.phases)

    def red_intervals(self) -> Tuple[Tuple[float, float], ...]:
        """[start, end) of red and yellow (yellow counts as red in the traffic model, docs/method.md)."""
        return tuple((p.start_s, p.end_s) for p in self.phases if p.state != GREEN)

    def state_at(self, t_s: float) -> Optional[str]:
        """Phase state at time ``t_s``; None when no known interval covers it."""
        for ph in self.phases:
            if ph.start_s <= t_s < ph.end_s:
                return ph.state
        return None

    def is_valid(self) -> bool:
        """Finite stop line and finite, ordered intervals."""
        if not math.isfinite(self.stop_line_m):
            return False
        return all(math.isfinite(p.start_s) and math.isfinite(p.end_s)
                   and p.end_s >= p.start_s for p in self.phases)
