"""Energy-optimal MPC core (paper "Optimal control": eqobjective2 s.t. eqcons)."""
import dataclasses

import numpy as np
import pytest
from scipy.optimize import approx_fprime, check_grad, linprog

from ecolc_controller.mpc import STATUS_BAD_INPUT, STATUS_NOT_SOLVED, STATUS_TIMEOUT, EcoMpc
from ecolc_controller.mpc_types import MpcInput
from ecolc_model.preceding import PrecedingTrajectory
from ecolc_model.signal import GREEN, RED, YELLOW, PhaseInterval, SpatInfo
from ecolc_controller.mpc_params import MpcParams
from helpers.control_cases import patch_solver
from ecolc_controller.mpc_problem import build_problem
from ecolc_controller.plan_check import PlanCheckParams
from ecolc_model.ego import EgoState
from ecolc_controller.supervisor import (FALLBACK, FILTERED, ControlSupervisor, InputAges,
                                         SupervisorParams)

# The paper variant (eqobjective2's signed power, the cut-in replaces the leader, no
# pace term): what these tests were written for; test_mpc_problem_objective covers the rest.
P = MpcParams(energy_objective="paper", cut_in_mode="replace", pace_weight=0.0)
PT = dataclasses.replace(P, timeout_s=5.0)  # solve-time limits must not flake on a busy box
DT = P.dt_s
N = P.horizon_steps
LEN = 5.0  # leader length (trajectories below give front bumpers)


def fixed_time_spat(line_m, red_until_s):
    """Red until ``red_until_s``, then 20 s green / 2 s yellow / 20 s red cycles."""
    phases = [PhaseInterval(RED, red_until_s - 20.0, red_until_s)]
    t = red_until_s
    for _ in range(4):
        phases += [PhaseInterval(GREEN, t, t + 20.0), PhaseInterval(YELLOW, t + 20.0, t + 22.0),
                   PhaseInterval(RED, t + 22.0, t + 42.0)]
        t += 42.0
    return SpatInfo(line_m, tuple(phases))


def braking_leader(t, x0, v0, t_brake, decel, v_end=0.0):
    """Front-bumper position and speed of a leader cruising, then braking to v_end."""
    t = np.asarray(t, float)
    tau = np.clip(t - t_brake, 0.0, None)
    tc = np.minimum(tau, (v0 - v_end) / decel)
    x = x0 + v0 * np.minimum(t, t_brake) + v0 * tc - 0.5 * decel * tc ** 2 + v_end * (tau - tc)
    v = np.where(t < t_brake, v0, v0 - decel * tc)
    return x, v


def trajectory(t0, fn, sigma0=0.0, sigma_rate=0.0):
    ts = t0 + DT * np.arange(N + 1)
    x, v = fn(ts)
    return PrecedingTrajectory(ts, x, v, sigma0 + sigma_rate * (ts - t0), length_m=LEN)


def step_sumo(x, v, a):
    """SUMO's Euler update (x += v' dt), the bridge's dynamics."""
    v_new = max(v + a * DT, 0.0)
    return x + v_new * DT, v_new


# --------------------------------------------------------------------------- scenarios
def test_free_road_cruises_at_v0():
    mpc = EcoMpc(PT)
    res = mpc.solve(MpcInput(0.0, 0.0, P.speed_max_mps, 0.0))
    assert res.success, res.message
    assert res.regime == "free"
    assert np.max(np.abs(res.accels_mps2[:2])) < 0.02
    assert np.max(np.abs(res.accels_mps2)) < 0.15
    assert np.min(res.speeds_mps) > P.speed_max_mps - 0.5
    # closed loop: stays at v0
    x, v, a, t = 0.0, P.speed_max_mps, 0.0, 0.0
    for _ in range(10):
        res = mpc.solve(MpcInput(t, x, v, a))
        for k in range(2):
            a = res.accels_mps2[k]
            x, v = step_sumo(x, v, a)
            t += DT
            assert abs(a) < 0.02 and v > P.speed_max_mps - 0.05


def test_paper_objective_without_terminal_term_sheds_speed():
    """Why ``terminal_kinetic_energy`` exists: the verbatim eqobjective2 rewards ending
    the horizon slow (sum of k_m m a v), so even on a free road the plan slows down."""
    pure = EcoMpc(dataclasses.replace(PT, terminal_kinetic_energy=False))
    res = pure.solve(MpcInput(0.0, 0.0, P.speed_max_mps, 0.0))
    assert res.success
    assert res.speeds_mps[-1] < P.speed_max_mps - 1.0


