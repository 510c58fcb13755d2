"""Fallback safe law of the CAV (no rclpy import).

Used whenever the MPC plan cannot be trusted (solver failure, timeout, infeasible or
unsafe plan, missing or stale inputs).  It only needs the CAV's own measurements: its
speed, the gap and speed of the measured leader, and the distance to the stop line with
the current signal state.  The law is::

    a = clip( min(a_IDM(leader), a_IDM(line), a_safe(leader), a_safe(line)),
              a_min, a_max )                then  0 <= v + a dt <= v0

* ``a_IDM`` is the Intelligent Driver Model (Treiber et al. 2000) with the MPC's
  spacing parameters: desired speed v0 = 15 m/s, acceleration exponent 4,
  s0 = d_min = 2.5 m, time headway T = h_min = 1.5 s, a = a_max = 2.6 m/s^2,
  comfortable deceleration b = 2 m/s^2.  Its free-road term is <= 0 at v >= v0, so
  the law never exceeds the limit.
* ``a_safe`` caps the acceleration so that after one step the CAV is still inside the
  safe set of :mod:`safe_set` behind the leader (it can stop d_min behind the leader's
  worst-case stopping point, the leader braking at 4.5 m/s^2, paper table
  ``tableparameters``, from now; both discretisations):
  ``v' <= safe_set.max_safe_speed_after_step(gap, v_l, v)``.
* A red or yellow light (or an unknown state near the line) is a standing obstacle
  ``stop_margin`` before the stop line, but only if the CAV can still stop before it
  with ``|a_min|`` (its discrete stopping distance, ``safe_set.stopping_distance_m``).
  When it cannot (the dilemma zone), the line is ignored and the CAV proceeds.
* The law never accelerates toward such a line, nor toward a leader that stands
  (slower than ``queue_speed_mps``): it may only keep its speed or brake then, so a
  predictor outage in front of a red light and its queue costs no kinetic energy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

from .safe_set import SafeSetParams, max_safe_speed_after_step, stopping_distance_m

__all__ = ["SafeLawParams", "SafeLawOutput", "can_stop_before",
           "safe_acceleration", "safe_law_plan"]

_STOP_STATES = ("red", "yellow", "unknown")


@dataclass(frozen=True)
class SafeLawParams:
    """Constants of the safe law (see the module docstring for the choices)."""

    accel_min_mps2: float = -4.5
    accel_max_mps2: float = 2.6
    speed_max_mps: float = 15.0  # v0
    gap_min_m: float = 2.5  # s0 = d_min
    time_headway_s: float = 1.5  # T = h_min
    comfort_decel_mps2: float = 2.0  # IDM b
    accel_exponent: float = 4.0  # IDM delta
    leader_decel_mps2: float = 4.5  # worst-case leader braking
    stop_margin_m: float = 1.0  # stop this far before the stop line
    queue_speed_mps: float = 2.0  # a leader slower than this stands (a queue)
    dt_s: float = 0.5

    @property
    def ego_decel_mps2(self) -> float:
        return -self.accel_min_mps2

    @property
    def safe_set(self) -> SafeSetParams:
        return SafeSetParams(gap_min_m=self.gap_min_m, leader_decel_mps2=self.leader_decel_mps2,
                             ego_decel_mps2=self.ego_decel_mps2, dt_s=self.dt_s)


@dataclass(frozen=True)
class SafeLawOutput:
    accel_mps2: float
    limiter: str  # which term set the acceleration


def can_stop_before(speed_mps: float, distance_m: float,
                    p: SafeLawParams = SafeLawParams()) -> bool:
    """Can the CAV stop with at most ``|a_min|`` before a point ``distance_m`` ahead?
    (its discrete stopping distance, :func:`safe_set.stopping_distance_m`)."""
    return float(stopping_distance_m(speed_mps, p.safe_set)) <= distance_m + 1e-9


def _safe_speed_accel(gap_m: float, leader_speed_mps: float, v: float, p: SafeLawParams,
                      gap_min_m: float) -> float:
    ss = p.safe_set if gap_min_m == p.gap_min_m else \
        SafeSetParams(gap_min_m, p.leader_decel_mps2, p.ego_decel_mps2, p.dt_s)
    v_max = max_safe_speed_after_step(gap_m, leader_speed_mps, v, ss)
    return (max(v_max, 0.0) - v) / p.dt_s


def _idm(v: float, gap: float, v_lead: float, p: SafeLawParams, s0: float) -> float:
    if gap <= 0.0:
        return p.accel_min_mps2
    ab = math.sqrt(p.accel_max_mps2 * p.comfort_decel_mps2)
    s_star = s0 + max(0.0, v * p.time_headway_s + v * (v - v_lead) / (2.0 * ab))
    ratio = s_star / gap
    return -p.accel_max_mps2 * ratio * ratio   # (not ** 2: it raises OverflowError)


def safe_acceleration(speed_mps: float, leader_gap_m: Optional[float] = None,
                      leader_speed_mps: Optional[float] = None,
                      line_distance_m: Optional[float] = None,
                      line_state: Optional[str] = None,
                      p: SafeLawParams = SafeLawParams()) -> SafeLawOutput:
    """The safe law's acceleration now (module docstring).  Non-finite inputs: a
    non-finite leader gap counts as "leader at zero gap" (full braking), a non-finite
    speed as standstill; a non-finite line distance is ignored."""
    v = speed_mps if math.isfinite(speed_mps) else 0.0
    v = max(v, 0.0)
    dt = p.dt_s
    # v/v0 capped at 10: beyond it the term is far below a_min anyway, and a float
    # power of a corrupt speed (1e300 m/s) would raise OverflowError
    terms = [(p.accel_max_mps2 * (1.0 - min(v / p.speed_max_mps, 10.0) ** p.accel_exponent), "free")]
    if leader_gap_m is not None:
        gap = leader_gap_m if math.isfinite(leader_gap_m) else 0.0
        vl = leader_speed_mps if (leader_speed_mps is not None
                                  and math.isfinite(leader_speed_mps)) else 0.0
        terms.append((terms[0][0] + _idm(v, gap, vl, p, p.gap_min_m), "leader"))
        terms.append((_safe_speed_accel(gap, vl, v, p, p.gap_min_m), "leader_brake_safe"))
        if vl < p.queue_speed_mps:
            terms.append((0.0, "queue_no_accel"))
    if (line_distance_m is not None and math.isfinite(line_distance_m)
            and line_distance_m > 0.0 and (line_state or "unknown") in _STOP_STATES
            and can_stop_before(v, line_distance_m, p)):
        gap = max(line_distance_m - p.stop_margin_m, 0.0)
        terms.append((terms[0][0] + _idm(v, gap, 0.0, p, 0.0), "stop_line"))
        terms.append((_safe_speed_accel(gap, 0.0, v, p, 0.0), "stop_line_brake_safe"))
        terms.append((0.0, "stop_line_no_accel"))
    a, limiter = min(terms, key=lambda t: t[0])
    a = min(max(a, p.accel_min_mps2), p.accel_max_mps2)
    if v + a * dt > p.speed_max_mps:
        # never below a_min: far above v0 (a corrupt speed) the limit wins over v0
        a, limiter = max((p.speed_max_mps - v) / dt, p.accel_min_mps2), "speed_limit"
    if v + a * dt < 0.0:
        a = -v / dt
    return SafeLawOutput(float(a), limiter)


def safe_law_plan(speed_mps: float, n_steps: int, leader_gap_m: Optional[float] = None,
                  leader_speed_mps: Optional[float] = None,
                  line_distance_m: Optional[float] = None, line_state: Optional[str] = None,
                  p: SafeLawParams = SafeLawParams()) -> Tuple[np.ndarray, np.ndarray]:
    """Roll the law out for the planned sequence of a fallback command.

    The leader keeps its speed and the signal its state (a forecast for display and
    warm starts, not a guarantee).  Returns (accels, speeds) with speeds k = 0..n.
    """
    v = max(speed_mps, 0.0) if math.isfinite(speed_mps) else 0.0
    gap, line = leader_gap_m, line_distance_m
    vl = leader_speed_mps if leader_speed_mps is not None else 0.0
    acc, spd = np.zeros(n_steps), np.zeros(n_steps + 1)
    spd[0] = v
    for k in range(n_steps):
        out = safe_acceleration(v, gap, vl, line, line_state, p)
        acc[k] = out.accel_mps2
        v_next = max(v + out.accel_mps2 * p.dt_s, 0.0)
        adv = v_next * p.dt_s
        if gap is not None and math.isfinite(gap):
            gap = gap + (vl if math.isfinite(vl) else 0.0) * p.dt_s - adv
        if line is not None and math.isfinite(line):
            line = line - adv
        v = v_next
        spd[k + 1] = v
    return acc, spd
