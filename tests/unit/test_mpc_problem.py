"""The MPC's equations at hand-computed points (paper "Optimal control").

Each test evaluates one equation of the program that :func:`build_problem` assembles
(eqobjective2, eqdmax, eqspdspat, eqdsig, the regime switch of eqcons) at a point small
enough to compute by hand; the arithmetic is in the comments. These are the paper's
objective and constraints as implemented, not checked against themselves (unlike the
finite-difference tests in ``test_mpc.py``, which compare two codings of the same rows).
"""
import dataclasses

import numpy as np
import pytest

from ecolc_controller.mpc_types import MpcInput
from ecolc_model.preceding import PrecedingTrajectory
from ecolc_model.signal import GREEN, RED, YELLOW, PhaseInterval, SpatInfo
from ecolc_controller.mpc_params import MpcParams
from ecolc_controller.mpc_problem import build_problem
from ecolc_controller.signal_plan import plan_signal

# The paper variant (signed power, cut-in replaces the leader, no pace term): what these
# hand-computed values are for; test_mpc_problem_objective covers the traction objective.
P = MpcParams(energy_objective="paper", cut_in_mode="replace", pace_weight=0.0)
DT = P.dt_s
N = P.horizon_steps


# ---------------------------------------------------------------- eqobjective2
#: A 2-step horizon and a vehicle with round numbers:
#:   c3 = 0.5 rho C_D A = 0.5 * 1.2 * 0.5 * 2 = 0.6 W s^3/m^3
#:   cr = (C_RR + Z) m g = (0.01 + 0) * 1000 * 10 = 100 N
#:   cm = k_m m = 1.0 * 1000 = 1000 kg
#:   w1 = 3000, w2 = 150, w3 = w4 = 0.05 * w1 = 150 (the defaults)
SMALL = dataclasses.replace(P, horizon_steps=2, mass_kg=1000.0, rotating_mass_factor=1.0,
                            rolling_resistance=0.01, road_grade=0.0, gravity_mps2=10.0,
                            drag_coefficient=0.5, frontal_area_m2=2.0, air_density_kgpm3=1.2,
                            arrival_target=False)


def test_paper_objective_at_a_hand_computed_point():
    p = dataclasses.replace(SMALL, terminal_kinetic_energy=False)   # the paper's J verbatim
    prob = build_problem(MpcInput(0.0, 0.0, 10.0, 0.5), p)   # free road: s1 (eqdmax), no s2
    assert prob.regime == "free" and prob.use_s1 and not prob.use_s2
    assert (prob.c3, prob.cr, prob.cm) == pytest.approx((0.6, 100.0, 1000.0))
    # a = (1, -2), s1 = (0.4, 0) [stored / slack_unit 5], a(-1) = 0.5, v0 = 10
    z = np.array([1.0, -2.0, 0.4 / p.slack_unit, 0.0])
    # v(0) = 10, v(1) = 10 + 0.5 * 1 = 10.5
    # k = 0: 0.6 * 10^3   + 100 * 10   + 1000 * 1 * 10     =    600 +  1000 + 10000 =  11600
    # k = 1: 0.6 * 10.5^3 + 100 * 10.5 + 1000 * (-2) * 10.5 = 694.575 + 1050 - 21000 = -19255.425
    # w1 (1^2 + 2^2) = 3000 * 5 = 15000
    # w2 ((1 - 0.5)^2 + (-2 - 1)^2) = 150 * 9.25 = 1387.5
    # w3 (0.4^2 + 0^2) = 150 * 0.16 = 24
    # J = 11600 - 19255.425 + 15000 + 1387.5 + 24 = 8756.075
    assert prob.objective_unscaled(z) == pytest.approx(8756.075, abs=1e-9)
    assert prob.objective(z) == pytest.approx(8756.075 / p.cost_scale, abs=1e-12)
    # our terminal term adds cm (v_max^2 - v(2)^2) / (2 dt), v(2) = 10.5 - 0.5 * 2 = 9.5:
    # 1000 * (225 - 90.25) / 1.0 = 134750
    with_terminal = build_problem(MpcInput(0.0, 0.0, 10.0, 0.5), SMALL)
    assert with_terminal.objective_unscaled(z) == pytest.approx(8756.075 + 134750.0, abs=1e-9)


