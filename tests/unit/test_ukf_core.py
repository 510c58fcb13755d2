"""Unit tests of the traffic-state UKF core (ecolc_estimator.ukf_core)."""

import numpy as np
import pytest

from ecolc_estimator.ukf_core import TrafficUKF, UKFParams
from ecolc_model import cell_model as cm
from ecolc_model.grid import interp_field
from ecolc_model.params import CellModelParams
from ecolc_model.reports import VehicleReport

P = CellModelParams()
DX = P.cell_length_m
SIGNAL = cm.SignalTiming(33, tuple((20.0 + 42.0 * k, 42.0 + 42.0 * k) for k in range(5)))


def _truth(n_steps, n_lanes=2, n_cells=57, dt=0.5):
    rho = np.full((n_lanes, n_cells), 0.03)
    v = np.full((n_lanes, n_cells), 15.0)
    states = []
    for i in range(n_steps):
        rho, v = cm.step(rho, v, dt, P, signal=SIGNAL, t_s=i * dt,
                         inflow_rho=np.linspace(0.025, 0.035, n_lanes), inflow_v=15.0)
        states.append((rho, v))
    return states


def _reports(rng, rho, v, n_cv, noise_mps=0.5):
    """Virtual CVs consistent with the cell state: speed and leader spacing are the
    interpolated cell values (what eqs. eqvmeasure/eqrhomeasure predict) plus noise."""
    n_lanes, n_cells = rho.shape
    out = []
    for k in range(n_cv):
        lane = int(rng.integers(0, n_lanes))
        x = float(rng.uniform(0.0, n_cells * DX - 30.0))
        spd = max(0.0, float(interp_field(v, [lane], [x], 0.0, DX)[0]) + rng.normal(0, noise_mps))
        dens = float(interp_field(rho, [lane], [x + 6.0], 0.0, DX)[0])
        spacing = 1.0 / max(dens, 1.0 / 60.0)
        out.append(VehicleReport(f"cv{k}", lane, x, spd, True, spacing - 5.0, spd))
    return out


def _extreme_reports(rng):
    """0-11 reports on a 20-cell corridor with extreme speeds (0, 15, 40 m/s) and gaps."""
    return [VehicleReport(f"j{k}", k % 2, float(rng.uniform(0, 280)), float(rng.choice([0.0, 15.0, 40.0])),
                          True, float(rng.choice([0.0, 0.5, 55.0])), float(rng.choice([0.0, 15.0])))
            for k in range(int(rng.integers(0, 12)))]


def _assert_finite_and_in_bounds(ukf):
    for arr in (ukf.rho, ukf.v, ukf.rho_var, ukf.v_var, ukf.P):
        assert np.isfinite(arr).all()
    assert ukf.rho.min() >= 0.0 and ukf.rho.max() <= P.rho_jam_veh_per_m
    assert ukf.v.min() >= 0.0 and ukf.v.max() <= P.v0_mps


def _rmse(a, b):
    return float(np.sqrt(np.mean((a - b) ** 2)))


def test_converges_on_synthetic_data_from_the_model():
    rng = np.random.default_rng(7)
    truth = _truth(120)
    # a macroscopic truth (reports consistent with smooth cell states): the paper's
    # measurement equations; the SUMO-calibrated defaults read reports microscopically
    ukf = TrafficUKF(2, 57, P, UKFParams.paper())    # prior: 0.02 veh/m at 15 m/s
    ol_rho, ol_v = np.full((2, 57), 0.02), np.full((2, 57), 15.0)
    err = []
    for i, (tr, tv) in enumerate(truth):
        ukf.predict(0.5, signal=SIGNAL, t_s=i * 0.5)
        ukf.update(_reports(rng, tr, tv, int(rng.integers(4, 16))))
        ol_rho, ol_v = cm.step(ol_rho, ol_v, 0.5, P, signal=SIGNAL, t_s=i * 0.5)
        err.append((_rmse(ukf.rho, tr), _rmse(ukf.v, tv), _rmse(ol_rho, tr), _rmse(ol_v, tv)))
    err = np.array(err)
    late = err[-40:].mean(axis=0)          # the last 20 s cover a red phase and its queue
    assert late[0] < 0.4 * late[2], late   # density RMSE well below the open-loop prior
    assert late[1] < 0.4 * late[3], late   # speed RMSE likewise
    assert late[0] * DX < 0.15             # veh/cell
    assert err[-40:, 0].mean() < err[:5, 0].mean()   # and it got better over time


def test_bounds_kept_and_outputs_nan_free_under_extreme_measurements():
    rng = np.random.default_rng(3)
    ukf = TrafficUKF(2, 20, P)
    for i in range(60):
        ukf.predict(0.5, signal=cm.SignalTiming.always_red(15), t_s=i * 0.5)
        ukf.update(_extreme_reports(rng))
        _assert_finite_and_in_bounds(ukf)
        for f in ukf.filters:
            np.testing.assert_array_equal(f.P, f.P.T)
    for f in ukf.filters:
        np.linalg.cholesky(f.P)                      # positive definite
    assert ukf.rho_var.min() > 0.0 and ukf.v_var.min() > 0.0


