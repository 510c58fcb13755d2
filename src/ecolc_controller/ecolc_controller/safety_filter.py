"""Minimal intervention: the least change to a candidate acceleration that keeps the
CAV in its safe set (no rclpy import).

When a plan cannot be applied as it is (it failed the plan check, the solver gave
none, or a held step would leave the safe set), the supervisor does not switch to a
reflex law.  It takes the acceleration it was about to apply, the *candidate* a_c (the first
step of a converged plan the check rejects, the held plan's step after a failed solve
or between re-plans, or 0 at engagement), and lowers it
only as far as the invariant needs, a one-dimensional safety filter in the spirit of a
control barrier function::

    a = min(a_c, a_leader, a_line),         a_min <= a <= a_max,  0 <= v + a dt <= v0

* ``a_leader = (v'_max - v) / dt``, with v'_max the largest speed after one step that
  keeps the CAV in the safe set behind its measured leader
  (:func:`ecolc_controller.safe_set.max_safe_speed_after_step`);
* ``a_line``, only when the candidate would cross the stop line while the phase is not
  green: the least constant deceleration that stops the CAV ``stop_margin_m`` before
  the line in the plan's discrete model, ``b = v^2 / (2 (d - v dt / 2))``.

If a_leader or a_line is below a_min, nothing milder than the full safe law is safe
(a hard cut-in, a red light inside braking distance): :attr:`FilterOutput.restorable`
is False and the supervisor applies :mod:`safe_law`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

from .safe_law import SafeLawParams
from .safe_set import max_safe_speed_after_step

__all__ = ["FilterOutput", "line_stop_accel_mps2", "filter_acceleration"]


@dataclass(frozen=True)
class FilterOutput:
    accel_mps2: float
    limiter: str  # "" (candidate kept), "leader", "stop_line" or "speed_limit"
    restorable: bool  # False: no acceleration >= a_min keeps the safe set
    line_accel_mps2: Optional[float] = None  # a_line when a line was given, else None

    @property
    def limited(self) -> bool:
        return self.limiter not in ("", "speed_limit")


def line_stop_accel_mps2(speed_mps: float, distance_m: float, p: SafeLawParams = SafeLawParams()
                         ) -> float:
    """The constant acceleration (<= 0) that stops the CAV ``stop_margin_m`` before a line
    ``distance_m`` ahead in the discrete model (``-inf`` when the room is gone)."""
    v = max(speed_mps, 0.0)
    room = distance_m - p.stop_margin_m - 0.5 * v * p.dt_s
    if v <= 0.0:
        return 0.0
    if room <= 0.0:
        return -math.inf
    return -v * v / (2.0 * room)


def filter_acceleration(candidate_mps2: float, speed_mps: float,
                        leader_gap_m: Optional[float] = None,
                        leader_speed_mps: Optional[float] = None,
                        line_distance_m: Optional[float] = None,
                        p: SafeLawParams = SafeLawParams(),
                        tolerance_m: float = 0.0) -> FilterOutput:
    """The filtered acceleration (module docstring).  ``line_distance_m`` is given only
    when the candidate would cross the line on a phase that is not green.
    ``tolerance_m`` is the plan check's tolerance on the safe set (the solver's): a held
    step of a plan that sits on the set's boundary is not lowered for round-off."""
    v = max(speed_mps, 0.0) if math.isfinite(speed_mps) else 0.0
    a_c = candidate_mps2 if math.isfinite(candidate_mps2) else 0.0
    a, limiter = min(max(a_c, p.accel_min_mps2), p.accel_max_mps2), ""
    if leader_gap_m is not None:
        if not (math.isfinite(leader_gap_m) and leader_speed_mps is not None
                and math.isfinite(leader_speed_mps)):
            return FilterOutput(p.accel_min_mps2, "leader", False)
        v_max = max_safe_speed_after_step(leader_gap_m + max(tolerance_m, 0.0), leader_speed_mps,
                                          v, p.safe_set)
        a_leader = (v_max - v) / p.dt_s
        if a_leader < p.accel_min_mps2:
            return FilterOutput(p.accel_min_mps2, "leader", False)
        if a_leader < a:
            a, limiter = a_leader, "leader"
    a_line = None
    if line_distance_m is not None and math.isfinite(line_distance_m):
        a_line = line_stop_accel_mps2(v, line_distance_m, p)
        if a_line < p.accel_min_mps2:
            return FilterOutput(p.accel_min_mps2, "stop_line", False, a_line)
        if a_line < a:
            a, limiter = a_line, "stop_line"
    if v + a * p.dt_s > p.speed_max_mps:
        a, limiter = max((p.speed_max_mps - v) / p.dt_s, p.accel_min_mps2), limiter or "speed_limit"
    if v + a * p.dt_s < 0.0:
        a = -v / p.dt_s
    return FilterOutput(float(a), limiter, True, a_line)
