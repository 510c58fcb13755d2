"""The MPC's energy objectives, its pace term and the probabilistic cut-in (no rclpy).

``energy_objective="traction"`` must count what the evaluation counts (positive road-load
power, braking recovering the fraction eta), so braking is not free; ``"paper"`` is
eqobjective2's signed power.  The derivatives are analytic: checked against finite
differences here.
"""
import dataclasses

import numpy as np
import pytest

from ecolc_controller.mpc import EcoMpc
from ecolc_controller.mpc_params import MpcParams
from ecolc_controller.mpc_problem import build_problem
from ecolc_controller.mpc_types import MpcInput, compose_cut_in
from ecolc_model.preceding import PrecedingTrajectory

ENERGY_ONLY = dict(w_accel=0.0, w_jerk=0.0, pace_weight=0.0)
TRACTION = MpcParams(energy_objective="traction", recuperation_efficiency=0.0, **ENERGY_ONLY)
PAPER = dataclasses.replace(TRACTION, energy_objective="paper")
DT, N = TRACTION.dt_s, TRACTION.horizon_steps


def _free_problem(p, v0=12.0):
    return build_problem(MpcInput(time_s=0.0, ego_position_m=0.0, ego_speed_mps=v0), p)


def _z(prob, a):
    z = np.zeros(prob.n_z)
    z[:prob.n] = a
    return z


def _dip(depth_mps2=2.0):
    """Cruise 12 m/s, brake to 8 m/s, accelerate back to 12 m/s (4 steps each), cruise."""
    a = np.zeros(N)
    a[4:8], a[8:12] = -depth_mps2, depth_mps2
    return a


def test_traction_objective_counts_positive_power_like_the_evaluation():
    prob = _free_problem(TRACTION)
    a = _dip()
    x, v = prob.dyn.states(a, 0.0, 12.0)
    p_w = prob.power_w(a, v[:-1])
    energy, _ = prob.energy_terms(p_w)
    # softplus overestimates max(P, 0) by at most s log 2 per step, less away from P = 0
    assert np.all(energy >= np.maximum(p_w, 0.0))
    assert np.all(energy - np.maximum(p_w, 0.0) <= TRACTION.traction_smoothing_w * np.log(2.0) + 1e-9)
    far = np.abs(p_w) > 10 * TRACTION.traction_smoothing_w
    assert np.allclose(energy[far], np.maximum(p_w[far], 0.0), atol=1e-3)


def test_recuperation_recovers_the_fraction_eta_of_braking_power():
    p = dataclasses.replace(TRACTION, recuperation_efficiency=0.6)
    prob = _free_problem(p)
    e, de = prob.energy_terms(np.array([-50e3, 50e3]))
    assert e == pytest.approx([-0.6 * 50e3, 50e3], abs=1e-6)
    assert de == pytest.approx([0.6, 1.0], abs=1e-9)


