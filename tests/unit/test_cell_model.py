"""Unit tests of the modified Payne-Whitham cell model (ecolc_model.cell_model)."""

import numpy as np
import pytest

from ecolc_model import cell_model as cm
from ecolc_model.params import CellModelParams

P = CellModelParams()


def _reference_pw_step(rho, v, dt, p, rho_lc=None, v_lc=None):
    """Straight per-cell transcription of eqs. (eqmodifyrho), (eqmodifyv) with
    zero-gradient ghost cells, one sub-step, no red light, no bound handling."""
    n_lanes, n_cells = rho.shape
    k = dt / p.cell_length_m
    rho_n = np.empty_like(rho)
    v_n = np.empty_like(v)
    for lane in range(n_lanes):
        for j in range(n_cells):
            r, u = rho[lane, j], v[lane, j]
            r_up = rho[lane, j - 1] if j > 0 else r
            u_up = v[lane, j - 1] if j > 0 else u
            r_dn = rho[lane, j + 1] if j + 1 < n_cells else r
            rlc = 0.0 if rho_lc is None else rho_lc[lane, j]
            vlc = 0.0 if v_lc is None else v_lc[lane, j]
            if r <= p.rho_c_veh_per_m:
                ve = p.v0_mps
            else:
                ve = p.c_mps * (p.rho_jam_veh_per_m / r - 1.0)
            rho_n[lane, j] = r - k * (r * u - r_up * u_up) + k * rlc * vlc
            v_n[lane, j] = (u - k * u * (u - u_up) + dt * (ve - u) / p.tau_s
                            - k * p.c0_sq_m2_per_s2 * (r_dn - r) / (r + p.epsilon_veh_per_m)
                            + rlc * vlc * (vlc - u) / (r + p.epsilon_veh_per_m) * k)
    return rho_n, v_n


def test_critical_density_from_paper_values():
    assert P.rho_c_veh_per_m == pytest.approx(0.130 / (15.0 / 10.14 + 1.0))
    assert P.rho_c_veh_per_m == pytest.approx(0.052434, abs=1e-6)


def test_equilibrium_speed_branches():
    ve = cm.equilibrium_speed_mps(np.array([0.0, 0.03, 0.08, 0.13]), P)
    # free branch v0; congested c (rho_jam/rho - 1): 10.14 * (0.13/0.08 - 1) = 6.3375
    np.testing.assert_allclose(ve, [15.0, 15.0, 6.3375, 0.0], atol=1e-9)


def test_hand_computed_single_cell_density_and_speed():
    rho = np.array([[0.02, 0.03, 0.04]])
    v = np.array([[12.0, 10.0, 8.0]])
    r1, v1 = cm.step(rho, v, 0.5, P)
    # eq. (eqmodifyrho), cell 1: 0.03 - (0.5/15)(0.03*10 - 0.02*12) = 0.028
    assert r1[0, 1] == pytest.approx(0.028, abs=1e-12)
    # eq. (eqmodifyv), cell 1: 10 - (1/30)*10*(10-12) + 0.5*(15-10)/1
    #   - (1/30)*100*(0.04-0.03)/(0.03+0.005) = 12.2142857...
    assert v1[0, 1] == pytest.approx(10 + 2 / 3 + 2.5 - 100 * 0.01 / 0.035 / 30, abs=1e-12)
    assert v1[0, 1] == pytest.approx(12.2142857, abs=1e-6)


