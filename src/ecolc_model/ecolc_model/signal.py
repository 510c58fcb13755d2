"""The signal plan of the corridor's signal as the cores see it (no rclpy): one type for
the bridge's SUMO side (:mod:`sumo_bridge.records`), the controller (its MPC, plan check
and supervisor) and the evaluation.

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
    """SPaT of the corridor's signal: stop line and the known phase intervals."""

    stop_line_m: float
    phases: Tuple[PhaseInterval, ...] = ()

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
