"""Unit tests of the localized (banded) traffic UKF (ecolc_estimator.banded_ukf), against
the dense filter (ecolc_estimator.ukf_core) and hand-computed values."""

import math

import numpy as np
import pytest

from ecolc_estimator.banded_ukf import BandedTrafficUKF
from ecolc_estimator.estimator_core import EstimatorCore
from ecolc_model.grid import CellGrid
from ecolc_estimator.ukf_core import TrafficUKF, UKFParams
from ecolc_model import cell_model as cm
from ecolc_model.params import CellModelParams
from ecolc_model.reports import V2VReport, VehicleReport
from test_ukf_core import _assert_finite_and_in_bounds, _extreme_reports, _reports, _rmse, _truth

P = CellModelParams()
DX = P.cell_length_m
SIGNAL = cm.SignalTiming(8, tuple((5.0 + 20.0 * k, 15.0 + 20.0 * k) for k in range(10)))


def _interleaved_sqrt(a):
    """A valid square root for filterpy (rows U with U^T U = a): the lower Cholesky factor
    of ``a`` in cell-interleaved order (rho_0, v_0, rho_1, ...), as the banded filter
    takes it. The dense filter's own root (Cholesky in the order rho..., v...) is another
    valid root, which gives another estimate (the points sit at sqrt(n) sigma, where
    the cell model's clamps act)."""
    c = a.shape[0] // 2
    perm = np.stack((np.arange(c), np.arange(c) + c), axis=1).ravel()
    low = np.linalg.cholesky(a[np.ix_(perm, perm)])
    u = np.zeros_like(a)
    u[:, perm] = low.T
    return u


def _run_pair(params, n_cells=12, steps=40, seed=1):
    rng = np.random.default_rng(seed)
    rho, v = np.full((2, n_cells), 0.03), np.full((2, n_cells), 12.0)
    dense, banded = TrafficUKF(2, n_cells, P, params), BandedTrafficUKF(2, n_cells, P, params)
    for f in dense.filters:
        f.points_fn.sqrt = _interleaved_sqrt
    worst = 0.0
    for i in range(steps):
        rho, v = cm.step(rho, v, 0.5, P, signal=SIGNAL, t_s=i * 0.5, inflow_rho=0.03, inflow_v=12.0)
        reps = [r for r in _reports(rng, rho, v, 5) if r.position_m < n_cells * DX - 1.0]
        for u in (dense, banded):
            u.step(0.5, reps, signal=SIGNAL, t_s=i * 0.5)
        worst = max(worst, np.abs(dense.x - banded.x).max(), np.abs(dense.P - banded.P).max())
    return dense, banded, worst


@pytest.mark.parametrize("group", [1, 5, 12])
def test_equals_the_dense_filter_when_band_and_halo_cover_the_grid(group):
    params = UKFParams(filter_form="banded", band_cells=11, analysis_halo_cells=11, analysis_cells=group)
    dense, banded, worst = _run_pair(params)
    assert banded.local_dimension(0.5) == 24            # = n: the dense filter's scaling
    assert worst < 1e-10, worst
    assert banded.covariance_repairs == 0
    assert np.abs(dense.P).max() > 1.0                  # a non-trivial covariance was compared