@pytest.mark.parametrize("line,t_green,v0", [(200.0, 20.0, 15.0),  # red now, green in 20 s
                                             (300.0, 42.0, 13.0)])  # next green out of reach
def test_red_light_approach_no_leader(line, t_green, v0):
    spat = fixed_time_spat(line, t_green)
    mpc = EcoMpc(PT)
    x, v, a, t = 0.0, v0, 0.0, 0.0
    log = []
    while t < t_green + 15.0:
        res = mpc.solve(MpcInput(t, x, v, a, spat=spat))
        assert res.success, res.message
        for k in range(2):
            a = res.accels_mps2[k]
            x_new, v_new = step_sumo(x, v, a)
            log.append((t, x, v, a, t + DT, x_new))
            x, v, t = x_new, v_new, t + DT
    log = np.array(log)
    crossed = np.nonzero((log[:, 1] <= line) & (log[:, 5] > line))[0]
    assert crossed.size == 1
    i = crossed[0]
    t_cross = log[i, 0] + DT * (line - log[i, 1]) / (log[i, 5] - log[i, 1])
    assert spat.state_at(t_cross) == GREEN and spat.state_at(log[i, 0]) in (GREEN, RED)
    assert np.all(log[log[:, 0] < t_green, 5] <= line)  # never past the line during red
    assert t_green <= t_cross <= t_green + 4.0  # arrives near the start of green
    approach = log[log[:, 0] < t_green]
    assert np.all(approach[:, 3] <= 0.3) and np.min(approach[:, 3]) > -1.5  # smooth
    assert np.max(np.abs(np.diff(approach[:, 3]))) < 0.5  # small jerk
    assert np.min(approach[:, 2]) > 3.0  # slows down instead of stopping


def _crossing_time(params, line, t_green, v0):
    spat = fixed_time_spat(line, t_green)
    mpc = EcoMpc(params)
    x, v, a, t = 0.0, v0, 0.0, 0.0
    while t < t_green + 30.0:
        res = mpc.solve(MpcInput(t, x, v, a, spat=spat))
        for k in range(2):
            a = res.accels_mps2[k]
            x_new, v_new = step_sumo(x, v, a)
            if x <= line < x_new:
                return t + DT * (line - x) / (x_new - x)
            x, v, t = x_new, v_new, t + DT
    return None


def test_without_arrival_target_the_plan_crawls_to_the_end_of_green():
    """Why ``arrival_target`` exists: with only v_optimal from the latest feasible
    arrival, the time-summed power makes the CAV crawl and reach the line late in the
    green (here green 42-62 s); with it, shortly after the green starts."""
    late = _crossing_time(dataclasses.replace(PT, arrival_target=False), 300.0, 42.0, 13.0)
    early = _crossing_time(PT, 300.0, 42.0, 13.0)
    assert late is not None and late > 42.0 + 10.0
    assert early is not None and 42.0 <= early <= 46.0


def _closed_loop_leader(prediction, seconds=14.0):
    """Leader braking at 4.5 m/s^2 to a stop 1 s in; MPC + supervisor in the loop."""
    x0_leader = 25.0 + LEN  # 25 m gap = d_min + h_min v0

    def leader(t):
        return braking_leader(t, x0_leader, 15.0, 1.0, 4.5)

    mpc = EcoMpc(PT)
    sup = ControlSupervisor(SupervisorParams(check=PlanCheckParams(solve_timeout_s=5.0)))
    x, v, a, t = 0.0, 15.0, 0.0, 0.0
    gaps, modes = [], []
    for step in range(int(seconds / DT)):
        xl, vl = leader(t)
        gap = float(xl) - LEN - x
        gaps.append(gap)
        ego = EgoState(time_s=t, position_m=x, speed_mps=v, accel_mps2=a, has_leader=True, gap_m=gap,
                       leader_speed_mps=float(vl))
        if step % 2 == 0:
            if prediction == "perfect":
                traj = trajectory(t, leader)
            else:  # constant-speed extrapolation of the measurement: wrong while braking
                traj = trajectory(t, lambda ts: (float(xl) + float(vl) * (ts - t),
                                                 np.full(ts.shape, float(vl))))
            res = mpc.solve(MpcInput(t, x, v, a, leader=traj))
            dec = sup.decide(t, ego, InputAges(0.0, 0.0, None), res)
        else:
            dec = sup.decide(t, ego, InputAges(DT, 0.0, None), None)
        modes.append(dec.mode)
        a = dec.accel_mps2
        assert P.accel_min_mps2 - 1e-9 <= a <= P.accel_max_mps2 + 1e-9
        x, v = step_sumo(x, v, a)
        t += DT
    xl, _ = leader(t)
    gaps.append(float(xl) - LEN - x)
    return np.array(gaps), modes