def test_hand_computed_lane_change_terms():
    rho = np.array([[0.02, 0.03, 0.04]])
    v = np.array([[12.0, 10.0, 8.0]])
    rho_lc = np.array([[0.0, 1.0 / 15.0, 0.0]])      # one vehicle entering cell 1, alpha = 1
    v_lc = np.array([[0.0, 9.0, 0.0]])
    r1, v1 = cm.step(rho, v, 0.5, P, rho_lc=rho_lc, v_lc=v_lc)
    # + (1/30) * (1/15) * 9 = 0.02  ->  0.048
    assert r1[0, 1] == pytest.approx(0.048, abs=1e-12)
    # + (1/15) * 9 * (9 - 10) / 0.035 / 30 = -0.5714286
    assert v1[0, 1] == pytest.approx(12.2142857 - 0.5714286, abs=1e-6)
    # the other cells are untouched by the LC terms
    r0, v0 = cm.step(rho, v, 0.5, P)
    assert r1[0, 0] == r0[0, 0] and v1[0, 2] == v0[0, 2]


def test_reduces_exactly_to_standard_pw_with_zero_lc_density():
    rng = np.random.default_rng(0)
    rho = rng.uniform(0.0, 0.1, (3, 20))
    v = rng.uniform(0.0, 15.0, (3, 20))
    base = cm.step(rho, v, 0.5, P)
    zero = cm.step(rho, v, 0.5, P, rho_lc=np.zeros_like(rho), v_lc=rng.uniform(0, 15, rho.shape))
    assert np.array_equal(base[0], zero[0]) and np.array_equal(base[1], zero[1])
    # and the baseline is the paper's equations (independent transcription)
    p = CellModelParams(flux_limiter=False)
    mine = cm.step(rho, v, 0.5, p)
    ref = _reference_pw_step(rho, v, 0.5, p)
    np.testing.assert_allclose(mine[0], np.clip(ref[0], 0, p.rho_jam_veh_per_m), atol=1e-12)
    np.testing.assert_allclose(mine[1], np.clip(ref[1], 0, p.v0_mps), atol=1e-12)


def test_modified_model_matches_reference_transcription_with_lc():
    rng = np.random.default_rng(1)
    rho = rng.uniform(0.01, 0.08, (2, 10))
    v = rng.uniform(2.0, 15.0, (2, 10))
    rho_lc = np.zeros_like(rho)
    rho_lc[0, 4], rho_lc[1, 4] = -1 / 15, 1 / 15
    v_lc = np.full_like(rho, 7.0)
    p = CellModelParams(flux_limiter=False)
    mine = cm.step(rho, v, 0.5, p, rho_lc=rho_lc, v_lc=v_lc)
    ref = _reference_pw_step(rho, v, 0.5, p, rho_lc, v_lc)
    np.testing.assert_allclose(mine[0], np.clip(ref[0], 0, p.rho_jam_veh_per_m), atol=1e-12)
    np.testing.assert_allclose(mine[1], np.clip(ref[1], 0, p.v0_mps), atol=1e-12)


def test_flux_limiter_inactive_away_from_jam():
    rng = np.random.default_rng(2)
    rho = rng.uniform(0.0, 0.06, (2, 30))
    v = rng.uniform(0.0, 15.0, (2, 30))
    on = cm.step(rho, v, 0.5, CellModelParams(flux_limiter=True))
    off = cm.step(rho, v, 0.5, CellModelParams(flux_limiter=False))
    assert np.array_equal(on[0], off[0]) and np.array_equal(on[1], off[1])


def test_vehicle_conservation_inflow_outflow_and_lc_flow():
    rng = np.random.default_rng(3)
    rho = rng.uniform(0.01, 0.06, (2, 25))
    v = rng.uniform(3.0, 15.0, (2, 25))
    rho_lc = np.zeros_like(rho)
    v_lc = np.zeros_like(rho)
    rho_lc[0, 10], rho_lc[1, 10], v_lc[:, 10] = -0.5 / 15, 0.5 / 15, 11.0   # 0 -> 1
    rho_lc[1, 17], v_lc[1, 17] = 1 / 15, 6.0                                 # from a lane 2 off-grid
    dt = 0.5
    assert cm.substeps_for(dt, P) == 1
    inflow, outflow = cm.boundary_flows_veh(rho, v, dt, P, inflow_rho=0.03, inflow_v=14.0)
    r1, _ = cm.step(rho, v, dt, P, rho_lc=rho_lc, v_lc=v_lc, inflow_rho=0.03, inflow_v=14.0)
    lc_flow = dt * (rho_lc * v_lc).sum(axis=1)
    change = cm.vehicle_count(r1, P) - cm.vehicle_count(rho, P)
    np.testing.assert_allclose(change, inflow - outflow + lc_flow, atol=1e-12)
    assert lc_flow[1] > 0 > lc_flow[0]        # the test really exercises the LC term