def test_superposed_points_equal_points_propagated_one_by_one():
    """Propagating sigma points together where their reach does not overlap is exact:
    the reference propagates every point of the banded factor alone over the whole grid
    (2 n + 1 cell-model states) and forms the unscented mean and covariance."""
    n_cells, params = 30, UKFParams(filter_form="banded")
    rng = np.random.default_rng(2)
    f = BandedTrafficUKF(2, n_cells, P, params)
    truth = _truth(30, n_lanes=2, n_cells=n_cells)
    for i in range(10):       # a state with correlations and a queue
        f.step(0.5, _reports(rng, *truth[i], n_cv=8), signal=SIGNAL, t_s=i * 0.5)
    for dt in (0.5, 2.0):     # reach 1 and 4 cells
        x0, B0 = f._x.copy(), f._B.copy()
        low = f._cholesky_columns()
        n_loc = f.local_dimension(dt)
        spread, wm = math.sqrt(n_loc), 0.5 / n_loc
        cols = []                                  # every column (lane, c, t) as a full-grid offset
        for lane in range(2):
            for c in range(n_cells):
                for t in range(2):
                    off = np.zeros((2, n_cells, 2))
                    top = min(n_cells, c + f.band + 1)
                    off[lane, c:top] = low[lane, c, :top - c, :, t]
                    cols.append(off)
        cols = np.array(cols) * spread
        pts = np.concatenate((x0[None], x0[None] + cols, x0[None] - cols))
        r_, v_ = cm.step(pts[..., 0], pts[..., 1], dt, P, clip=False, signal=SIGNAL, t_s=5.0, inflow_rho=0.0)
        F = np.stack((r_, v_), axis=-1).reshape(pts.shape[0], -1)
        mean = wm * F[1:].sum(axis=0) + (1.0 - wm * (F.shape[0] - 1)) * F[0]
        dev = F - mean
        wc = np.full(F.shape[0], wm)
        wc[0] = 1.0 - wm * (F.shape[0] - 1) + 2.0      # Merwe: Wc0 = Wm0 + 1 - alpha^2 + beta
        cov = (dev.T * wc) @ dev
        f.predict(dt, signal=SIGNAL, t_s=5.0)
        np.testing.assert_allclose(f._x.reshape(-1), np.clip(mean, 0, None).clip(
            max=np.tile([P.rho_jam_veh_per_m, P.v0_mps], 2 * n_cells)), atol=1e-12)
        cov = cov.reshape(2, n_cells, 2, 2, n_cells, 2)
        q = np.array([params.q_density_per_s, params.q_speed_per_s]) * dt
        for lane in range(2):
            for c in range(n_cells):
                for d in range(min(f.band + 1, n_cells - c)):
                    want = cov[lane, c + d, :, lane, c, :] + (np.diag(q) if d == 0 else 0.0)
                    np.testing.assert_allclose(f._B[lane, c, d], want, atol=1e-12)
        f._x, f._B = x0, B0


def test_local_analysis_with_a_covering_halo_is_the_global_update_of_the_banded_prior():
    n_cells = 20
    params = UKFParams(filter_form="banded", band_cells=3, analysis_halo_cells=19, analysis_cells=4)
    rng = np.random.default_rng(8)
    f = BandedTrafficUKF(2, n_cells, P, params)
    truth = _truth(20, n_lanes=2, n_cells=n_cells)
    for i in range(6):
        f.step(0.5, _reports(rng, *truth[i], n_cv=6), signal=SIGNAL, t_s=i * 0.5)
    f.predict(0.5, signal=SIGNAL, t_s=3.0)
    x, Pm = f.x, f.P
    reps = _reports(rng, *truth[7], n_cv=6)
    meas = f.build_measurements(reps)
    H = meas.linear_H(f.n_state)
    S = H @ Pm @ H.T + np.diag(meas.r_var)
    K = Pm @ H.T @ np.linalg.inv(S)
    hi = np.repeat([P.rho_jam_veh_per_m, P.v0_mps], 2 * n_cells)       # layout [rho..., v...]
    x_post = np.clip(x + K @ (meas.z - H @ x), 0.0, hi)
    P_post = Pm - K @ S @ K.T
    f.update(reps)
    np.testing.assert_allclose(f.x, x_post, atol=1e-10)
    dist = np.abs(np.subtract.outer(np.tile(np.arange(n_cells), 4), np.tile(np.arange(n_cells), 4)))
    lane = np.repeat(np.tile(np.arange(2), 2), n_cells)
    keep = (dist <= 3) & (lane[:, None] == lane[None, :])
    np.testing.assert_allclose(f.P[keep], P_post[keep], atol=1e-10)
    assert np.all(f.P[~keep] == 0.0)