@pytest.mark.parametrize("lane_blocks", [True, False])
def test_vectorised_matches_filterpy_reference_loops(lane_blocks):
    rng = np.random.default_rng(11)
    truth = _truth(30, n_lanes=2, n_cells=12)
    sig = cm.SignalTiming(8, ((0.0, 100.0),))
    fast = TrafficUKF(2, 12, P, lane_blocks=lane_blocks)
    ref = TrafficUKF(2, 12, P, lane_blocks=lane_blocks, vectorised=False)
    for i in range(20, 26):
        reps = _reports(rng, *truth[i], n_cv=5)
        for u in (fast, ref):
            u.predict(0.5, signal=sig, t_s=i * 0.5)
            u.update(reps)
        np.testing.assert_allclose(fast.x, ref.x, atol=1e-10)
        np.testing.assert_allclose(fast.P, ref.P, atol=1e-10)


@pytest.mark.parametrize("params", [UKFParams(), UKFParams.paper(), UKFParams(alpha=0.5)],
                         ids=["linear_H", "nonlinear_spacing", "negative_centre_weight"])
def test_deferred_sigma_redraw_is_bit_identical_to_redrawing_at_predict(params, monkeypatch):
    """filterpy redraws the sigma points from the prior at the end of predict; the
    vectorised filter defers that to a nonlinear update when the prior is positive
    definite by construction (every Wc >= 0, Q diagonal > 0). The posterior must be
    the same to the bit whichever measurement model runs, and with a negative centre
    weight (alpha < 1) the redraw must still happen at predict."""
    rng = np.random.default_rng(4)
    truth = _truth(30, n_lanes=2, n_cells=12)
    sig = cm.SignalTiming(8, ((0.0, 100.0),))
    deferred = TrafficUKF(2, 12, P, params)
    eager = TrafficUKF(2, 12, P, params)
    for f in eager.filters:
        monkeypatch.setattr(f, "_prior_is_positive_definite", lambda: False)
    assert all(f._wc_non_negative for f in deferred.filters) == (params.alpha >= 1.0)
    for i in range(20, 28):
        reps = _reports(rng, *truth[i], n_cv=5)
        for u in (deferred, eager):
            u.predict(0.5, signal=sig, t_s=i * 0.5)
        if params.alpha >= 1.0:
            assert all(f._sigmas_stale for f in deferred.filters)
        else:
            assert not any(f._sigmas_stale for f in deferred.filters)
        for u in (deferred, eager):
            u.update(reps if i % 3 else [])          # some cycles without reports
        assert np.array_equal(deferred.x, eager.x)
        assert np.array_equal(deferred.P, eager.P)


def test_lane_blocks_and_joint_filter_agree_closely():
    rng = np.random.default_rng(5)
    truth = _truth(40, n_lanes=2, n_cells=12)
    a = TrafficUKF(2, 12, P, lane_blocks=True)
    b = TrafficUKF(2, 12, P, lane_blocks=False)
    for i, (tr, tv) in enumerate(truth):
        reps = _reports(rng, tr, tv, n_cv=4)
        for u in (a, b):
            u.predict(0.5, t_s=i * 0.5)
            u.update(reps)
    # different sigma-point scaling (n = 48 vs 24 per filter), same model: close estimates
    assert _rmse(a.rho, b.rho) < 0.005 and _rmse(a.v, b.v) < 0.5
    n = 12
    assert np.abs(b.P[:n, n:2 * n]).max() < 1e-3       # joint filter: tiny spurious cross-lane terms
    assert np.all(a.P[:n, n:2 * n] == 0.0)             # per lane: exactly zero


def test_without_reports_it_keeps_predicting_and_uncertainty_grows():
    ukf = TrafficUKF(2, 57, P)
    ukf.predict(0.5)
    ukf.update([VehicleReport("a", 0, 100.0, 14.0, True, 15.0, 14.0)])
    var0 = ukf.v_var.copy()
    for _ in range(4):
        ukf.predict(0.5)
        assert ukf.update([]) == 0
    assert ukf.v_var[0, 6] > var0[0, 6]
    assert np.isfinite(ukf.x).all()


def test_process_noise_and_params_are_tunable():
    ukf = TrafficUKF(1, 5, P, UKFParams.paper(q_density_per_s=1e-4, q_speed_per_s=2.0))
    q = np.diag(ukf.process_noise(0.5))
    np.testing.assert_allclose(q, [5e-5] * 5 + [1.0] * 5)
    r = ukf.build_measurements([VehicleReport("a", 0, 20.0, 5.0, True, 15.0, 5.0)]).r_var
    np.testing.assert_allclose(sorted(r), sorted([1.0, 1.0, 5.0 ** 2]))   # 0.25 * 20 m spacing


# ---------------------------------------------------------------- SUMO-calibrated defaults


def test_unclipped_sigma_points_do_not_create_vehicles_on_an_empty_road():
    # E[max(rho, 0)] > 0: clipping the sigma points fills an empty, unobserved road
    totals = {}
    for clip in (False, True):
        ukf = TrafficUKF(1, 20, P, UKFParams(clip_sigma_points=clip))
        for _ in range(20):
            ukf.predict(0.5)
            assert ukf.update([]) == 0
        totals[clip] = ukf.rho.sum() * DX
        assert ukf.rho.min() >= 0.0
    assert totals[False] < 0.2 and totals[True] > 1.0, totals


