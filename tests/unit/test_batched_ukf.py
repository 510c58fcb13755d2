"""The generic batched UKF (ecolc_estimator.batched_ukf) against filterpy's own
UnscentedKalmanFilter on a small nonlinear problem: a pendulum (angle, rate) observed
through the sine of its angle and the product angle x rate."""
import numpy as np
import pytest
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter

from ecolc_estimator.batched_ukf import (BatchedUKF, RobustSqrt, StackedSigmaPoints, fast_unscented_transform,
                                         repair_covariance)

G_OVER_L = 9.81
DT = 0.1


def fx(x, dt):
    a, r = x
    return np.array([a + r * dt, r - G_OVER_L * np.sin(a) * dt])


def fx_batch(sigmas, dt):
    a, r = sigmas[:, 0], sigmas[:, 1]
    return np.stack((a + r * dt, r - G_OVER_L * np.sin(a) * dt), axis=1)


def hx(x):
    x = np.atleast_2d(x)
    out = np.stack((np.sin(x[:, 0]), x[:, 0] * x[:, 1]), axis=1)
    return out[0] if out.shape[0] == 1 else out


def simulate(n=25, seed=3):
    """(true states, noisy measurements) of a pendulum let go at 0.6 rad."""
    rng = np.random.default_rng(seed)
    x, xs, zs = np.array([0.6, 0.0]), [], []
    for _ in range(n):
        x = fx(x, DT)
        xs.append(x)
        zs.append(hx(x) + rng.normal(0.0, [0.05, 0.1]))
    return xs, zs


def measurements(n=25):
    return simulate(n)[1]


def setup(f, Q):
    f.x = np.array([0.4, 0.2])
    f.P = np.diag([0.3, 0.5])
    f.Q = Q
    f.R = np.diag([0.05 ** 2, 0.1 ** 2])
    return f


def reference(alpha, beta, kappa, Q):
    pts = MerweScaledSigmaPoints(2, alpha=alpha, beta=beta, kappa=kappa)
    return setup(UnscentedKalmanFilter(dim_x=2, dim_z=2, dt=DT, fx=fx, hx=hx, points=pts), Q)


def batched(alpha, beta, kappa, Q, vectorised=True):
    sqrt = RobustSqrt(1e-12)
    cls = StackedSigmaPoints if vectorised else MerweScaledSigmaPoints
    pts = cls(2, alpha=alpha, beta=beta, kappa=kappa, sqrt_method=sqrt)
    f = BatchedUKF(fx_batch=fx_batch, vectorised=vectorised, bound=lambda f: None, sqrt_fn=sqrt,
                   dim_x=2, dim_z=2, dt=DT, fx=fx, hx=hx, points=pts)
    return setup(f, Q)


#: (alpha, beta, kappa, Q): a negative centre weight Wc0 (the redraw after predict at once)
#: and non-negative weights with a diagonal Q (the redraw deferred to the update)
CASES = [(0.5, 2.0, 1.0, np.diag([1e-4, 1e-3])),
         (1.0, 0.0, 1.0, np.diag([1e-4, 1e-3])),
         (1.0, 0.0, 1.0, np.array([[1e-4, 2e-5], [2e-5, 1e-3]]))]


@pytest.mark.parametrize("alpha, beta, kappa, Q", CASES)
@pytest.mark.parametrize("vectorised", [True, False])
def test_batched_filter_follows_filterpys_filter(alpha, beta, kappa, Q, vectorised):
    ref, ours = reference(alpha, beta, kappa, Q), batched(alpha, beta, kappa, Q, vectorised)
    for z in measurements():
        ref.predict()
        ours.predict()
        np.testing.assert_allclose(ours.x_prior, ref.x_prior, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(ours.P_prior, ref.P_prior, rtol=1e-12, atol=1e-14)
        ref.update(z)
        ours.update(z)
        np.testing.assert_allclose(ours.x, ref.x, rtol=1e-11, atol=1e-13)
        np.testing.assert_allclose(ours.P, ref.P, rtol=1e-11, atol=1e-14)
    truth = simulate()[0][-1]
    assert abs(ours.x[0] - truth[0]) < 0.1          # it tracks the swinging pendulum


def test_a_linear_measurement_is_updated_in_closed_form_as_the_unscented_transform_would():
    H = np.array([[1.0, 0.0], [0.5, -0.3]])
    ref, ours = reference(1.0, 0.0, 1.0, CASES[1][3]), batched(1.0, 0.0, 1.0, CASES[1][3])
    for z in measurements(10):
        ref.predict()
        ours.predict()
        ref.update(z, hx=lambda x: H @ x)
        ours.update(z, H=H)
        np.testing.assert_allclose(ours.x, ref.x, rtol=1e-11, atol=1e-13)
        np.testing.assert_allclose(ours.P, ref.P, rtol=1e-11, atol=1e-14)


def test_the_weighted_transform_is_filterpys_unscented_transform():
    from filterpy.kalman import unscented_transform

    pts = MerweScaledSigmaPoints(3, alpha=0.7, beta=2.0, kappa=0.0)
    sig = pts.sigma_points(np.array([1.0, -2.0, 0.5]), np.array([[2.0, 0.3, 0.0], [0.3, 1.0, 0.2], [0.0, 0.2, 0.5]]))
    sig = np.sin(sig) + sig ** 2                   # through a nonlinear function
    noise = np.eye(3) * 0.01
    for got, want in zip(fast_unscented_transform(sig, pts.Wm, pts.Wc, noise),
                         unscented_transform(sig, pts.Wm, pts.Wc, noise)):
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-14)


def test_an_indefinite_covariance_is_repaired_and_written_back():
    sqrt = RobustSqrt(1e-6)
    bad = np.array([[1.0, 2.0], [2.0, 1.0]])        # eigenvalues 3 and -1
    u = sqrt(bad)
    assert sqrt.n_repairs == 1 and sqrt.repaired is not None
    np.testing.assert_allclose(u.T @ u, sqrt.repaired, atol=1e-12)
    w = np.linalg.eigvalsh(sqrt.repaired)
    assert w.min() == pytest.approx(1e-6 * 1.0) and w.max() == pytest.approx(3.0)
    np.testing.assert_allclose(repair_covariance(bad, 0.5), [[1.75, 1.25], [1.25, 1.75]], atol=1e-12)
    assert sqrt(np.eye(2)).tolist() == [[1.0, 0.0], [0.0, 1.0]] and sqrt.repaired is None