def test_closed_red_corridor_conserves_vehicles_only_with_flux_limiter():
    rho = np.full((1, 30), 0.05)
    v = np.full((1, 30), 12.0)
    red = cm.SignalTiming.always_red(29)
    n0 = cm.vehicle_count(rho, P).sum()
    for p, conserved in ((CellModelParams(), True), (CellModelParams(flux_limiter=False), False)):
        out = cm.rollout(rho, v, p, horizon_s=120.0, dt_s=1.0, signal=red, inflow_rho=0.0)
        n_end = cm.vehicle_count(out.rho[-1], p).sum()
        assert out.rho.max() <= p.rho_jam_veh_per_m + 1e-15
        if conserved:
            assert n_end == pytest.approx(n0, abs=1e-9)
            assert out.rho[-1, 0, -3:].min() > 0.12      # a queue at jam density formed
        else:
            assert n_end < n0 - 1.0                       # clipping deletes vehicles


def test_cfl_substeps_and_equivalence_with_small_steps():
    assert cm.substeps_for(0.5, P) == 1
    assert cm.substeps_for(1.0, P) == 2
    assert cm.substeps_for(3.0, P) == 6
    for dt in (0.5, 1.0, 2.7):
        h = dt / cm.substeps_for(dt, P)
        assert (P.v0_mps + P.c0_mps) * h / P.cell_length_m <= P.cfl_max + 1e-12
        assert h <= P.tau_s and h <= P.max_substep_s + 1e-12
    rng = np.random.default_rng(4)
    rho = rng.uniform(0.0, 0.12, (2, 20))
    v = rng.uniform(0.0, 15.0, (2, 20))
    big = cm.step(rho, v, 2.0, P)
    small = (rho, v)
    for _ in range(4):
        small = cm.step(*small, 0.5, P)
    assert np.array_equal(big[0], small[0]) and np.array_equal(big[1], small[1])
    # one explicit step at CFL (15+10)*2/15 = 3.3 is a different (unstable) scheme
    forced = cm.step(rho, v, 2.0, P, n_substeps=1)
    assert not np.allclose(forced[1], big[1], atol=0.5)


def test_red_light_stops_flow_and_caps_equilibrium_speed():
    cap = cm.red_speed_cap_mps(40, 33, P)
    # linear ramp v0 k / 6 over the 6 cells ending at the stop-line cell (k = 0 there)
    np.testing.assert_allclose(cap[28:34], [12.5, 10.0, 7.5, 5.0, 2.5, 0.0])
    assert cap[27] == 15.0 and cap[34] == 15.0
    assert cm.stop_line_cell_index(500.0, 0.0, 15.0) == 33
    assert cm.stop_line_cell_index(495.0, 0.0, 15.0) == 32
    sig = cm.SignalTiming(33, ((0.0, 20.0),))
    rho = np.full((2, 40), 0.03)
    v = np.full((2, 40), 15.0)
    rho[:, 34:] = 0.0
    out = cm.rollout(rho, v, P, horizon_s=20.0, dt_s=1.0, signal=sig, inflow_rho=0.03, inflow_v=15.0)
    assert np.all(out.v[:-1, :, 33] == 0.0)            # stop-line cell speed zero while red
    assert out.v[-1, 0, 33] > 0.0                      # t = 20 s is green again
    assert out.rho[:, :, 34:].max() == 0.0              # nothing crossed the stop line
    # green afterwards: the queue discharges
    after = cm.rollout(out.rho[-1], out.v[-1], P, horizon_s=10.0, dt_s=1.0, t0_s=20.0, signal=sig)
    assert after.rho[-1, :, 34:].sum() * P.cell_length_m > 2.0
    assert sig.is_red(19.9) and not sig.is_red(20.0)