def test_brake_then_reaccelerate_costs_more_than_coasting_to_the_same_point():
    """Same start, same end position and end speed: the dip vs a steady coast-down.

    With the terminal kinetic-energy term both profiles pay for the same end speed, so
    the difference is what braking throws away: the traction objective must charge it.
    """
    dip = _dip()
    prob = _free_problem(TRACTION)
    x_dip, v_dip = prob.dyn.states(dip, 0.0, 12.0)
    # a two-piece profile (a1 over the first half, a2 over the second) that ends at the
    # same position and speed: x_N and v_N are linear in a
    e1, e2 = np.r_[np.ones(N // 2), np.zeros(N // 2)], np.r_[np.zeros(N // 2), np.ones(N // 2)]
    dyn = prob.dyn
    m = np.array([[dyn.Sx[N] @ e1, dyn.Sx[N] @ e2], [dyn.Sv[N] @ e1, dyn.Sv[N] @ e2]])
    rhs = np.array([x_dip[N] - N * DT * 12.0, v_dip[N] - 12.0])
    a1, a2 = np.linalg.solve(m, rhs)
    coast = a1 * e1 + a2 * e2
    x_c, v_c = dyn.states(coast, 0.0, 12.0)
    assert x_c[N] == pytest.approx(x_dip[N]) and v_c[N] == pytest.approx(v_dip[N])
    assert abs(a1) < 0.6 and abs(a2) < 0.6   # gentle: a coast-down and a mild pick-up
    j_dip = prob.objective_unscaled(_z(prob, dip))
    j_coast = prob.objective_unscaled(_z(prob, coast))
    # the dip brakes 4 steps at -2 m/s^2 from 12 to 8 m/s: k_m m a v dt ~ 68 kJ thrown away
    assert j_dip - j_coast > 0.5 * 68e3 / DT
    # the paper's signed objective refunds braking: there the dip is no dearer
    pp = _free_problem(PAPER)
    assert pp.objective_unscaled(_z(pp, dip)) <= pp.objective_unscaled(_z(pp, coast)) + 1e3


def test_the_issue_example_a_dip_is_dearer_than_cruising_only_under_traction():
    """12 -> 8 -> 12 m/s vs cruising at 12 m/s: the evaluation charges the dip."""
    cruise = np.zeros(N)
    prob, pp = _free_problem(TRACTION), _free_problem(PAPER)
    assert prob.objective_unscaled(_z(prob, _dip())) > prob.objective_unscaled(_z(prob, cruise))
    assert pp.objective_unscaled(_z(pp, _dip())) < pp.objective_unscaled(_z(pp, cruise))


def _leader(t0, x0, v, sigma=1.0, n=11, dt=1.0):
    t = t0 + dt * np.arange(n)
    return PrecedingTrajectory(t, x0 + v * (t - t0), np.full(n, v), np.full(n, sigma))


def _cut_in(t0, k_entry, x0, v, sigma=2.0, n=11, dt=1.0):
    t = t0 + dt * np.arange(n)
    present = np.arange(n) >= k_entry
    pos = np.where(present, x0 + v * (t - t0), np.nan)
    return PrecedingTrajectory(t, pos, np.where(present, v, np.nan),
                               np.where(present, sigma, np.nan), present=present)


CASES = {
    "free": MpcInput(time_s=0.0, ego_position_m=0.0, ego_speed_mps=11.0, last_accel_mps2=0.3),
    "leader_pace": MpcInput(time_s=0.0, ego_position_m=0.0, ego_speed_mps=10.0,
                            leader=_leader(0.0, 60.0, 11.0)),
    "cut_in": MpcInput(time_s=0.0, ego_position_m=0.0, ego_speed_mps=12.0,
                       leader=_leader(0.0, 80.0, 13.0), cut_in=_cut_in(0.0, 3, 45.0, 9.0),
                       cut_in_probability=0.4),
}


@pytest.mark.parametrize("objective,eta", [("traction", 0.0), ("traction", 0.6), ("paper", 0.0)])
@pytest.mark.parametrize("case", sorted(CASES))
def test_gradient_matches_finite_differences(case, objective, eta):
    p = dataclasses.replace(MpcParams(), energy_objective=objective, recuperation_efficiency=eta,
                            pace_weight=50.0)
    prob = build_problem(CASES[case], p)
    rng = np.random.default_rng(7)
    for _ in range(3):
        z = np.concatenate([rng.uniform(-2.0, 1.5, prob.n), rng.uniform(0.0, 2.0, prob.n_z - prob.n)])
        g = prob.gradient(z)
        fd = np.empty_like(z)
        h = 1e-6
        for i in range(z.size):
            e = np.zeros_like(z)
            e[i] = h
            fd[i] = (prob.objective(z + e) - prob.objective(z - e)) / (2 * h)
        assert np.allclose(g, fd, rtol=1e-4, atol=1e-5 * max(1.0, np.abs(fd).max()))
    if case == "cut_in":
        assert "gap_min_cut_in" in prob.block_names and prob.use_s3
    if case == "leader_pace":
        x, v = prob.dyn.states(np.zeros(prob.n), 0.0, 10.0)
        assert np.any(prob.pace_excess(x, v) > 0.0)   # 60 m open: the pace term is active


def test_pace_term_closes_an_open_gap():
    inp = CASES["leader_pace"]
    base = dataclasses.replace(MpcParams(), timeout_s=5.0)
    lazy = EcoMpc(dataclasses.replace(base, pace_weight=0.0)).solve(inp)
    keen = EcoMpc(dataclasses.replace(base, pace_weight=200.0)).solve(inp)
    assert lazy.feasible and keen.feasible
    assert keen.positions_m[-1] > lazy.positions_m[-1] + 2.0


def test_low_probability_cut_in_changes_the_plan_less_than_a_high_probability_one():
    """A cut-in predicted 20 m ahead in 3 s, slower than the measured leader far ahead."""
    p = dataclasses.replace(MpcParams(), timeout_s=5.0, cut_in_mode="probabilistic")
    leader = _leader(0.0, 90.0, 13.0)
    entrant = _cut_in(0.0, 3, 38.0, 8.0)
    base = dict(time_s=0.0, ego_position_m=0.0, ego_speed_mps=12.0, leader=leader)
    none = EcoMpc(p).solve(MpcInput(**base))
    plans = {pr: EcoMpc(p).solve(MpcInput(**base, cut_in=entrant, cut_in_probability=pr))
             for pr in (0.1, 0.9)}
    assert none.feasible and all(r.feasible for r in plans.values())
    change = {pr: np.abs(r.accels_mps2 - none.accels_mps2).sum() for pr, r in plans.items()}
    assert change[0.9] > 1.0                 # a likely cut-in makes the CAV ease off
    assert change[0.1] < 0.5 * change[0.9]   # an unlikely one much less
    assert plans[0.9].positions_m[-1] < plans[0.1].positions_m[-1]
    # probability 0: the entrant is ignored, the plan is the one without it
    zero = EcoMpc(p).solve(MpcInput(**base, cut_in=entrant, cut_in_probability=0.0))
    assert np.allclose(zero.accels_mps2, none.accels_mps2)


def test_replace_mode_composes_the_cut_in_over_the_leader_from_its_entry():
    leader, entrant = _leader(0.0, 90.0, 13.0), _cut_in(0.0, 3, 38.0, 8.0)
    c = compose_cut_in(leader, entrant)
    assert np.array_equal(c.position_m[:3], leader.position_m[:3])
    assert np.array_equal(c.position_m[3:], entrant.position_m[3:])
    assert np.array_equal(c.sigma_m[3:], entrant.sigma_m[3:]) and c.present.all()
    assert compose_cut_in(None, entrant) is entrant and compose_cut_in(leader, None) is leader
