"""Energy-optimal MPC of the CAV (paper, "Optimal control"), no rclpy import.

:class:`EcoMpc` solves eqobjective2 subject to eqcons every cycle, warm-started from the
previous plan shifted by the elapsed steps.  The program itself (dynamics, objective,
constraints and their analytic derivatives) is :mod:`mpc_problem`; the signal logic
(v_optimal, t_green, t_red) is :mod:`signal_plan`.

``MpcParams.solver == "sqp"`` solves the same program with :mod:`ecolc_controller.sqp`
(exact Hessian from :meth:`MpcProblem.hessian`, dense active-set QP), the default;
``"slsqp"`` is SLSQP, the reference.

``gradients="analytic"`` passes the analytic objective gradient and the constant
constraint Jacobian; ``gradients="fd"`` passes ``jac=None`` everywhere so SLSQP uses
its own finite differences (the benchmark's reference; SLSQP whatever the solver).
"""

from __future__ import annotations

import math
import time
from typing import Optional

import numpy as np
from scipy.optimize import minimize

from .mpc_params import MpcParams
from .mpc_problem import LinearDynamics, MpcProblem, build_problem
from .mpc_types import MpcInput, MpcResult
from .sqp import SqpOptions, solve_sqp

__all__ = ["EcoMpc", "STATUS_TIMEOUT", "STATUS_NOT_SOLVED", "STATUS_BAD_INPUT", "STATUS_EXCEPTION"]

STATUS_TIMEOUT = -10
STATUS_NOT_SOLVED = -20  # the signal plan is unavoidable-infeasible; no solve
STATUS_BAD_INPUT = -30
STATUS_EXCEPTION = -40


def _passes_a_green(prob: MpcProblem) -> bool:
    """The plan had to cross the line within a green (eqdsig's right-hand row)."""
    sig = prob.signal
    return sig is not None and sig.status == "target_green" and sig.t_red_s is not None


