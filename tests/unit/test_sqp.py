"""The exact-Hessian SQP (ecolc_controller.sqp) and its use by the MPC (MpcParams.solver="sqp")."""
import dataclasses
import time

import numpy as np
import pytest

from ecolc_controller import mpc as mpc_module
from ecolc_controller import sqp
from ecolc_controller.mpc import STATUS_EXCEPTION, STATUS_TIMEOUT, EcoMpc
from ecolc_controller.mpc_types import MpcInput
from ecolc_model.preceding import PrecedingTrajectory
from ecolc_controller.mpc_params import MpcParams
from ecolc_controller.mpc_problem import build_problem
from test_mpc import fixed_time_spat  # the MPC tests' fixed-time signal

P = MpcParams(timeout_s=5.0)          # the controller's defaults; generous limit on a busy box
N, DT = P.horizon_steps, P.dt_s


def _lead(t0, x0, v, sigma=0.3):
    ts = t0 + DT * np.arange(N + 1)
    return PrecedingTrajectory(ts, x0 + v * (ts - t0), np.full(N + 1, v), np.full(N + 1, sigma), length_m=5.0)


CASES = {
    "free_road": MpcInput(3.0, 0.0, 11.0, 0.3),
    "measured_leader_safe_set": MpcInput(3.0, 0.0, 13.0, 0.0, leader=_lead(3.0, 25.0, 10.0),
                                         measured_gap_m=20.0, measured_leader_speed_mps=10.0),
    "leader": MpcInput(3.0, 0.0, 13.0, 0.4, leader=_lead(3.0, 30.0, 11.0)),
    "close_braking_leader": MpcInput(3.0, 0.0, 14.0, 0.0, leader=PrecedingTrajectory(
        3.0 + DT * np.arange(N + 1), 28.0 + np.cumsum(np.r_[0.0, np.maximum(12.0 - 2.5 * DT * np.arange(N), 0.0)]) * DT,
        np.maximum(12.0 - 2.5 * DT * np.arange(N + 1), 0.0), np.full(N + 1, 0.5), length_m=5.0)),
    "red_approach": MpcInput(3.0, 0.0, 15.0, 0.0, spat=fixed_time_spat(180.0, 21.0)),
    "red_with_leader": MpcInput(3.0, 0.0, 13.0, -0.2, leader=_lead(3.0, 30.0, 11.0), spat=fixed_time_spat(150.0, 10.0)),
    "cut_in": MpcInput(3.0, 0.0, 13.0, 0.0, leader=_lead(3.0, 60.0, 13.0),
                       cut_in=PrecedingTrajectory(3.0 + DT * np.arange(N + 1), 25.0 + 10.0 * DT * np.arange(N + 1),
                                                  np.full(N + 1, 10.0), np.full(N + 1, 1.0),
                                                  present=np.arange(N + 1) >= 6, length_m=5.0),
                       cut_in_probability=0.6),
}


@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("energy", ["traction", "paper"])
def test_hessian_matches_finite_differences_of_the_gradient(case, energy):
    prob = build_problem(CASES[case], dataclasses.replace(P, energy_objective=energy))
    rng = np.random.default_rng(3)
    for guess in (rng.uniform(-2.0, 2.0, N), np.full(N, -0.8), np.full(N, 1.0)):
        z = prob.initial_point(guess)
        z[N:] += rng.uniform(0.0, 1.0, prob.n_z - N)
        h = prob.hessian(z)
        assert h.shape == (prob.n_z, prob.n_z)
        np.testing.assert_allclose(h, h.T, atol=1e-12)
        eps = 1e-6
        num = np.empty_like(h)
        for i in range(prob.n_z):
            e = np.zeros(prob.n_z)
            e[i] = eps
            num[:, i] = (prob.gradient(z + e) - prob.gradient(z - e)) / (2.0 * eps)
        # hinge terms (arrival, pace) are C1: a kink within eps of z would differ, none is here
        np.testing.assert_allclose(h, num, atol=1e-6 * max(1.0, np.abs(h).max()), err_msg=case)