def test_paper_objective_counts_the_min_gap_slack_with_w4():
    p = dataclasses.replace(SMALL, terminal_kinetic_energy=False)
    ts = np.array([0.0, 0.5, 1.0])
    leader = PrecedingTrajectory(ts, 40.0 + 10.0 * ts, np.full(3, 10.0), np.zeros(3))
    prob = build_problem(MpcInput(0.0, 0.0, 10.0, 0.0, leader=leader), p)
    assert prob.use_s1 and prob.use_s2
    # a = 0, s1 = 0, s2 = (1, 2): powers 2 * (600 + 1000) = 3200; w4 (1 + 4) = 150 * 5 = 750
    z = np.zeros(prob.n_z)
    z[prob.off_s2:prob.off_s2 + 2] = np.array([1.0, 2.0]) / p.slack_unit
    assert prob.objective_unscaled(z) == pytest.approx(3200.0 + 750.0, abs=1e-9)


# ---------------------------------------------------------------- eqdmax
def test_eqdmax_against_the_virtual_free_flow_leader():
    # no leader, free road: d(k) >= x0 + d_max + D(k) - d_max - s1(k), where the virtual
    # leader starts d_max = 5 * 15 = 75 m ahead and ramps from v0 = 10 m/s to 15 m/s at
    # 15 / 10 = 1.5 m/s^2; its Euler distance D(k) = dt * sum_{j<k} min(15, 10 + 1.5 j dt):
    # D(1) = 0.5 * 10 = 5, D(2) = 5 + 0.5 * 10.75 = 10.375, D(3) = 10.375 + 0.5 * 11.5 = 16.125
    prob = build_problem(MpcInput(0.0, 0.0, 10.0), P)
    assert P.d_max_m == 75.0 and P.ramp_up_rate_mps2 == 1.5
    rows = prob.block("gap_max")
    z = np.zeros(prob.n_z)                 # a = 0: d(k) = 10 * 0.5 * k = 5 k
    c = prob.constraints(z)[rows]
    # c(k) = d(k) + s1(k) - D(k): 5 - 5 = 0, 10 - 10.375 = -0.375, 15 - 16.125 = -1.125
    np.testing.assert_allclose(c[:3], [0.0, -0.375, -1.125], atol=1e-12)
    z[prob.off_s1 + 1] = 0.375 / P.slack_unit   # s1(2) = 0.375 m closes the gap exactly
    assert prob.constraints(z)[rows][1] == pytest.approx(0.0, abs=1e-12)


def test_eqdmax_against_a_real_leader_with_uncertainty():
    # leader rear at 30 + 10 t (front 35 + 10 t, length 5), sigma = 2 m, beta = 1:
    # d(k) >= d_p(k) + beta sigma - d_max - s1 -> c(k) = 5 k - (30 + 5 k) - 2 + 75 = 43
    ts = DT * np.arange(N + 1)
    leader = PrecedingTrajectory(ts, 35.0 + 10.0 * ts, np.full(N + 1, 10.0), np.full(N + 1, 2.0),
                                 length_m=5.0)
    prob = build_problem(MpcInput(0.0, 0.0, 10.0, leader=leader), P)
    c = prob.constraints(np.zeros(prob.n_z))[prob.block("gap_max")]
    np.testing.assert_allclose(c, 43.0, atol=1e-9)
    # eqdmin on the same point: d(k) <= d_p - beta sigma - (d_min + h_min v) + s2
    # -> c(k) = (30 + 5 k) - 2 - (2.5 + 1.5 * 10) - 5 k = 10.5
    c_min = prob.constraints(np.zeros(prob.n_z))[prob.block("gap_min")]
    np.testing.assert_allclose(c_min, 10.5, atol=1e-9)


# ---------------------------------------------------------------- eqspdspat, eqdsig
#: stop line at 200 m: red until 10 s, green 10-40 s, yellow 40-43 s, red after
SPAT = SpatInfo(200.0, (PhaseInterval(RED, -10.0, 10.0), PhaseInterval(GREEN, 10.0, 40.0),
                        PhaseInterval(YELLOW, 40.0, 43.0), PhaseInterval(RED, 43.0, 80.0)))


