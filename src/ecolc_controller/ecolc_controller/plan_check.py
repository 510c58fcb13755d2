"""Post-check of an MPC plan against the CAV's own measurements (no rclpy import).

A plan is applied only if, on the steps that will actually be applied before the next
re-plan (``applied_steps``, 2 x 0.5 s by default):

* it came out of the solver converged (or, optionally, feasible after SLSQP's
  iteration limit / line-search stop), in time, finite, and within every constraint
  and bound up to ``constraint_tol``;
* the bumper-to-bumper gap to the *measured* leader stays >= d_min on every applied
  step even if that leader brakes at its maximum right now, and at the end of the
  applied steps the CAV is still in a safe state (it can stop behind the leader's
  worst-case stopping point with ``|a_min|``, keeping d_min);
* it does not cross the stop line while the known phase at the crossing is not green
  (yellow and unknown count as red), anywhere in the horizon.

Positions are checked in both discretisations in use, the MPC's eqxstate
``x' = x + v dt`` and SUMO's Euler ``x' = x + v' dt``; the further-ahead one counts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from ecolc_model.ego import EgoState

from ecolc_model.signal import GREEN, SpatInfo
from .mpc_types import MpcResult

__all__ = ["PlanCheckParams", "PlanCheck", "check_plan",
           "front_positions"]

_CONVERGED_ENOUGH = (8, 9)  # SLSQP: positive directional derivative, iteration limit


@dataclass(frozen=True)
class PlanCheckParams:
    applied_steps: int = 2
    gap_min_m: float = 2.5  # d_min
    leader_decel_mps2: float = 4.5
    ego_decel_mps2: float = 4.5
    solve_timeout_s: float = 0.5
    constraint_tol: float = 1e-3
    accept_unconverged: bool = True
    check_safe_state: bool = True


@dataclass(frozen=True)
class PlanCheck:
    ok: bool
    reason: str = ""
    min_gap_m: float = math.inf  # worst-case gap to the measured leader, applied steps


def front_positions(result: MpcResult) -> np.ndarray:
    """Per step k = 0..N, the further ahead of the two discretisations."""
    x_mpc = result.positions_m
    dt = np.diff(result.times_s)
    x_sumo = x_mpc[0] + np.concatenate(([0.0], np.cumsum(result.speeds_mps[1:] * dt)))
    return np.maximum(x_mpc, x_sumo)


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
    """(reason or None, min worst-case gap) against the measured leader."""
    if not ego.has_leader:
        return None, math.inf
    if not ego.leader_is_finite():
        return "measured leader not finite", -math.inf
    n_ap = max(1, min(p.applied_steps, result.accels_mps2.size))
    x = front_positions(result)
    tau = result.times_s[1:n_ap + 1] - result.times_s[0]
    adv = x[1:n_ap + 1] - x[0]
    vl, bl = max(ego.leader_speed_mps, 0.0), p.leader_decel_mps2
    t_stop = vl / bl
    tau_c = np.minimum(tau, t_stop)
    lead_adv = vl * tau_c - 0.5 * bl * tau_c ** 2
    gaps = ego.gap_m + lead_adv - adv
    min_gap = float(np.min(gaps))
    if min_gap < p.gap_min_m - 1e-6:
        return (f"gap to measured leader {min_gap:.2f} m < {p.gap_min_m:.2f} m "
                "on an applied step (leader braking hard)"), min_gap
    if p.check_safe_state:
        v_end = result.speeds_mps[n_ap]
        room = (ego.gap_m + vl * vl / (2.0 * bl) - adv[-1]
                - v_end * v_end / (2.0 * p.ego_decel_mps2))
        if room < p.gap_min_m - 1e-6:
            return (f"unsafe state after the applied steps (stopping room {room:.2f} m "
                    f"< {p.gap_min_m:.2f} m)"), min_gap
    return None, min_gap


def _crossing_time(x: np.ndarray, t: np.ndarray, line: float) -> Optional[float]:
    idx = np.nonzero(x > line)[0]
    if idx.size == 0:
        return None
    k = int(idx[0])
    if k == 0:
        return None  # already past the line
    frac = (line - x[k - 1]) / max(x[k] - x[k - 1], 1e-9)
    return float(t[k - 1] + frac * (t[k] - t[k - 1]))


def _signal_check(result: MpcResult, spat: Optional[SpatInfo]) -> Optional[str]:
    if spat is None or not spat.is_valid():
        return None
    line = spat.stop_line_m
    x_mpc = result.positions_m
    dt = np.diff(result.times_s)
    x_sumo = x_mpc[0] + np.concatenate(([0.0], np.cumsum(result.speeds_mps[1:] * dt)))
    for x in (x_mpc, x_sumo):
        t_cross = _crossing_time(x, result.times_s, line)
        if t_cross is None:
            continue
        state = spat.state_at(t_cross)
        if state != GREEN:
            return f"plan crosses the stop line at t={t_cross:.2f} s on {state or 'unknown'}"
    return None


def check_plan(result: Optional[MpcResult], ego: EgoState,
               spat: Optional[SpatInfo] = None,
               p: PlanCheckParams = PlanCheckParams()) -> PlanCheck:
    """Accept or reject a plan (module docstring); never raises on NaN."""
    try:
        why = _solver_ok(result, p)
        if why:
            return PlanCheck(False, why)
        if not ego.is_finite():
            return PlanCheck(False, "ego state not finite")
        why, min_gap = _leader_check(result, ego, p)
        if why:
            return PlanCheck(False, why, min_gap)
        why = _signal_check(result, spat)
        if why:
            return PlanCheck(False, why, min_gap)
        return PlanCheck(True, "", min_gap)
    except Exception as exc:  # defensive: a malformed result must not stop the car
        return PlanCheck(False, f"plan check error: {exc}")