@pytest.mark.parametrize("case", sorted(CASES))
def test_sqp_objective_is_never_worse_than_slsqp(case):
    inp = CASES[case]
    ref = EcoMpc(P).solve(inp, use_warm_start=False)
    new = EcoMpc(dataclasses.replace(P, solver="sqp")).solve(inp, use_warm_start=False)
    assert ref.success and new.success, (ref.message, new.message)
    assert new.gradients == "sqp" and new.status == 0
    assert new.max_violation <= P.constraint_tol
    assert new.objective <= ref.objective + 1e-6 * abs(ref.objective), (new.objective, ref.objective)
    np.testing.assert_allclose(new.accels_mps2, ref.accels_mps2, atol=0.05)


def test_row_curvature_matches_finite_differences_of_the_jacobian():
    """The safe-set rows curve (a stopping distance in v^2): the SQP's Lagrangian Hessian
    takes their curvature from ``constraint_curvature``, checked against the Jacobian."""
    prob = build_problem(CASES["measured_leader_safe_set"], P)
    assert not prob.is_linear
    rng = np.random.default_rng(5)
    z = prob.initial_point(rng.uniform(-1.0, 1.0, N))
    w = rng.uniform(0.0, 2.0, prob.n_constraints)
    got = prob.constraint_curvature(z, w)
    eps = 1e-6
    num = np.empty_like(got)
    for i in range(prob.n_z):
        e = np.zeros(prob.n_z)
        e[i] = eps
        num[:, i] = (prob.jacobian(z + e).T @ w - prob.jacobian(z - e).T @ w) / (2.0 * eps)
    np.testing.assert_allclose(got, num, atol=1e-7 * max(1.0, np.abs(got).max()))
    assert np.abs(got).max() > 0.0


def test_hand_computed_qp_with_active_row_and_bound():
    # min (x - 3)^2 + (y - 1)^2 + x y / 2  s.t.  x + y <= 3,  0 <= y <= 5,  x <= 1.5
    # KKT: x = 1.5 (bound: df/dx = -3 + y/2 < 0), y from 2 (y - 1) + 0.75 = 0: y = 0.625,
    # x + y = 2.125 <= 3 (row inactive)
    fun = lambda z: (z[0] - 3.0) ** 2 + (z[1] - 1.0) ** 2 + 0.5 * z[0] * z[1]  # noqa: E731
    grad = lambda z: np.array([2.0 * (z[0] - 3.0) + 0.5 * z[1], 2.0 * (z[1] - 1.0) + 0.5 * z[0]])  # noqa: E731
    hess = lambda z: np.array([[2.0, 0.5], [0.5, 2.0]])  # noqa: E731
    cons = lambda z: np.array([3.0 - z[0] - z[1]])  # noqa: E731
    jac = lambda z: np.array([[-1.0, -1.0]])  # noqa: E731
    out = sqp.solve_sqp(fun, grad, hess, np.array([0.0, 4.0]), np.array([-np.inf, 0.0]), np.array([1.5, 5.0]),
                        cons, jac)
    assert out.success and out.status == 0
    np.testing.assert_allclose(out.x, [1.5, 0.625], atol=1e-9)
    # with x + y <= 1.8 the row is active too (along it df decreases towards larger x): y = 0.3
    out = sqp.solve_sqp(fun, grad, hess, np.array([0.0, 4.0]), np.array([-np.inf, 0.0]), np.array([1.5, 5.0]),
                        lambda z: np.array([1.8 - z[0] - z[1]]), jac)
    np.testing.assert_allclose(out.x, [1.5, 0.3], atol=1e-9)


def test_nonconvex_objective_is_convexified_and_reaches_a_bound():
    # f = -(x - 0.2)^2 on [-1, 1]: indefinite Hessian; the minimum is the far bound x = -1
    out = sqp.solve_sqp(lambda z: -(z[0] - 0.2) ** 2, lambda z: np.array([-2.0 * (z[0] - 0.2)]),
                        lambda z: np.array([[-2.0]]), np.array([0.1]), np.array([-1.0]), np.array([1.0]))
    assert out.success
    assert out.x[0] == pytest.approx(-1.0)