class EcoMpc:
    """Receding-horizon solver with warm start (keeps the last plan)."""

    def __init__(self, params: MpcParams = MpcParams(), gradients: str = "analytic"):
        if gradients not in ("analytic", "fd"):
            raise ValueError("gradients must be 'analytic' or 'fd'")
        self.params = params
        self.gradients = gradients
        self._dyn = LinearDynamics(params.horizon_steps, params.dt_s)
        self._sqp_options = SqpOptions(max_iterations=params.max_iterations)
        self._last_time_s: Optional[float] = None
        self._last_accels: Optional[np.ndarray] = None

    # ---------------------------------------------------------------- warm start
    def reset(self) -> None:
        """Forget the previous plan (no warm start on the next solve)."""
        self._last_time_s, self._last_accels = None, None

    def remember(self, time_s: float, accels_mps2: np.ndarray) -> None:
        """Use ``accels_mps2`` planned at ``time_s`` as the next warm start."""
        a = np.asarray(accels_mps2, dtype=float)
        if a.size == self.params.horizon_steps and np.all(np.isfinite(a)):
            self._last_time_s, self._last_accels = float(time_s), a.copy()

    def warm_start(self, time_s: float) -> Optional[np.ndarray]:
        """The previous plan shifted by the elapsed steps, padded with its last value."""
        if self._last_accels is None or self._last_time_s is None:
            return None
        shift = int(round((time_s - self._last_time_s) / self.params.dt_s))
        n = self.params.horizon_steps
        if shift < 0 or shift >= n:
            return None
        prev = self._last_accels
        return np.concatenate((prev[shift:], np.full(shift, prev[-1])))

    # ---------------------------------------------------------------- solve
    def build(self, inp: MpcInput, skip_greens: int = 0) -> MpcProblem:
        return build_problem(inp, self.params, self._dyn, skip_greens)

    def solve(self, inp: MpcInput, gradients: Optional[str] = None,
              use_warm_start: bool = True) -> MpcResult:
        """Solve one cycle; never raises on bad data (the result says what happened)."""
        t_start = time.perf_counter()
        mode = gradients or self.gradients
        if not inp.is_finite():
            return self._failed(inp, STATUS_BAD_INPUT, "non-finite or invalid input",
                                t_start, mode)
        try:
            prob = self.build(inp)
        except Exception as exc:  # defensive: malformed trajectories etc.
            return self._failed(inp, STATUS_EXCEPTION, f"problem build failed: {exc}",
                                t_start, mode)
        sig = prob.signal
        if sig is not None and sig.status == "unavoidable":
            return self._failed(inp, STATUS_NOT_SOLVED, sig.reason, t_start, mode, prob)
        guess = self.warm_start(inp.time_s) if use_warm_start else None
        z0 = prob.initial_point(guess)
        res = self._run(prob, z0, mode, t_start)
        if not res.feasible and _passes_a_green(prob):
            # The green it aimed for cannot be made within the constraints (a leader the
            # safe set keeps it behind): plan for the next one, within the same time limit.
            retry = self._next_green(inp, guess, mode, t_start)
            if retry is not None:
                res = retry
        self.remember(inp.time_s, res.accels_mps2)
        return res

    def _run(self, prob: MpcProblem, z0: np.ndarray, mode: str, t_start: float) -> MpcResult:
        """The chosen solver (``MpcParams.solver``) on one problem."""
        if self.params.solver == "sqp" and mode != "fd":
            return self._run_sqp(prob, z0, t_start)
        return self._run_slsqp(prob, z0, mode, t_start)

    def _next_green(self, inp: MpcInput, guess, mode: str, t_start: float) -> Optional[MpcResult]:
        try:
            prob = self.build(inp, skip_greens=1)
        except Exception:  # defensive, as the first build
            return None
        if prob.signal is None or prob.signal.status == "unavoidable":
            return None
        res = self._run(prob, prob.initial_point(guess), mode, t_start)
        res.info["next_green"] = True
        return res if res.feasible else None

    def _run_slsqp(self, prob: MpcProblem, z0: np.ndarray, mode: str,
                   t_start: float) -> MpcResult:
        p = self.params
        deadline = t_start + p.timeout_s
        best = {"z": z0.copy()}

        def callback(intermediate_result):
            best["z"] = np.array(intermediate_result.x, dtype=float)
            if time.perf_counter() > deadline:
                raise StopIteration

        cons = []
        if prob.n_constraints:
            c = {"type": "ineq", "fun": prob.constraints}
            if mode == "analytic":
                c["jac"] = prob.jacobian
            cons.append(c)
        timed_out = False
        try:
            sol = minimize(prob.objective, z0, method="SLSQP",
                           jac=prob.gradient if mode == "analytic" else None,
                           bounds=prob.bounds(), constraints=cons, callback=callback,
                           options={"maxiter": p.max_iterations, "ftol": p.ftol})
            z, status, message, nit, nfev = sol.x, int(sol.status), str(sol.message), \
                int(sol.nit), int(sol.nfev)
            success = bool(sol.success)
            if time.perf_counter() > deadline and not success:
                timed_out = True
        except Exception as exc:  # numerical trouble inside SLSQP
            z, status, message, nit, nfev = best["z"], STATUS_EXCEPTION, \
                f"SLSQP raised: {exc}", 0, 0
            success = False
        if timed_out:
            status, message, success = STATUS_TIMEOUT, \
                f"timeout after {p.timeout_s:.3f} s ({message})", False
        return self._result(prob, z, success, status, message, t_start, nit, nfev, mode)

    def _run_sqp(self, prob: MpcProblem, z0: np.ndarray, t_start: float) -> MpcResult:
        """The exact-Hessian SQP (:mod:`ecolc_controller.sqp`) on the same functions that
        SLSQP gets; timeout and exception handling as in :meth:`_run_slsqp`."""
        p = self.params
        deadline = t_start + p.timeout_s
        best = {"z": z0.copy()}

        def callback(z):
            best["z"] = z.copy()

        lo, hi = prob.bound_arrays()
        rows = prob.n_constraints > 0
        try:
            sol = solve_sqp(prob.objective, prob.gradient, prob.hessian, z0, lo, hi,
                            prob.constraints if rows else None, prob.jacobian if rows else None,
                            cons_curvature=None if prob.is_linear else prob.constraint_curvature,
                            n_coupled=prob.n, options=self._sqp_options,
                            deadline=deadline, callback=callback)
            z, status, message, nit, nfev, success = sol.x, sol.status, sol.message, sol.nit, \
                sol.nfev, sol.success
            if status == STATUS_TIMEOUT:
                message = f"timeout after {p.timeout_s:.3f} s ({message})"
        except Exception as exc:  # numerical trouble inside the SQP or its QP
            z, status, message, nit, nfev = best["z"], STATUS_EXCEPTION, f"SQP raised: {exc}", 0, 0
            success = False
        return self._result(prob, z, success, status, message, t_start, nit, nfev, "sqp")

    # ---------------------------------------------------------------- results
    def _result(self, prob: MpcProblem, z: np.ndarray, success: bool, status: int,
                message: str, t_start: float, nit: int, nfev: int, mode: str) -> MpcResult:
        p = self.params
        z = np.asarray(z, dtype=float)
        a, s1, s2 = prob.split(z)
        x, v = prob.states(z)
        finite = bool(np.isfinite(z).all())
        viol = prob.max_violation(z) if finite else math.inf
        sig = prob.signal
        return MpcResult(
            accels_mps2=a.copy(), times_s=prob.inp.time_s + p.dt_s * np.arange(p.horizon_steps + 1),
            speeds_mps=v, positions_m=x, slack_max_gap=s1.copy(), slack_min_gap_m=s2.copy(),
            success=success, status=status, message=message,
            solve_time_s=time.perf_counter() - t_start, iterations=nit, max_violation=viol,
            objective=prob.objective_unscaled(z) if finite else math.nan,
            regime=prob.regime,
            v_optimal_mps=None if sig is None else sig.v_optimal_mps,
            t_green_s=None if sig is None else sig.t_green_s,
            t_red_s=None if sig is None else sig.t_red_s,
            gradients=mode, n_function_evals=nfev,
            info={"constraint_tol": p.constraint_tol, "n_vars": prob.n_z,
                  "n_constraints": prob.n_constraints, "blocks": prob.block_names,
                  "signal_status": None if sig is None else sig.status})

    def _failed(self, inp: MpcInput, status: int, message: str, t_start: float,
                mode: str, prob: Optional[MpcProblem] = None) -> MpcResult:
        p = self.params
        n = p.horizon_steps
        nan = np.full(n, np.nan)
        sig = prob.signal if prob is not None else None
        return MpcResult(
            accels_mps2=nan.copy(), times_s=inp.time_s + p.dt_s * np.arange(n + 1),
            speeds_mps=np.full(n + 1, np.nan), positions_m=np.full(n + 1, np.nan),
            slack_max_gap=nan.copy(), slack_min_gap_m=nan.copy(), success=False,
            status=status, message=message, solve_time_s=time.perf_counter() - t_start,
            iterations=0, max_violation=math.inf,
            regime=prob.regime if prob is not None else "free",
            t_green_s=None if sig is None else sig.t_green_s,
            t_red_s=None if sig is None else sig.t_red_s, gradients=mode,
            info={"constraint_tol": p.constraint_tol,
                  "signal_status": None if sig is None else sig.status})