@pytest.mark.parametrize("prediction", ["perfect", "constant_speed"])
def test_leader_braking_hard_keeps_min_gap(prediction):
    gaps, modes = _closed_loop_leader(prediction)
    assert np.min(gaps) >= P.gap_min_m - 1e-6, (np.min(gaps), modes)
    if prediction == "constant_speed":
        # the wrong prediction (and no measured leader in the MPC's input) gave an unsafe
        # plan: rejected, and the filter or the safe law applied instead
        assert FALLBACK in modes or FILTERED in modes


def test_leader_absent_part_of_the_horizon():
    ts = DT * np.arange(N + 1)
    present = ts < 4.0  # e.g. the leader leaves the lane 4 s ahead (SOURCE_NONE after)
    traj = PrecedingTrajectory(ts, 40.0 + 12.0 * ts, np.full(N + 1, 12.0), np.zeros(N + 1),
                               present=present)
    prob = build_problem(MpcInput(0.0, 0.0, 14.0, leader=traj), P)
    rows = prob.block("gap_min")
    assert rows.stop - rows.start == int(np.sum(present[1:]))
    assert EcoMpc(PT).solve(MpcInput(0.0, 0.0, 14.0, leader=traj)).success


def test_leader_braking_plan_respects_gap_constraints():
    ts = DT * np.arange(N + 1)
    traj = trajectory(0.0, lambda t: braking_leader(t, 25.0 + LEN, 15.0, 1.0, 4.5))
    res = EcoMpc(PT).solve(MpcInput(0.0, 0.0, 15.0, 0.0, leader=traj))
    assert res.success
    xl, _ = braking_leader(ts, 25.0 + LEN, 15.0, 1.0, 4.5)
    gap = xl - LEN - res.positions_m
    assert np.all(gap >= P.gap_floor_m - 1e-6)
    needed = P.gap_min_m + P.time_headway_min_s * res.speeds_mps[1:] - res.slack_min_gap_m
    assert np.all(gap[1:] >= needed - 1e-4)  # eqdmin with its slack, sigma = 0


# --------------------------------------------------------------------------- random
def _random_input(rng, kind):
    v0 = rng.uniform(3.0, 15.0)
    a_last = rng.uniform(-1.0, 1.0)
    t0 = rng.uniform(0.0, 100.0)
    leader = spat = None
    if kind in ("leader", "leader_spat"):
        gap = rng.uniform(P.gap_min_m + P.time_headway_min_s * v0 + 2.0, 60.0)
        vl, acc = rng.uniform(0.0, 15.0), rng.uniform(-2.0, 0.5)
        leader = trajectory(t0, lambda ts: braking_leader(ts - t0, gap + LEN, vl, 0.0,
                                                          max(-acc, 1e-3), 0.0) if acc < 0
                            else ((gap + LEN) + vl * (ts - t0), np.full(ts.shape, vl)),
                            rng.uniform(0.0, 1.0), rng.uniform(0.0, 0.3))
    if kind in ("spat", "leader_spat"):
        dist = rng.uniform(40.0, 340.0)
        spat = fixed_time_spat(dist, t0 + rng.uniform(-20.0, 22.0))
    return MpcInput(t0, 0.0, v0, a_last, leader=leader, spat=spat)