def test_incompatible_rows_fail_like_slsqp():
    # x >= 1 and x <= 0 cannot both hold: SLSQP's status 4
    out = sqp.solve_sqp(lambda z: float(z @ z), lambda z: 2.0 * z, lambda z: 2.0 * np.eye(1), np.zeros(1),
                        np.array([-5.0]), np.array([5.0]), lambda z: np.array([z[0] - 1.0, -z[0]]),
                        lambda z: np.array([[1.0], [-1.0]]))
    assert not out.success and out.status == 4


def test_deadline_and_exception_reach_the_supervisor_as_with_slsqp(monkeypatch):
    inp = CASES["leader"]
    slow = EcoMpc(dataclasses.replace(P, solver="sqp", timeout_s=0.0))
    res = slow.solve(inp, use_warm_start=False)
    assert not res.success and res.status == STATUS_TIMEOUT and "timeout" in res.message
    assert np.all(np.isfinite(res.accels_mps2))      # the current iterate, as SLSQP's

    def boom(*args, **kwargs):
        raise FloatingPointError("synthetic")
    monkeypatch.setattr(mpc_module, "solve_sqp", boom)
    res = EcoMpc(dataclasses.replace(P, solver="sqp")).solve(inp)
    assert not res.success and res.status == STATUS_EXCEPTION and "synthetic" in res.message


def test_deadline_is_checked_between_iterations():
    calls = []

    def fun(z):
        calls.append(1)
        return float((z[0] - 1.0) ** 4)
    out = sqp.solve_sqp(fun, lambda z: np.array([4.0 * (z[0] - 1.0) ** 3]),
                        lambda z: np.array([[12.0 * (z[0] - 1.0) ** 2 + 1e-9]]), np.array([-3.0]),
                        np.array([-5.0]), np.array([5.0]), deadline=time.perf_counter() - 1.0)
    assert out.status == -10 and not out.success and len(calls) == 1


def test_solver_parameter_is_validated():
    with pytest.raises(ValueError):
        MpcParams(solver="ipopt")
    assert MpcParams().solver == "sqp"        # the SQP is the default, SLSQP the reference


def test_the_work_per_solve_is_bounded_in_qp_solves_not_only_in_wall_time():
    # min (x - 3)^2 on [0, 1] from 0: one QP reaches the bound; a limit of one QP stops
    # the solve after it with SLSQP's "iteration limit" status instead of running on
    args = (lambda z: float((z[0] - 3.0) ** 2), lambda z: np.array([2.0 * (z[0] - 3.0)]),
            lambda z: np.array([[2.0]]), np.array([0.0]), np.array([0.0]), np.array([1.0]))
    assert sqp.solve_sqp(*args).x[0] == pytest.approx(1.0)
    out = sqp.solve_sqp(*args, options=sqp.SqpOptions(max_qp_solves=1))
    assert out.status == 9 and "QP limit" in out.message and 0.0 <= out.x[0] <= 1.0


def test_an_iterate_never_leaves_the_bounds(monkeypatch):
    # a QP answer just beyond a bound (DAQP holds bounds to its tolerance) is taken back
    # inside, so no later step is forced back across it
    real = sqp.daqp.solve

    def sloppy(h, f, a, bu, bl, *rest):
        d, *out = real(h, f, a, bu, bl, *rest)
        return (d + 1e-7, *out)
    monkeypatch.setattr(sqp.daqp, "solve", sloppy)
    seen = []
    out = sqp.solve_sqp(lambda z: float((z[0] - 3.0) ** 2), lambda z: np.array([2.0 * (z[0] - 3.0)]),
                        lambda z: np.array([[2.0]]), np.array([0.0]), np.array([0.0]), np.array([1.0]),
                        callback=lambda z: seen.append(float(z[0])))
    assert seen and all(0.0 <= x <= 1.0 for x in seen) and out.x[0] <= 1.0
