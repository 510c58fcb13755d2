"""Control supervisor: optimal / fallback / hold decision (no rclpy import).

Once per control step the node hands the supervisor the CAV's measurement, the ages of
its inputs and, on re-planning steps, the new MPC result.  The supervisor answers with
the acceleration to apply, the mode and a reason (for ``AccelCommand`` and
``/diagnostics``):

``optimal``
    a new MPC plan passed :func:`plan_check.check_plan`; its first step is applied.
``hold``
    no new plan this step (between re-plans, or the ego measurement is briefly stale):
    the next step of the last accepted plan is applied, if that plan is at most
    ``hold_max_age_s`` old and, with a valid measurement, still passes the check.
``fallback``
    the documented safe law (:mod:`safe_law`) on the CAV's own measurements, because
    the solver failed / timed out / returned an infeasible or unsafe plan, or the
    prediction or SPaT is missing or stale, or the leader measurement is not finite.
    With no usable ego state and nothing to hold, the CAV brakes at the comfortable
    deceleration (minimal-risk manoeuvre).

It returns to ``optimal`` as soon as ``recover_after_cycles`` consecutive plans pass
(1 by default).  NaN anywhere in the inputs never raises: it makes the input invalid.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import List, Optional

import numpy as np

from ecolc_model.signal import SpatInfo
from .mpc_types import MpcResult
from ecolc_model.ego import EgoState

from .plan_check import PlanCheck, PlanCheckParams, check_plan
from .safe_law import SafeLawParams, safe_acceleration, safe_law_plan

__all__ = ["InputAges", "SupervisorParams", "ControlDecision", "ControlSupervisor",
           "OPTIMAL", "FALLBACK", "HOLD"]

OPTIMAL, FALLBACK, HOLD = "optimal", "fallback", "hold"


@dataclass(frozen=True)
class InputAges:
    """Age [s] of the newest message of each input at decision time; None = never."""

    prediction_s: Optional[float] = None
    ego_s: Optional[float] = None
    spat_s: Optional[float] = None


@dataclass(frozen=True)
class SupervisorParams:
    # The prediction comes every 1 s, on the re-plan grid: the one of the current control
    # period is 0 s (re-plan) or 0.5 s (held step) old; once one is missed (predictor or
    # estimator gone) it is 1 s old and the safe law takes over within that control period.
    max_prediction_age_s: float = 0.75
    max_ego_age_s: float = 1.0  # ego state comes every 0.5 s step
    max_spat_age_s: float = 2.5
    hold_max_age_s: float = 1.0  # how long an accepted plan may be held
    spat_range_m: float = 350.0  # SPaT staleness matters only this close to the line
    recover_after_cycles: int = 1
    plan_dt_s: float = 0.5
    horizon_steps: int = 20
    check: PlanCheckParams = field(default_factory=PlanCheckParams)
    safe_law: SafeLawParams = field(default_factory=SafeLawParams)


@dataclass
class ControlDecision:
    mode: str
    accel_mps2: float
    planned_accels_mps2: np.ndarray
    reason: str = ""
    plan_check: Optional[PlanCheck] = None


def _age_ok(age: Optional[float], limit: float) -> bool:
    return age is not None and math.isfinite(age) and 0.0 <= age <= limit + 1e-9


class ControlSupervisor:
    """Stateful decision logic; one instance per controlled vehicle."""

    def __init__(self, params: SupervisorParams = SupervisorParams()):
        self.params = params
        self.mode: str = FALLBACK
        self._good_cycles = 0
        self._plan: Optional[np.ndarray] = None  # last accepted accelerations
        self._plan_result: Optional[MpcResult] = None
        self._plan_time_s: Optional[float] = None
        self.n_fallback = 0
        self.reasons: List[str] = []  # reasons of the fallbacks, in order

    # ------------------------------------------------------------------ helpers
    def _spat_for_check(self, ego: EgoState, spat: Optional[SpatInfo],
                        ages: InputAges):
        """(spat usable for checks, stale-signal reason or '')."""
        if spat is None or not spat.is_valid():
            return None, ""
        ahead = spat.stop_line_m - ego.position_m
        near = math.isfinite(ahead) and 0.0 < ahead <= self.params.spat_range_m
        if _age_ok(ages.spat_s, self.params.max_spat_age_s):
            return spat, ""
        return spat, ("SPaT stale or missing near the stop line" if near else "")

    def _fallback(self, now_s: float, ego: EgoState, spat: Optional[SpatInfo],
                  spat_fresh: bool, reason: str,
                  check: Optional[PlanCheck] = None, recovering: bool = False,
                  ego_usable: bool = True) -> ControlDecision:
        p = self.params
        if not recovering:
            self._good_cycles = 0
        self.n_fallback += 1
        self.reasons.append(reason)
        self.mode = FALLBACK
        if not (ego_usable and ego.is_finite()):
            a = -p.safe_law.comfort_decel_mps2
            plan = np.full(p.horizon_steps, a)
            return ControlDecision(FALLBACK, a, plan,
                                   reason + "; minimal-risk braking", check)
        gap = speed = None
        if ego.has_leader:
            gap, speed = ego.gap_m, ego.leader_speed_mps  # NaN -> full braking
        line = state = None
        if spat is not None and spat.is_valid():
            line = spat.stop_line_m - ego.position_m
            state = (spat.state_at(now_s) or "unknown") if spat_fresh else "unknown"
        out = safe_acceleration(ego.speed_mps, gap, speed, line, state, p.safe_law)
        plan, _ = safe_law_plan(ego.speed_mps, p.horizon_steps, gap, speed, line, state,
                                p.safe_law)
        plan[0] = out.accel_mps2
        return ControlDecision(FALLBACK, out.accel_mps2, plan,
                               f"{reason} (safe law: {out.limiter})", check)

    def _held_step(self, now_s: float) -> Optional[int]:
        p = self.params
        if self._plan is None or self._plan_time_s is None:
            return None
        age = now_s - self._plan_time_s
        if not (math.isfinite(age) and 0.0 <= age <= p.hold_max_age_s + 1e-9):
            return None
        k = int(round(age / p.plan_dt_s))
        return k if k < self._plan.size else None

    # ------------------------------------------------------------------ decide
    def decide(self, now_s: float, ego: EgoState, ages: InputAges,
               result: Optional[MpcResult] = None,
               spat: Optional[SpatInfo] = None) -> ControlDecision:
        """Mode and acceleration for this step (module docstring).  Never raises."""
        try:
            return self._decide(now_s, ego, ages, result, spat)
        except Exception as exc:  # last line of defence
            try:
                return self._fallback(now_s, ego, spat, False, f"supervisor error: {exc}")
            except Exception:  # the safe law failed on these inputs too: brake
                return self._fallback(now_s, ego, spat, False, f"supervisor error: {exc}",
                                      ego_usable=False)

    def _decide(self, now_s, ego, ages, result, spat) -> ControlDecision:
        p = self.params
        ego_ok = ego.is_finite() and _age_ok(ages.ego_s, p.max_ego_age_s) \
            and math.isfinite(now_s)
        spat_use, spat_reason = self._spat_for_check(ego, spat, ages)
        spat_fresh = spat_use is not None and not spat_reason and \
            _age_ok(ages.spat_s, p.max_spat_age_s)

        if not ego_ok:
            k = self._held_step(now_s) if math.isfinite(now_s) else None
            if k is not None:
                self.mode = HOLD
                return ControlDecision(HOLD, float(self._plan[k]), self._plan[k:].copy(),
                                       "ego state stale or not finite: holding the last plan")
            return self._fallback(now_s, ego, spat_use, False,
                                  "ego state stale or not finite", ego_usable=False)
        if not ego.leader_is_finite():
            return self._fallback(now_s, ego, spat_use, spat_fresh,
                                  "measured leader not finite")
        stale = []
        if not _age_ok(ages.prediction_s, p.max_prediction_age_s):
            stale.append("prediction stale or missing")
        if spat_reason:
            stale.append(spat_reason)

        if result is None:
            if stale:
                return self._fallback(now_s, ego, spat_use, spat_fresh, "; ".join(stale))
            k = self._held_step(now_s)
            if k is None or self.mode == FALLBACK:
                return self._fallback(now_s, ego, spat_use, spat_fresh, "no valid plan to hold")
            chk = self._recheck_held(k, ego, spat_use)
            if not chk.ok:
                return self._fallback(now_s, ego, spat_use, spat_fresh,
                                      "held plan rejected: " + chk.reason, chk)
            self.mode = HOLD
            return ControlDecision(HOLD, float(self._plan[k]), self._plan[k:].copy(), "", chk)

        chk = check_plan(result, ego, spat_use if spat_fresh else None, p.check)
        if stale or not chk.ok:
            reason = "; ".join(stale + ([chk.reason] if not chk.ok else []))
            return self._fallback(now_s, ego, spat_use, spat_fresh, reason, chk)
        self._good_cycles += 1
        if self.mode == FALLBACK and self._good_cycles < p.recover_after_cycles:
            return self._fallback(now_s, ego, spat_use, spat_fresh,
                                  "recovering: plan accepted, waiting for more", chk,
                                  recovering=True)
        self._plan = np.array(result.accels_mps2, dtype=float)
        self._plan_result = result
        self._plan_time_s = float(result.times_s[0])
        self.mode = OPTIMAL
        return ControlDecision(OPTIMAL, float(self._plan[0]), self._plan.copy(), "", chk)

    def _recheck_held(self, k: int, ego: EgoState, spat: Optional[SpatInfo]
                      ) -> PlanCheck:
        """Check the remaining steps of the held plan against the current measurement."""
        r = self._plan_result
        shifted = MpcResult(
            accels_mps2=r.accels_mps2[k:], times_s=r.times_s[k:],
            speeds_mps=r.speeds_mps[k:], positions_m=r.positions_m[k:] - r.positions_m[k]
            + ego.position_m, slack_max_gap=r.slack_max_gap[k:],
            slack_min_gap_m=r.slack_min_gap_m[k:], success=r.success, status=r.status,
            message=r.message, solve_time_s=r.solve_time_s, iterations=r.iterations,
            max_violation=r.max_violation, info=r.info)
        params = dataclasses.replace(self.params.check, applied_steps=1)
        return check_plan(shifted, ego, spat, params)