def _independent_check(inp, res, p=P):
    """All eqcons constraints recomputed from the accelerations alone."""
    tol = 1e-4
    a = res.accels_mps2
    v = inp.ego_speed_mps + DT * np.concatenate(([0.0], np.cumsum(a)))
    x = inp.ego_position_m + DT * np.concatenate(([0.0], np.cumsum(v[:-1])))
    np.testing.assert_allclose(v, res.speeds_mps, atol=1e-9)
    np.testing.assert_allclose(x, res.positions_m, atol=1e-9)
    s1, s2 = res.slack_max_gap, res.slack_min_gap_m
    assert np.all(s1 >= -tol) and np.all(s2 >= -tol)
    assert np.all(a >= p.accel_min_mps2 - tol) and np.all(a <= p.accel_max_mps2 + tol)
    assert np.all(v[1:] >= -tol) and np.all(v[1:] <= p.speed_max_mps + tol)
    t_k = inp.time_s + DT * np.arange(1, N + 1)
    if inp.leader is not None:
        xp, _, sig, _ = inp.leader.sample(t_k)
        gap = xp - x[1:]
        need = p.gap_min_m + p.time_headway_min_s * v[1:] + p.confidence_beta * sig
        assert np.all(gap + s2 >= need - tol)  # eqdmin
        assert np.all(gap[1:] >= p.gap_floor_m - tol)  # hard floor
    if res.regime == "free":
        if inp.leader is None:
            assert np.all(s1 >= -1e-12)  # the slack's bound, to round-off (the QP's bounds)
    else:
        line = inp.spat.stop_line_m

        def d_at(t):
            tau = t - inp.time_s
            k = int(min(max(np.floor(tau / DT), 0), N))
            return x[k] + v[k] * (tau - k * DT)
        if res.t_green_s is not None and res.t_green_s > inp.time_s + DT:
            assert d_at(res.t_green_s) <= line - 0.05 + tol  # eqdsig left
        if res.t_red_s is not None and res.t_red_s > inp.time_s + DT:
            assert d_at(res.t_red_s) >= line + p.stop_line_margin_m - tol  # eqdsig right
        # no crossing while the known phase is not green
        idx = np.nonzero(x > line)[0]
        if idx.size and idx[0] > 0:
            k = idx[0]
            t_cross = inp.time_s + DT * (k - 1 + (line - x[k - 1]) / (x[k] - x[k - 1]))
            assert inp.spat.state_at(t_cross) == GREEN


def _is_feasible(inp):
    """Every row of eqcons is linear in z: an LP decides feasibility exactly.  The
    safe set's stopping-distance rows (a v^2 term) are soft here (no measured leader,
    only the predicted one, with slack s2), so they never decide feasibility."""
    prob = build_problem(inp, P)
    if prob.signal is not None and prob.signal.status == "unavoidable":
        return False
    r = prob.rows.stacked()
    linear = r["cq"] == 0.0
    assert np.all(r["scol"][~linear] >= 0), "a hard quadratic row in a random instance"
    G = prob.jacobian(np.zeros(prob.n_z))[linear]
    h = prob.constraints(np.zeros(prob.n_z))[linear]  # c(z) = G z + h on the linear rows
    lo, hi = prob.bound_arrays()
    lp = linprog(np.zeros(prob.n_z), A_ub=-G, b_ub=h - 1e-6,
                 bounds=list(zip(lo, np.where(np.isfinite(hi), hi, None))), method="highs")
    return lp.status == 0


def test_random_feasible_instances_satisfy_all_constraints():
    rng = np.random.default_rng(20240611)
    mpc = EcoMpc(PT)
    solved = 0
    for i in range(48):
        kind = ("free", "leader", "spat", "leader_spat")[i % 4]
        inp = _random_input(rng, kind)
        if not _is_feasible(inp):
            continue  # e.g. a signal dilemma: no plan exists (the supervisor falls back)
        res = mpc.solve(inp, use_warm_start=False)
        assert res.success, (kind, res.message)
        assert res.max_violation <= P.constraint_tol
        _independent_check(inp, res)
        solved += 1
    assert solved >= 36


# --------------------------------------------------------------------------- gradients
def _gradient_cases():
    ts = DT * np.arange(N + 1)
    lead = PrecedingTrajectory(ts + 3.0, 30.0 + 11.0 * ts, np.full(N + 1, 11.0),
                               0.3 + 0.1 * ts)
    return {
        "free_leader": MpcInput(3.0, 0.0, 13.0, 0.4, leader=lead),
        "spat_leader": MpcInput(3.0, 0.0, 13.0, -0.2, leader=lead,
                                spat=fixed_time_spat(150.0, 10.0)),
        "spat_green_now_ramp": MpcInput(3.0, 0.0, 4.0, 0.0,
                                        spat=fixed_time_spat(10.0, -2.0)),
        "spat_red": MpcInput(3.0, 0.0, 15.0, 0.0, spat=fixed_time_spat(180.0, 21.0)),
        # the safe set's rows against the measured leader (hard) and the predicted one
        "measured_leader": MpcInput(3.0, 0.0, 13.0, 0.4, leader=lead, measured_gap_m=24.0,
                                    measured_leader_speed_mps=11.0),
        # a queue ahead of a red: the arrival waits for it and the terminal credit is capped
        "spat_queue": MpcInput(3.0, 0.0, 15.0, 0.0, spat=fixed_time_spat(180.0, 21.0),
                               vehicles_ahead=8.0),
    }


