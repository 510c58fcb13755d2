"""Control supervisor: optimal / hold / filtered / fallback decision (no rclpy import).

Once per control step the node hands the supervisor the CAV's measurement, the ages of
its inputs and, on re-planning steps, the new MPC result.  The supervisor answers with
the acceleration to apply, the mode, a reason and a machine-readable cause (for
``AccelCommand`` and ``/diagnostics``):

``optimal``
    a new MPC plan passed :func:`plan_check.check_plan`; its first step is applied.
``hold``
    no new plan this step (between re-plans, or the ego measurement is briefly stale):
    the next step of the last applied plan (optimal or filtered), if that plan is at most
    ``hold_max_age_s`` old and the step keeps the CAV in its safe set.
``filtered``
    the minimal intervention of :mod:`safety_filter`: the acceleration the CAV was about
    to apply (the first step of a converged plan the check rejects, the held step after
    a failed solve or between re-plans, or 0 at engagement) lowered
    only as far as the safe set (:mod:`safe_set`) and a red light need.  Its plan is
    held like an optimal one on the next step.
``fallback``
    the documented safe law (:mod:`safe_law`) on the CAV's own measurements, where
    nothing milder is safe (the filter cannot restore the safe set with ``a_min``), the
    prediction or SPaT is stale or missing after engagement, or the leader measurement
    is not finite.  With no usable ego state and nothing to hold, the CAV brakes at the
    comfortable deceleration (minimal-risk manoeuvre).

SPaT is judged on its own stamp: a SPaT newer than the ego state it is used with is
fresh.  It returns to ``optimal`` as soon as ``recover_after_cycles`` consecutive plans
pass (1 by default).  NaN anywhere in the inputs never raises: it makes the input
invalid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import List, Optional

import numpy as np

from ecolc_model.signal import SpatInfo
from .mpc_types import MpcResult
from ecolc_model.ego import EgoState

from .mpc_params import MpcParams
from .plan_check import PlanCheck, PlanCheckParams, check_plan, signal_crossing
from .safe_law import SafeLawParams, safe_acceleration, safe_law_plan
from .safety_filter import filter_acceleration

__all__ = ["InputAges", "SupervisorParams", "ControlDecision", "ControlSupervisor",
           "OPTIMAL", "FALLBACK", "HOLD", "FILTERED", "MODES"]

OPTIMAL, FALLBACK, HOLD, FILTERED = "optimal", "fallback", "hold", "filtered"
MODES = (OPTIMAL, FALLBACK, HOLD, FILTERED)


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

    @classmethod
    def from_mpc(cls, mpc: MpcParams, **overrides) -> "SupervisorParams":
        """The supervisor of an MPC with ``mpc``'s parameters: horizon, step, SPaT range,
        the safe set (d_min, both decelerations, the applied steps) and the solver's time
        limit come from ``mpc``, so the two can never disagree."""
        check = PlanCheckParams(applied_steps=mpc.safe_set_steps, safe_set=mpc.safe_set,
                                solve_timeout_s=mpc.timeout_s)
        law = SafeLawParams(accel_min_mps2=mpc.accel_min_mps2, accel_max_mps2=mpc.accel_max_mps2,
                            speed_max_mps=mpc.speed_max_mps, gap_min_m=mpc.gap_min_m,
                            time_headway_s=mpc.time_headway_min_s,
                            leader_decel_mps2=mpc.leader_decel_mps2, dt_s=mpc.dt_s)
        values = dict(plan_dt_s=mpc.dt_s, horizon_steps=mpc.horizon_steps,
                      spat_range_m=mpc.spat_range_m, check=check, safe_law=law)
        values.update(overrides)
        return cls(**values)


@dataclass
class ControlDecision:
    mode: str
    accel_mps2: float
    planned_accels_mps2: np.ndarray
    reason: str = ""
    plan_check: Optional[PlanCheck] = None
    cause: str = ""  # why it is not optimal / hold (see ControlSupervisor; "" otherwise)


def _age_ok(age: Optional[float], limit: float) -> bool:
    return age is not None and math.isfinite(age) and 0.0 <= age <= limit + 1e-9


def _spat_age_ok(age: Optional[float], limit: float) -> bool:
    """A SPaT stamped after the ego state it is used with (negative age) is fresh."""
    return age is not None and math.isfinite(age) and age <= limit + 1e-9


class ControlSupervisor:
    """Stateful decision logic; one instance per controlled vehicle."""

    def __init__(self, params: SupervisorParams = SupervisorParams()):
        self.params = params
        self.mode: str = FALLBACK
        self._good_cycles = 0
        self._plan: Optional[np.ndarray] = None  # last applied plan (optimal or filtered)
        self._plan_time_s: Optional[float] = None
        self._engaged = False  # a prediction has come at least once
        self._law_active = False  # the last command came from the safe law
        self.n_fallback = 0
        self.n_filtered = 0
        self.reasons: List[str] = []  # reasons of the fallbacks, in order

    # ------------------------------------------------------------------ helpers
    def _spat_for_check(self, ego: EgoState, spat: Optional[SpatInfo],
                        ages: InputAges):
        """(spat usable for checks, stale-signal reason or '')."""
        if spat is None or not spat.is_valid():
            return None, ""
        ahead = spat.stop_line_m - ego.position_m
        near = math.isfinite(ahead) and 0.0 < ahead <= self.params.spat_range_m
        if _spat_age_ok(ages.spat_s, self.params.max_spat_age_s):
            return spat, ""
        return spat, ("SPaT stale or missing near the stop line" if near else "")

    def _fallback(self, now_s: float, ego: EgoState, spat: Optional[SpatInfo],
                  spat_fresh: bool, reason: str, cause: str,
                  check: Optional[PlanCheck] = None, recovering: bool = False,
                  ego_usable: bool = True) -> ControlDecision:
        p = self.params
        if not recovering:
            self._good_cycles = 0
        self.n_fallback += 1
        self.reasons.append(reason)
        self.mode = FALLBACK
        self._law_active = True
        self._plan = self._plan_time_s = None  # the law answers again on the next step
        if not (ego_usable and ego.is_finite()):
            a = -p.safe_law.comfort_decel_mps2
            plan = np.full(p.horizon_steps, a)
            return ControlDecision(FALLBACK, a, plan,
                                   reason + "; minimal-risk braking", check, cause)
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
                               f"{reason} (safe law: {out.limiter})", check, cause)

    def _filtered(self, now_s: float, ego: EgoState, spat: Optional[SpatInfo],
                  spat_fresh: bool, candidate: np.ndarray, reason: str, cause: str,
                  check: Optional[PlanCheck] = None, hold: bool = False) -> ControlDecision:
        """The minimal intervention on ``candidate`` (the plan about to be applied from
        now); the safe law when nothing milder restores the safe set."""
        p = self.params
        plan = np.array(candidate, dtype=float)
        if plan.size < p.horizon_steps:  # pad a held rest with its last value
            plan = np.concatenate((plan, np.full(p.horizon_steps - plan.size,
                                                 plan[-1] if plan.size else 0.0)))
        plan = np.where(np.isfinite(plan), plan, 0.0)
        line = None
        if spat is not None:  # a stale SPaT never gets here (the safe law answers then)
            t_cross = signal_crossing(plan, now_s, ego.position_m, ego.speed_mps, p.plan_dt_s, spat)
            if t_cross is not None:
                line = spat.stop_line_m - ego.position_m
        gap = speed = None
        if ego.has_leader:
            gap, speed = ego.gap_m, ego.leader_speed_mps
        out = filter_acceleration(float(plan[0]), ego.speed_mps, gap, speed, line, p.safe_law,
                                  tolerance_m=p.check.constraint_tol)
        if not out.restorable:
            why = reason or f"held step leaves the safe set ({out.limiter})"
            return self._fallback(now_s, ego, spat, spat_fresh,
                                  why + "; nothing milder than the safe law is safe",
                                  cause or f"hold_{out.limiter}", check)
        changed = out.limited
        if out.line_accel_mps2 is not None:  # the rest of the plan stops before the line too
            rest = np.minimum(plan[1:], out.line_accel_mps2)
            changed = changed or bool(np.any(rest < plan[1:]))
            plan[1:] = rest
        plan[0] = out.accel_mps2
        if hold and not changed:
            self.mode = HOLD
            if self._plan is None:  # nothing held yet: this zero-acceleration plan is held
                self._plan, self._plan_time_s = plan, float(now_s)
            return ControlDecision(HOLD, out.accel_mps2, plan, reason, check)
        self._good_cycles = 0
        self.n_filtered += 1
        self.mode = FILTERED
        self._plan, self._plan_time_s = plan, float(now_s)
        text = reason or "held step"
        limit = f"lowered to {out.accel_mps2:+.2f} m/s^2 ({out.limiter or 'stop_line'})" if changed \
            else "kept (already safe)"
        return ControlDecision(FILTERED, out.accel_mps2, plan, f"{text}: {limit}", check,
                               cause or f"hold_{out.limiter or 'stop_line'}")

    def _held_rest(self, now_s: float) -> Optional[np.ndarray]:
        """The rest of the last applied plan from ``now_s`` on, if it may be held."""
        p = self.params
        if self._plan is None or self._plan_time_s is None:
            return None
        age = now_s - self._plan_time_s
        if not (math.isfinite(age) and 0.0 <= age <= p.hold_max_age_s + 1e-9):
            return None
        k = int(round(age / p.plan_dt_s))
        return self._plan[k:].copy() if k < self._plan.size else None

    # ------------------------------------------------------------------ decide
    def decide(self, now_s: float, ego: EgoState, ages: InputAges,
               result: Optional[MpcResult] = None,
               spat: Optional[SpatInfo] = None) -> ControlDecision:
        """Mode and acceleration for this step (module docstring).  Never raises."""
        try:
            return self._decide(now_s, ego, ages, result, spat)
        except Exception as exc:  # last line of defence
            try:
                return self._fallback(now_s, ego, spat, False, f"supervisor error: {exc}", "error")
            except Exception:  # the safe law failed on these inputs too: brake
                return self._fallback(now_s, ego, spat, False, f"supervisor error: {exc}",
                                      "error", ego_usable=False)

    def _decide(self, now_s, ego, ages, result, spat) -> ControlDecision:
        law_was_active, self._law_active = self._law_active, False
        p = self.params
        ego_ok = ego.is_finite() and _age_ok(ages.ego_s, p.max_ego_age_s) \
            and math.isfinite(now_s)
        spat_use, spat_reason = self._spat_for_check(ego, spat, ages)
        spat_fresh = spat_use is not None and not spat_reason and \
            _spat_age_ok(ages.spat_s, p.max_spat_age_s)

        if not ego_ok:
            rest = self._held_rest(now_s) if math.isfinite(now_s) else None
            if rest is not None:
                self.mode = HOLD
                return ControlDecision(HOLD, float(rest[0]), rest,
                                       "ego state stale or not finite: holding the last plan")
            return self._fallback(now_s, ego, spat_use, False,
                                  "ego state stale or not finite", "ego_stale", ego_usable=False)
        if not ego.leader_is_finite():
            return self._fallback(now_s, ego, spat_use, spat_fresh,
                                  "measured leader not finite", "leader_invalid")
        prediction_ok = _age_ok(ages.prediction_s, p.max_prediction_age_s)
        self._engaged = self._engaged or ages.prediction_s is not None
        if not self._engaged and not spat_reason:
            # engagement: no prediction yet; keep the speed the CAV has, inside the safe set
            return self._filtered(now_s, ego, spat_use, spat_fresh, np.zeros(p.horizon_steps),
                                  "engaging: no prediction yet, keeping the speed", "engagement",
                                  hold=True)
        stale = []
        if not prediction_ok:
            stale.append(("prediction stale or missing", "prediction_stale"))
        if spat_reason:
            stale.append((spat_reason, "spat_stale"))
        if stale:
            return self._fallback(now_s, ego, spat_use, spat_fresh,
                                  "; ".join(r for r, _ in stale), stale[0][1])

        if result is None:
            rest = self._held_rest(now_s)
            if rest is None:
                if law_was_active:
                    return self._fallback(now_s, ego, spat_use, spat_fresh,
                                          "no valid plan to hold after the safe law", "no_plan")
                return self._filtered(now_s, ego, spat_use, spat_fresh, np.zeros(p.horizon_steps),
                                      "no plan yet, keeping the speed", "no_plan", hold=True)
            return self._filtered(now_s, ego, spat_use, spat_fresh, rest, "", "", hold=True)

        chk = check_plan(result, ego, spat_use if spat_fresh else None, p.check)
        if not chk.ok:
            # a converged plan the check rejects is the candidate; what a failed solve
            # returned is not a plan: the held step (or the speed kept) is
            candidate = np.asarray(result.accels_mps2, dtype=float)
            if chk.cause == "solver" or candidate.size == 0 or not np.all(np.isfinite(candidate)):
                rest = self._held_rest(now_s)
                candidate = rest if rest is not None else np.zeros(p.horizon_steps)
            return self._filtered(now_s, ego, spat_use, spat_fresh, candidate,
                                  "plan rejected: " + chk.reason, chk.cause or "plan_check", chk)
        self._good_cycles += 1
        if self.mode == FALLBACK and self._good_cycles < p.recover_after_cycles:
            return self._fallback(now_s, ego, spat_use, spat_fresh,
                                  "recovering: plan accepted, waiting for more", "recovering",
                                  chk, recovering=True)
        self._plan = np.array(result.accels_mps2, dtype=float)
        self._plan_time_s = float(result.times_s[0])
        self.mode = OPTIMAL
        return ControlDecision(OPTIMAL, float(self._plan[0]), self._plan.copy(), "", chk)