def test_eqspdspat_v_optimal_from_the_critical_time():
    # CAV at 0 m, 10 m/s, t0 = 0. Through = 0.5 m past the line: d_pass = 200.5 m.
    # Critical time = green end - 0.5 s margin = 39.5 s (reachable: full throttle gets
    # there long before). v_optimal = (200.5 - 0) / (39.5 - 0) = 5.0759... m/s
    plan = plan_signal(0.0, 0.0, 10.0, SPAT, None, P)
    assert plan.status == "target_green"
    assert plan.v_optimal_mps == pytest.approx(200.5 / 39.5, abs=1e-12)
    assert plan.v_optimal_mps == pytest.approx(5.0759, abs=1e-4)
    # not green now: no ramp-up; the cap min(15, 10 + 1.5 t) >= 10 never binds
    assert not plan.ramp_up
    np.testing.assert_allclose(plan.v_lower_mps, 200.5 / 39.5, atol=1e-12)
    # eqdsig times: t_green = start of the green, t_red = the critical time
    assert plan.t_green_s == 10.0 and plan.t_red_s == 39.5
    # stop position: full braking from 10 m/s ends at 13.75 m, far before the line,
    # so d(t_green) <= d_signal - 0.5 = 199.5 m
    assert plan.stop_position_m == pytest.approx(199.5, abs=1e-12)


def test_eqspdspat_and_eqdsig_rows_on_a_hand_computed_plan():
    prob = build_problem(MpcInput(0.0, 0.0, 10.0, spat=SPAT), P)
    assert prob.regime == "spat" and "gap_max" not in prob.block_names
    z = np.zeros(prob.n_z)
    z[:N] = 0.2                     # a = 0.2: v(k) = 10 + 0.1 k
    c = prob.constraints(z)
    # eqspdspat: v(k) - v_optimal + s1 >= 0; k = 1: 10.1 - 200.5 / 39.5 = 5.02405...
    v_opt = 200.5 / 39.5
    np.testing.assert_allclose(c[prob.block("v_optimal")], 10.0 + 0.1 * np.arange(1, N + 1) - v_opt,
                               atol=1e-12)
    # d(20) = 0.5 * sum_{j<20} (10 + 0.1 j) = 0.5 * (200 + 0.1 * 190) = 109.5 m, v(20) = 12 m/s
    # eqdsig green (t = 10 s = step 20): 199.5 - d(10) = 199.5 - 109.5 = 90
    (green,) = c[prob.block("signal_green")]
    assert green == pytest.approx(90.0, abs=1e-9)
    # eqdsig red (t = 39.5 s, beyond the horizon: d = d(20) + v(20) (39.5 - 10)):
    # 109.5 + 12 * 29.5 - 200.5 = 109.5 + 354 - 200.5 = 263
    (red,) = c[prob.block("signal_red")]
    assert red == pytest.approx(263.0, abs=1e-9)


def test_eqdsig_a_plan_that_would_run_the_red_violates_the_green_row():
    # CAV at 150 m, 12 m/s, red until 10 s: cruising reaches 150 + 12 * 10 = 270 m by
    # t = 10 s, past the line: the signal_green row is 199.5 - 270 = -70.5 < 0
    prob = build_problem(MpcInput(0.0, 150.0, 12.0, spat=SPAT), P)
    (green,) = prob.constraints(np.zeros(prob.n_z))[prob.block("signal_green")]
    assert green == pytest.approx(199.5 - 270.0, abs=1e-9)


# ---------------------------------------------------------------- eqcons regimes
@pytest.mark.parametrize("ahead_m, regime", [(350.0, "spat"), (350.001, "free"), (349.999, "spat"),
                                              (0.001, "spat"), (0.0, "free")])
def test_eqcons_spat_range_boundary(ahead_m, regime):
    # |d_signal - d(t0)| <= SPaT range (350 m): eqspdspat + eqdsig, else eqdmax; a
    # signal at or behind the front bumper is passed (free road)
    spat = SpatInfo(1000.0 + ahead_m, SPAT.phases)
    prob = build_problem(MpcInput(0.0, 1000.0, 10.0, spat=spat), P)
    assert P.spat_range_m == 350.0
    assert prob.regime == regime
    assert ("gap_max" in prob.block_names) == (regime == "free")
    assert ("v_optimal" in prob.block_names or "signal_green" in prob.block_names) == (regime == "spat")