@pytest.mark.parametrize("case", list(_gradient_cases()))
@pytest.mark.parametrize("terminal", [True, False])
def test_objective_gradient_matches_finite_differences(case, terminal):
    p = dataclasses.replace(P, terminal_kinetic_energy=terminal)
    prob = build_problem(_gradient_cases()[case], p)
    rng = np.random.default_rng(7)
    active = 0
    for guess in (rng.uniform(-2.0, 2.0, N), rng.uniform(-2.0, 2.0, N), np.full(N, -0.8)):
        z = prob.initial_point(guess)
        z[N:] += rng.uniform(0.0, 2.0, prob.n_z - N)
        g = prob.gradient(z)
        err = check_grad(prob.objective, prob.gradient, z, epsilon=1e-6)
        assert err <= 1e-5 * max(1.0, np.linalg.norm(g)), (case, err)
        active += prob.arrival_deficit(*prob.dyn.states(z[:N], prob.x0, prob.v0)) > 0.0
    if case.startswith("spat_leader") or case == "spat_red":
        assert active, "the arrival-target term was not exercised"
    if case == "spat_queue":
        assert prob._v_cap is not None and prob._v_cap < P.speed_max_mps


@pytest.mark.parametrize("case", list(_gradient_cases()))
def test_every_constraint_jacobian_matches_finite_differences(case):
    prob = build_problem(_gradient_cases()[case], P)
    rng = np.random.default_rng(11)
    z = prob.initial_point(rng.uniform(-2.0, 2.0, N))
    z[N:] += rng.uniform(0.0, 2.0, prob.n_z - N)
    jac = prob.jacobian(z)
    assert jac.shape == (prob.n_constraints, prob.n_z)
    assert len(prob.block_names) >= 3
    for name in prob.block_names:
        rows = prob.block(name)
        num = np.array([approx_fprime(z, lambda zz, r=r: prob.constraints(zz)[r], 1e-6)
                        for r in range(rows.start, rows.stop)])
        np.testing.assert_allclose(jac[rows], num, atol=1e-5, err_msg=f"{case}:{name}")


def test_expected_constraint_blocks_per_regime():
    cases = _gradient_cases()
    free = build_problem(cases["free_leader"], P)
    assert {"speed_max", "speed_min", "gap_min", "gap_floor", "gap_max"} <= set(free.block_names)
    assert "v_optimal" not in free.block_names
    spat = build_problem(cases["spat_leader"], P)
    assert spat.regime == "spat"
    assert {"gap_min", "v_optimal", "signal_green", "signal_red"} <= set(spat.block_names)
    assert "gap_max" not in spat.block_names  # eqcons: eqdmax replaced by eqspdspat
    safe = build_problem(cases["measured_leader"], P)
    assert {"safe_gap_mpc", "safe_gap_sumo", "safe_room_mpc", "safe_room_sumo",
            "safe_room_predicted"} <= set(safe.block_names) and not safe.is_linear
    assert free.is_linear or "safe_room_predicted" in free.block_names
    ramp = build_problem(cases["spat_green_now_ramp"], P)
    assert ramp.signal.ramp_up and "signal_green" not in ramp.block_names
    assert np.all(np.diff(ramp.signal.v_lower_mps) >= -1e-12)  # uniform increase
    assert ramp.signal.v_lower_mps[-1] == pytest.approx(P.speed_max_mps)


def test_finite_difference_mode_finds_the_same_plan():
    inp = _gradient_cases()["spat_leader"]
    ra = EcoMpc(PT, gradients="analytic").solve(inp)
    rf = EcoMpc(PT, gradients="fd").solve(inp)
    assert ra.success and rf.success
    assert rf.gradients == "fd" and rf.n_function_evals > 5 * ra.n_function_evals
    np.testing.assert_allclose(ra.accels_mps2, rf.accels_mps2, atol=5e-3)


