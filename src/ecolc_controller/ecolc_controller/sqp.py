"""A small dense SQP for the MPC's program (no rclpy): exact Hessian, dense active-set QP.

It takes the program the way SLSQP does (:meth:`ecolc_controller.mpc.EcoMpc`): objective,
gradient, inequality rows ``c(z) >= 0`` with their Jacobian, box bounds, plus the exact
Hessian of the objective, so every constraint block of :mod:`mpc_problem` reaches it
unchanged.  It starts from the controller's warm start (the previous plan shifted).
Each iteration solves

    min_d  1/2 d' B d + g' d   s.t.  lo - z <= d <= hi - z,  |d_a| <= Delta,  c(z) + J(z) d >= 0

with the dense dual active-set solver DAQP (``daqp.solve``), ``B`` the exact Hessian of
the Lagrangian (the objective's, minus the curvature of curved rows weighted by their
last multipliers) made positive definite where it is not (eigenvalues of the coupled block raised to
``min_curvature`` times the largest one; a Cholesky test first, so convex iterates keep
the exact matrix), ``Delta`` a box trust region on the coupled variables (the
accelerations).  A step is taken when the l1 merit ``f + mu sum max(0, -c)`` (``mu``
above the largest QP multiplier) falls by at least ``accept_ratio`` of the model's
prediction; ``Delta`` doubles after a good step at the region's edge and halves after a
poor or rejected one.  If the region cuts off the linearised rows at an infeasible
point, the step without it is taken (with linear rows it lands on the feasible set).
(DAQP's active-set warm start and its reusable workspace were measured no faster on
these problems than a fresh solve: ``bench/bench_sqp.py``.)

Stops when the QP's predicted decrease ``-(g'd + d'Bd/2)`` is below ``tol`` times
``max(1, |f|)`` on a feasible point, or right after a full step (inside the trust
region; with curved rows, with the active set of the step before) whose predicted decrease was below
``step_tol`` times that (converged, status 0);
status codes otherwise mirror SLSQP's so that the plan check treats both alike: 4 the
rows are incompatible (the QP is infeasible), 8 no decrease is found from an infeasible
point, 9 the iteration limit, -10 (the MPC's timeout) the deadline passed.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Optional

import daqp
import numpy as np

__all__ = ["SqpOptions", "SqpResult", "solve_sqp"]

_INF = 1e30          # DAQP's "no bound"


@dataclass(frozen=True)
class SqpOptions:
    max_iterations: int = 100
    max_qp_solves: int = 2000     # QPs per solve, rejected steps included (a bound in work,
                                  # not in wall time, so a solve's result never depends on load)
    tol: float = 1e-9             # on the predicted decrease, relative to max(1, |f|)
    step_tol: float = 1e-7        # ... of a full step just taken (stop without a new model)
    constraint_tol: float = 1e-9  # max violation of a row counted as feasible
    min_curvature: float = 1e-8   # eigenvalue floor of B, relative to its largest
    initial_radius: float = 1.0   # trust region on the coupled variables (accelerations)
    max_radius: float = 8.0
    min_radius: float = 1e-10
    accept_ratio: float = 0.1     # actual / predicted merit decrease to accept a step


@dataclass
class SqpResult:
    x: np.ndarray
    success: bool
    status: int
    message: str
    nit: int
    nfev: int


def _convexified(h: np.ndarray, n_coupled: int, floor_rel: float) -> np.ndarray:
    """``h`` itself if positive definite, else with the eigenvalues of its leading
    ``n_coupled`` block raised to ``floor_rel`` x the largest (the rest is diagonal)."""
    diag_ok = bool((np.diagonal(h)[n_coupled:] > 0.0).all())
    if diag_ok:
        try:
            np.linalg.cholesky(h[:n_coupled, :n_coupled])
            return h
        except np.linalg.LinAlgError:
            pass
    out = h.copy()
    blk = h[:n_coupled, :n_coupled]
    w, q = np.linalg.eigh(0.5 * (blk + blk.T))
    floor = floor_rel * max(float(np.max(np.abs(w))), 1e-12)
    out[:n_coupled, :n_coupled] = (q * np.maximum(w, floor)) @ q.T
    d = np.arange(n_coupled, h.shape[0])
    out[d, d] = np.maximum(out[d, d], floor)
    return out


def _feasible(viol: float, o: SqpOptions) -> bool:
    return viol <= o.constraint_tol


def solve_sqp(fun: Callable, grad: Callable, hess: Callable, z0: np.ndarray, lo: np.ndarray,
              hi: np.ndarray, cons: Optional[Callable] = None, jac: Optional[Callable] = None, *,
              cons_curvature: Optional[Callable] = None,
              n_coupled: Optional[int] = None, options: SqpOptions = SqpOptions(),
              deadline: Optional[float] = None, callback: Optional[Callable] = None) -> SqpResult:
    """Minimise ``fun`` subject to ``cons(z) >= 0`` and ``lo <= z <= hi`` (module docstring).

    ``cons_curvature(z, mu)``: ``sum_i mu_i d^2 c_i/dz^2`` of curved rows (None: all rows
    linear); with it ``B`` is the Hessian of the Lagrangian ``f - mu' c``, ``mu`` the rows'
    multipliers of the last QP. ``n_coupled``: the leading variables whose Hessian block
    is dense (the rest must be diagonal); default all. ``deadline`` (``time.perf_counter()`` value): stop and return
    the current iterate with status -10 once passed. ``callback(z)`` after each iteration.
    """
    o = options
    n = z0.shape[0]
    n_coupled = n if n_coupled is None else int(n_coupled)
    lo_b = np.where(np.isfinite(lo), lo, -_INF)
    hi_b = np.where(np.isfinite(hi), hi, _INF)
    z = np.minimum(np.maximum(np.asarray(z0, dtype=float), lo_b), hi_b)
    has_rows = cons is not None
    f = float(fun(z))
    c = np.asarray(cons(z), dtype=float) if has_rows else np.zeros(0)
    viol = float(np.maximum(-c, 0.0).sum())   # the l1 violation of the rows at z
    m = c.shape[0]
    bu = np.empty(n + m)         # the QP's bounds: variables, then rows (no upper bound)
    bl = np.empty(n + m)
    bu[n:] = _INF
    nfev, mu, radius = 1, 0.0, o.initial_radius
    mu_rows = np.zeros(m)        # the rows' multipliers (>= 0) of the last QP
    prev_active = None           # the active set of the last accepted step's QP
    fresh = True
    it = qp_solves = 0
    while it < o.max_iterations:
        if deadline is not None and time.perf_counter() > deadline:
            return SqpResult(z, False, -10, "deadline passed", it, nfev)
        if qp_solves >= o.max_qp_solves:
            return SqpResult(z, False, 9, "QP limit reached", it, nfev)
        qp_solves += 1
        if fresh:
            it += 1
            g = np.asarray(grad(z), dtype=float)
            a_mat = np.ascontiguousarray(jac(z), dtype=float) if has_rows else np.zeros((0, n))
            h = np.asarray(hess(z), dtype=float)
            if cons_curvature is not None and m:
                h = h - cons_curvature(z, mu_rows)
            b = _convexified(h, n_coupled, o.min_curvature)
            fresh = False
        np.subtract(hi_b, z, out=bu[:n])
        np.subtract(lo_b, z, out=bl[:n])
        np.negative(c, out=bl[n:])
        np.minimum(bu[:n_coupled], radius, out=bu[:n_coupled])    # trust region on the
        np.maximum(bl[:n_coupled], -radius, out=bl[:n_coupled])   # coupled variables
        d, _, exitflag, info = daqp.solve(b, g, a_mat, bu, bl)
        restoring = exitflag < 0 and not _feasible(viol, o)
        if restoring:   # the region cuts the rows off: the full step restores feasibility
            bu[:n_coupled] = (hi_b - z)[:n_coupled]
            bl[:n_coupled] = (lo_b - z)[:n_coupled]
            d, _, exitflag, info = daqp.solve(b, g, a_mat, bu, bl)
        if exitflag < 0 or not np.isfinite(d).all():
            msg = "Inequality constraints incompatible" if exitflag == -1 else f"QP failed (DAQP exit {exitflag})"
            return SqpResult(z, False, 4, msg, it, nfev)
        lam = np.asarray(info["lam"], dtype=float)
        if cons_curvature is None:
            settled = True
        else:   # with curved rows the model needs the multipliers: trust it once they settled
            mu_rows = np.maximum(-lam[n:], 0.0)      # DAQP: lower-bound multipliers are <= 0
            active = (lam != 0.0).tobytes()
            settled = active == prev_active
        step = float(np.abs(d[:n_coupled]).max()) if n_coupled else 0.0
        at_edge = step >= 0.999 * radius
        gd = float(g @ d)
        decrease = -(gd + 0.5 * float(d @ b @ d))
        feasible = _feasible(viol, o)
        if feasible and not at_edge and decrease <= o.tol * max(1.0, abs(f)):
            return SqpResult(z, True, 0, "Optimization terminated successfully", it, nfev)
        if m:
            mu = max(mu, 1.5 * float(np.abs(lam[n:]).max()) + 1e-9)
        # the QP holds the bounds only to its tolerance: a step is taken inside them, else a
        # point just outside forces every later step to at least its distance back, and a
        # rejected step could never shrink the region below it
        z_new = np.minimum(np.maximum(z + d, lo_b), hi_b)
        f_new = float(fun(z_new))
        c_new = np.asarray(cons(z_new), dtype=float) if has_rows else c
        nfev += 1
        viol_new = float(np.maximum(-c_new, 0.0).sum())
        predicted = decrease + mu * viol          # the linearised rows hold after d
        actual = f + mu * viol - (f_new + mu * viol_new)
        ratio = actual / predicted if predicted > 0.0 else (1.0 if actual >= 0.0 else -1.0)
        if ratio >= o.accept_ratio or restoring:
            z, f, c, viol = z_new, f_new, c_new, viol_new
            fresh = True
            if callback is not None:
                callback(z)
            if (settled and not at_edge and decrease <= o.step_tol * max(1.0, abs(f))
                    and _feasible(viol, o)):
                # a full Newton step this small (with curved rows: the active set of the
                # step before, the multipliers settled) leaves a far smaller remainder
                return SqpResult(z, True, 0, "Optimization terminated successfully", it, nfev)
            if cons_curvature is not None:
                prev_active = active
            if ratio > 0.75 and at_edge:
                radius = min(2.0 * radius, o.max_radius)
            elif ratio < 0.25:
                radius *= 0.5
        else:
            radius = 0.5 * step
            if radius < o.min_radius:
                if feasible:   # no decrease left at this precision: a stationary point
                    return SqpResult(z, True, 0, "Optimization terminated successfully (step below precision)",
                                     it, nfev)
                return SqpResult(z, False, 8, "Positive directional derivative for linesearch", it, nfev)
    return SqpResult(z, False, 9, "Iteration limit reached", it, nfev)