def test_one_speed_measurement_hand_computed_and_local():
    """Diagonal prior, one CV at a cell centre: v_j' = v_j + s2 / (s2 + r) (z - v_j) and
    variance s2 r / (s2 + r) in that cell; cells beyond the halo are not touched."""
    params = UKFParams(filter_form="banded", coverage_std_veh=0.0, uncovered_std_veh=0.0)
    f = BandedTrafficUKF(1, 40, P, params, v_init=10.0)
    rep = VehicleReport("a", 0, 20 * DX + 7.5, 14.0, False, 0.0, 0.0)     # centre of cell 20, no leader
    assert f.update([rep]) == 1
    s2, r = params.p0_speed_std ** 2, params.sigma_speed_mps ** 2
    assert f.v[0, 20] == pytest.approx(10.0 + s2 / (s2 + r) * 4.0)
    assert f.v_var[0, 20] == pytest.approx(s2 * r / (s2 + r))
    others = np.delete(np.arange(40), 20)
    assert np.all(f.v[0, others] == 10.0) and np.all(f.v_var[0, others] == s2)


def test_spread_is_set_by_the_local_dimension():
    f = BandedTrafficUKF(2, 57, P, UKFParams(filter_form="banded"))
    assert f.reach_cells(0.5) == 1 and f.local_dimension(0.5) == 2 * (4 + 2 + 1)
    assert f.local_dimension(30.0) == 114                 # a long gap: capped at n (dense scaling)
    spread, wm = f._weights(f.local_dimension(0.5))
    assert spread == pytest.approx(math.sqrt(14.0)) and wm == pytest.approx(1.0 / 28.0)


def test_tracks_synthetic_truth_like_the_dense_filter_and_keeps_bounds():
    rng = np.random.default_rng(7)
    truth = _truth(120)
    sig = cm.SignalTiming(33, tuple((20.0 + 42.0 * k, 42.0 + 42.0 * k) for k in range(5)))
    dense, banded = TrafficUKF(2, 57, P), BandedTrafficUKF(2, 57, P, UKFParams(filter_form="banded"))
    err = []
    for i, (tr, tv) in enumerate(truth):
        reps = _reports(rng, tr, tv, int(rng.integers(10, 30)))
        for u in (dense, banded):
            u.step(0.5, reps, signal=sig, t_s=i * 0.5)
        err.append((_rmse(dense.rho, tr), _rmse(banded.rho, tr), _rmse(dense.v, tv), _rmse(banded.v, tv)))
        assert np.isfinite(banded.P).all()
        assert banded.rho.min() >= 0.0 and banded.v.max() <= P.v0_mps
        assert banded.rho_var.min() > 0.0 and banded.v_var.min() > 0.0
    late = np.array(err[-40:]).mean(axis=0)
    assert late[1] < 1.1 * late[0] and late[3] < 1.1 * late[2], late


def test_extreme_measurements_keep_it_finite_and_bounded():
    rng = np.random.default_rng(3)
    f = BandedTrafficUKF(2, 20, P, UKFParams(filter_form="banded"))
    for i in range(60):
        f.predict(0.5, signal=cm.SignalTiming.always_red(15), t_s=i * 0.5)
        f.update(_extreme_reports(rng))
        _assert_finite_and_in_bounds(f)
        for d in range(1, f.band + 1):       # no covariance with cells beyond a lane's end
            assert np.all(f._B[:, 20 - d:, d] == 0.0)
    assert f.rho_var.min() > 0.0 and f.v_var.min() > 0.0


def test_settings_are_validated_and_the_core_selects_the_filter():
    with pytest.raises(ValueError, match="analysis_halo_cells"):
        UKFParams(band_cells=4, analysis_halo_cells=3)
    with pytest.raises(ValueError, match="filter_form"):
        UKFParams(filter_form="sparse")
    with pytest.raises(ValueError, match="density"):
        BandedTrafficUKF(2, 20, P, UKFParams.paper(filter_form="banded"))
    core = EstimatorCore(CellGrid.covering(2, 850.0, P.cell_length_m), P, UKFParams(filter_form="banded"))
    assert isinstance(core.ukf, BandedTrafficUKF)
    assert isinstance(EstimatorCore(CellGrid.covering(2, 850.0, P.cell_length_m), P, UKFParams(filter_form="dense")).ukf, TrafficUKF)
    est = core.cycle(0.5, [V2VReport("a", 0, 100.0, 12.0, 0.0, 0.5, True, 20.0, 11.0)])
    assert est.rho_veh_per_m.shape == (2, 57) and est.n_measurements > 0
    assert np.isfinite(est.v_var).all()
