"""What the controller did, step by step, as the bridge received it (no rclpy import).

Every accepted ``/ego/accel_cmd`` carries the controller's mode (optimal, hold, filtered,
fallback) and, when it is not its plan, a machine-readable cause.  A *safety
intervention* is a run of consecutive commands in mode filtered or fallback; it is
counted once, under the cause of its first command (``engagement``, ``stopping_room``,
``leader_gap``, ``red_crossing``, ``solver``, ``prediction_stale``, ...).  The summary
gets the interventions by cause and the steps per mode.
"""
from __future__ import annotations

from collections import Counter
from typing import Dict

from ecolc_common.command_modes import INTERVENING_MODES, MODE_NAMES

__all__ = ["InterventionLog"]


class InterventionLog:
    """Counts modes and safety interventions over one run."""

    def __init__(self) -> None:
        self.mode_steps: Counter = Counter()
        self.by_cause: Counter = Counter()
        self.steps_by_cause: Counter = Counter()
        self._in_intervention = False

    def observe(self, mode_code: int, cause: str) -> None:
        mode = MODE_NAMES.get(int(mode_code), f"mode_{int(mode_code)}")
        self.mode_steps[mode] += 1
        if mode not in INTERVENING_MODES:
            self._in_intervention = False
            return
        cause = cause or "unspecified"
        self.steps_by_cause[cause] += 1
        if not self._in_intervention:
            self.by_cause[cause] += 1
            self._in_intervention = True

    @property
    def interventions(self) -> int:
        return int(sum(self.by_cause.values()))

    def as_dict(self) -> Dict[str, object]:
        return {"safety_interventions": self.interventions,
                "safety_interventions_by_cause": dict(sorted(self.by_cause.items())),
                "safety_intervention_steps_by_cause": dict(sorted(self.steps_by_cause.items())),
                "controller_mode_steps": dict(sorted(self.mode_steps.items()))}
