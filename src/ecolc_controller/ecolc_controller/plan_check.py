"""Post-check of an MPC plan against the CAV's own measurements (no rclpy import).

A plan is applied only if, on the steps that will actually be applied before the next
re-plan (``applied_steps``, 2 x 0.5 s by default):

* it came out of the solver converged (or, optionally, feasible after SLSQP's
  iteration limit / line-search stop), in time, finite, and within every constraint
  and bound up to ``constraint_tol``;
* it stays inside the safe set of :mod:`safe_set` behind the *measured* leader: the
  bumper-to-bumper gap stays >= d_min on every applied step even if that leader brakes
  at its maximum right now, and every applied state can still stop (``|a_min|``, the
  discrete stopping distance) d_min behind that leader's worst-case stopping point.
  The MPC carries the same rows as hard constraints, so a converged plan passes; the
  tolerance is the solver's ``constraint_tol``;
* it does not cross the stop line while the known phase at the crossing is not green
  (yellow and unknown count as red), anywhere in the horizon.

Positions are checked in both discretisations in use, the MPC's eqxstate
``x' = x + v dt`` and SUMO's Euler ``x' = x + v' dt``; the further-ahead one counts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

from ecolc_model.ego import EgoState

from ecolc_model.signal import GREEN, SpatInfo
from .mpc_types import MpcResult
from .safe_set import SafeSetParams, plan_in_safe_set

__all__ = ["PlanCheckParams", "PlanCheck", "check_plan", "signal_crossing",
           "front_positions"]

_CONVERGED_ENOUGH = (8, 9)  # SLSQP: positive directional derivative, iteration limit


@dataclass(frozen=True)
class PlanCheckParams:
    applied_steps: int = 2
    safe_set: SafeSetParams = SafeSetParams()
    solve_timeout_s: float = 0.5
    constraint_tol: float = 1e-3
    accept_unconverged: bool = True
    check_safe_state: bool = True


@dataclass(frozen=True)
class PlanCheck:
    ok: bool
    reason: str = ""
    min_gap_m: float = math.inf  # worst-case gap to the measured leader, applied steps
    cause: str = ""  # machine-readable class of ``reason`` (empty when ok)


def sumo_positions(times_s: np.ndarray, positions_m: np.ndarray,
                   speeds_mps: np.ndarray) -> np.ndarray:
    """The plan's positions k = 0..N in SUMO's discretisation, x' = x + v' dt."""
    dt = np.diff(times_s)
    return positions_m[0] + np.concatenate(([0.0], np.cumsum(speeds_mps[1:] * dt)))


def front_positions(result: MpcResult) -> np.ndarray:
    """Per step k = 0..N, the further ahead of the two discretisations."""
    return np.maximum(result.positions_m,
                      sumo_positions(result.times_s, result.positions_m, result.speeds_mps))


def _solver_ok(result: MpcResult, p: PlanCheckParams) -> Optional[str]:
    if result is None:
        return "no plan"
    if not result.success:
        if not (p.accept_unconverged and result.status in _CONVERGED_ENOUGH):
            return f"solver failed ({result.status}: {result.message})"
    if not math.isfinite(result.solve_time_s) or result.solve_time_s > p.solve_timeout_s:
        return f"solve too slow ({result.solve_time_s:.3f} s > {p.solve_timeout_s:.3f} s)"
    if not (np.all(np.isfinite(result.accels_mps2)) and np.all(np.isfinite(result.speeds_mps))
            and np.all(np.isfinite(result.positions_m))):
        return "plan not finite"
    if not math.isfinite(result.max_violation) or result.max_violation > p.constraint_tol:
        return f"plan infeasible (violation {result.max_violation:.3g})"
    return None


def _leader_check(result: MpcResult, ego: EgoState, p: PlanCheckParams):
    """(reason or None, cause, min worst-case gap) against the measured leader."""
    if not ego.has_leader:
        return None, "", math.inf
    if not ego.leader_is_finite():
        return "measured leader not finite", "leader_invalid", -math.inf
    n_ap = max(1, min(p.applied_steps, result.accels_mps2.size))
    x = front_positions(result)
    tau = result.times_s[1:n_ap + 1] - result.times_s[0]
    adv = x[1:n_ap + 1] - x[0]
    ss = p.safe_set
    min_gap, min_room = plan_in_safe_set(ego.gap_m, ego.leader_speed_mps, tau, adv,
                                         result.speeds_mps[1:n_ap + 1], ss)
    tol = p.constraint_tol
    if min_gap < ss.gap_min_m - tol:
        return (f"gap to measured leader {min_gap:.2f} m < {ss.gap_min_m:.2f} m "
                "on an applied step (leader braking hard)"), "leader_gap", min_gap
    if p.check_safe_state and min_room < -tol:
        return (f"unsafe state on the applied steps (stopping room "
                f"{min_room + ss.gap_min_m:.2f} m < {ss.gap_min_m:.2f} m)"), "stopping_room", min_gap
    return None, "", min_gap


def _crossing_time(x: np.ndarray, t: np.ndarray, line: float) -> Optional[float]:
    idx = np.nonzero(x > line)[0]
    if idx.size == 0:
        return None
    k = int(idx[0])
    if k == 0:
        return None  # already past the line
    frac = (line - x[k - 1]) / max(x[k] - x[k - 1], 1e-9)
    return float(t[k - 1] + frac * (t[k] - t[k - 1]))


def _red_crossing(times_s: np.ndarray, positions_m: np.ndarray, speeds_mps: np.ndarray,
                  spat: SpatInfo) -> Optional[Tuple[float, str]]:
    """(time, phase) of a crossing of the stop line on a phase that is not green, in
    either discretisation, or None."""
    line = spat.stop_line_m
    for x in (positions_m, sumo_positions(times_s, positions_m, speeds_mps)):
        t_cross = _crossing_time(x, times_s, line)
        if t_cross is None:
            continue
        state = spat.state_at(t_cross)
        if state != GREEN:
            return t_cross, state or "unknown"
    return None


def signal_crossing(accels_mps2: np.ndarray, t0_s: float, x0_m: float, v0_mps: float,
                    dt_s: float, spat: Optional[SpatInfo]) -> Optional[float]:
    """When the acceleration sequence, rolled out from (x0, v0) in the plan's model
    (eqdynamcisspd, eqxstate; speed kept >= 0), crosses the stop line on a phase that is
    not green; None when it does not (or there is no valid SPaT)."""
    if spat is None or not spat.is_valid():
        return None
    a = np.asarray(accels_mps2, dtype=float)
    v = np.maximum(v0_mps + dt_s * np.concatenate(([0.0], np.cumsum(a))), 0.0)
    x = x0_m + dt_s * np.concatenate(([0.0], np.cumsum(v[:-1])))
    hit = _red_crossing(t0_s + dt_s * np.arange(a.size + 1), x, v, spat)
    return None if hit is None else hit[0]


def _signal_check(result: MpcResult, spat: Optional[SpatInfo]) -> Optional[str]:
    if spat is None or not spat.is_valid():
        return None
    hit = _red_crossing(result.times_s, result.positions_m, result.speeds_mps, spat)
    if hit is None:
        return None
    return f"plan crosses the stop line at t={hit[0]:.2f} s on {hit[1]}"


def check_plan(result: Optional[MpcResult], ego: EgoState,
               spat: Optional[SpatInfo] = None,
               p: PlanCheckParams = PlanCheckParams()) -> PlanCheck:
    """Accept or reject a plan (module docstring); never raises on NaN."""
    try:
        why = _solver_ok(result, p)
        if why:
            return PlanCheck(False, why, cause="solver")
        if not ego.is_finite():
            return PlanCheck(False, "ego state not finite", cause="ego_invalid")
        why, cause, min_gap = _leader_check(result, ego, p)
        if why:
            return PlanCheck(False, why, min_gap, cause)
        why = _signal_check(result, spat)
        if why:
            return PlanCheck(False, why, min_gap, "red_crossing")
        return PlanCheck(True, "", min_gap)
    except Exception as exc:  # defensive: a malformed result must not stop the car
        return PlanCheck(False, f"plan check error: {exc}", cause="error")