def test_batch_of_states_equals_individual_steps():
    rng = np.random.default_rng(5)
    rho = rng.uniform(0.0, 0.13, (7, 2, 15))
    v = rng.uniform(0.0, 15.0, (7, 2, 15))
    sig = cm.SignalTiming.always_red(10)
    rb, vb = cm.step(rho, v, 1.0, P, signal=sig)
    for s in range(7):
        r1, v1 = cm.step(rho[s], v[s], 1.0, P, signal=sig)
        np.testing.assert_allclose(rb[s], r1, atol=1e-15)
        np.testing.assert_allclose(vb[s], v1, atol=1e-15)


def test_rollout_shapes_times_and_bounds_with_bad_input():
    rho = np.array([[np.nan, -1.0, 0.5, 0.05, 0.1]])
    v = np.array([[20.0, np.nan, -3.0, 5.0, 15.0]])
    out = cm.rollout(rho, v, P, horizon_s=10.0, dt_s=1.0)
    assert out.rho.shape == (10, 1, 5) and out.v.shape == (10, 1, 5)
    np.testing.assert_allclose(out.times_s, np.arange(1.0, 11.0))
    assert np.isfinite(out.rho).all() and np.isfinite(out.v).all()
    assert out.rho.min() >= 0 and out.rho.max() <= P.rho_jam_veh_per_m
    assert out.v.min() >= 0 and out.v.max() <= P.v0_mps


def test_signal_timing_at_stop_line_from_a_spat():
    """A SPaT's red periods (yellow counted as red) at the stop-line cell of the grid."""
    from ecolc_model.signal import GREEN, RED, YELLOW, PhaseInterval, SpatInfo

    spat = SpatInfo(500.0, (PhaseInterval(GREEN, 0.0, 10.0), PhaseInterval(YELLOW, 10.0, 13.0),
                            PhaseInterval(RED, 13.0, 40.0), PhaseInterval(GREEN, 40.0, 70.0)))
    sig = cm.SignalTiming.at_stop_line(spat.stop_line_m, spat.red_intervals(), 0.0, 15.0)
    assert sig == cm.SignalTiming(33, ((10.0, 13.0), (13.0, 40.0)))
    assert not sig.is_red(9.9) and sig.is_red(10.0) and sig.is_red(39.9) and not sig.is_red(40.0)
    # the grid's origin moves the cell: (500 - 30) / 15 = 31.3 -> the cell ending beyond it, 31
    assert cm.SignalTiming.at_stop_line(500.0, [(13.0, 40.0)], 30.0, 15.0).stop_line_cell == 31
    # a stop line on a cell boundary is the end of the cell before it
    assert cm.SignalTiming.at_stop_line(495.0, (), 0.0, 15.0) == cm.SignalTiming(32, ())


def test_substep_count_and_lane_change_terms_shared_with_the_reference():
    from ecolc_model.cell_model import lane_change_terms, substep_count

    p = CellModelParams()
    assert substep_count(0.5, p, 3) == 3 and substep_count(0.5, p) == cm.substeps_for(0.5, p)
    with pytest.raises(ValueError):
        substep_count(0.5, p, 0)
    q, v = lane_change_terms(np.array([0.0, 0.02]), [5.0, 10.0])
    assert q.tolist() == [0.0, 0.2] and v.dtype == float        # rho_LC V_LC, V_LC as floats
    assert lane_change_terms(np.zeros(2), np.ones(2))[0] is None   # no flow: the standard PW step
    assert lane_change_terms(None, None) == (None, None)
    with pytest.raises(ValueError, match="v_lc"):
        lane_change_terms(np.ones(2), None)