# --------------------------------------------------------------------------- plumbing
def test_warm_start_is_the_shifted_previous_plan():
    mpc = EcoMpc(PT)
    plan = np.linspace(-1.0, 1.0, N)
    mpc.remember(10.0, plan)
    ws = mpc.warm_start(11.0)  # two steps later
    np.testing.assert_allclose(ws[:-2], plan[2:])
    np.testing.assert_allclose(ws[-2:], plan[-1])
    assert mpc.warm_start(10.0 + N * DT) is None
    mpc.reset()
    assert mpc.warm_start(11.0) is None


def test_bad_inputs_do_not_raise():
    mpc = EcoMpc(PT)
    res = mpc.solve(MpcInput(0.0, 0.0, float("nan"), 0.0))
    assert not res.success and res.status == STATUS_BAD_INPUT
    ts = DT * np.arange(N + 1)
    bad = PrecedingTrajectory(ts, np.full(N + 1, np.nan), np.zeros(N + 1), np.zeros(N + 1))
    res = mpc.solve(MpcInput(0.0, 0.0, 10.0, 0.0, leader=bad))
    assert not res.success and res.status == STATUS_BAD_INPUT


def test_signal_dilemma_is_reported_not_solved():
    # 15 m/s, 10 m before the line, red from now on for 20 s: cannot stop, cannot pass
    spat = SpatInfo(10.0, (PhaseInterval(RED, -1.0, 20.0), PhaseInterval(GREEN, 20.0, 40.0)))
    res = EcoMpc(PT).solve(MpcInput(0.0, 0.0, 15.0, 0.0, spat=spat))
    assert not res.success and res.status == STATUS_NOT_SOLVED


def test_signal_out_of_range_or_behind_uses_free_regime():
    spat = fixed_time_spat(P.spat_range_m + 10.0, 5.0)
    assert build_problem(MpcInput(0.0, 0.0, 12.0, spat=spat), P).regime == "free"
    behind = fixed_time_spat(-5.0, 5.0)
    assert build_problem(MpcInput(0.0, 0.0, 12.0, spat=behind), P).regime == "free"


def test_timeout_is_reported(monkeypatch):
    slow = EcoMpc(dataclasses.replace(P, timeout_s=0.0))
    ts = DT * np.arange(N + 1)
    lead = PrecedingTrajectory(ts, 30.0 + 11.0 * ts, np.full(N + 1, 11.0), 0.3 + 0 * ts)
    res = slow.solve(MpcInput(0.0, 0.0, 15.0, 1.0, leader=lead), use_warm_start=False)
    assert not res.success and res.status == STATUS_TIMEOUT


@pytest.mark.parametrize("solver", ["slsqp", "sqp"])
def test_solver_exception_is_caught(monkeypatch, solver):
    def boom(*args, **kwargs):
        raise FloatingPointError("synthetic")
    patch_solver(monkeypatch, solver, lambda real: boom)
    res = EcoMpc(dataclasses.replace(PT, solver=solver)).solve(MpcInput(0.0, 0.0, 15.0, 0.0))
    assert not res.success and "synthetic" in res.message


def test_a_green_the_safe_set_cannot_make_is_given_up_for_the_next():
    """70 m before the line at 8.6 m/s, the green ending 5.5 s from now, the measured
    leader 13.5 m ahead at 9.9 m/s and predicted to speed up (so it clears the line): the
    line is reachable with full acceleration, but not while keeping the safe set behind
    that leader (about +1 m/s^2 at most).  The first solve is infeasible; the MPC then
    plans for the next green and stops before the line."""
    spat = SpatInfo(70.0, (PhaseInterval(GREEN, -10.0, 6.0), PhaseInterval(YELLOW, 6.0, 8.0),
                           PhaseInterval(RED, 8.0, 28.0), PhaseInterval(GREEN, 28.0, 48.0)))
    ts = DT * np.arange(N + 1)
    lead = PrecedingTrajectory(ts, 13.5 + 9.9 * ts + 0.5 * 1.5 * np.minimum(ts, 3.4) ** 2,
                               9.9 + 1.5 * np.minimum(ts, 3.4), np.zeros(N + 1))
    inp = MpcInput(0.0, 0.0, 8.6, 0.0, leader=lead, spat=spat, measured_gap_m=13.5,
                   measured_leader_speed_mps=9.9)
    first = build_problem(inp, P)
    assert first.signal.t_red_s is not None and first.signal.t_red_s <= 6.0
    res = EcoMpc(PT).solve(inp, use_warm_start=False)
    assert res.feasible and res.info.get("next_green")
    assert np.all(res.positions_m < 70.0)  # waits for the green at 28 s
