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
* ``a_safe`` caps the acceleration so that after one step the CAV can still stop
  behind the leader even if the leader brakes at its maximum (4.5 m/s^2, paper table
  ``tableparameters``) right away, keeping at least d_min (a responsibility-sensitive
  "safe state" condition): ``gap' + v_l^2 / (2 b_l) - v'^2 / (2 b_e) >= d_min`` with
  b_e = |a_min| = 4.5 m/s^2.  The CAV's advance over the step is taken both as
  ``v' dt`` (SUMO's Euler update) and ``v dt`` (the MPC's eqxstate); the lower speed
  of the two wins.
* A red or yellow light (or an unknown state near the line) is a standing obstacle
  ``stop_margin`` before the stop line, but only if the CAV can still stop before it
  with ``|a_min|`` (``v^2/(2 b_e) + v dt/2 <= distance``).  When it
  cannot (the dilemma zone), the line is ignored and the CAV proceeds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

__all__ = ["SafeLawParams", "SafeLawOutput", "brake_safe_speed", "can_stop_before",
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
    dt_s: float = 0.5

    @property
    def ego_decel_mps2(self) -> float:
        return -self.accel_min_mps2


@dataclass(frozen=True)
class SafeLawOutput:
    accel_mps2: float
    limiter: str  # which term set the acceleration


def brake_safe_speed(gap_m: float, leader_speed_mps: float, ego_speed_mps: float,
                     p: SafeLawParams = SafeLawParams(), gap_min_m: Optional[float] = None
                     ) -> float:
    """Largest speed after one step that keeps the safe-state condition (see module)."""
    d_min = p.gap_min_m if gap_min_m is None else gap_min_m
    b_e, b_l, dt = p.ego_decel_mps2, p.leader_decel_mps2, p.dt_s
    vl = max(leader_speed_mps, 0.0)
    room = gap_m + vl * vl / (2.0 * b_l) - d_min
    if room <= 0.0:
        return 0.0
    # advance v' dt:  v'^2/(2 b_e) + v' dt <= room
    v_a = -b_e * dt + math.sqrt((b_e * dt) ** 2 + 2.0 * b_e * room)
    # advance v dt:   v'^2/(2 b_e) <= room - v dt
    rest = room - max(ego_speed_mps, 0.0) * dt
    v_b = math.sqrt(2.0 * b_e * rest) if rest > 0.0 else 0.0
    return max(min(v_a, v_b), 0.0)


def can_stop_before(speed_mps: float, distance_m: float,
                    p: SafeLawParams = SafeLawParams()) -> bool:
    """Can the CAV stop with at most ``|a_min|`` before a point ``distance_m`` ahead?

    ``v^2 / (2 b_e) + v dt / 2`` (the half step covers the discrete update)."""
    v = max(speed_mps, 0.0)
    need = v * v / (2.0 * p.ego_decel_mps2) + 0.5 * v * p.dt_s
    return need <= distance_m + 1e-9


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
        terms.append(((brake_safe_speed(gap, vl, v, p) - v) / dt, "leader_brake_safe"))
    if (line_distance_m is not None and math.isfinite(line_distance_m)
            and line_distance_m > 0.0 and (line_state or "unknown") in _STOP_STATES
            and can_stop_before(v, line_distance_m, p)):
        gap = max(line_distance_m - p.stop_margin_m, 0.0)
        terms.append((terms[0][0] + _idm(v, gap, 0.0, p, 0.0), "stop_line"))
        terms.append(((brake_safe_speed(gap, 0.0, v, p, gap_min_m=0.0) - v) / dt,
                      "stop_line_brake_safe"))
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
