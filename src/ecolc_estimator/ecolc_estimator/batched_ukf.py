"""A batched unscented Kalman filter (no ROS): filterpy's ``UnscentedKalmanFilter`` with its
per-sigma-point Python loops replaced by batched numpy, for any process and measurement
model. The traffic filter (:mod:`ecolc_estimator.ukf_core`) is built on it.

filterpy is used as is for the UKF algebra (``MerweScaledSigmaPoints`` weights,
``unscented_transform`` maths, the predict/update equations). The vectorised mode
(default) only replaces filterpy's loops: the process model runs once on all sigma
points (``fx_batch``), the measurement function likewise, the cross covariance is one
matrix product, the sigma points are filled in two calls (:class:`StackedSigmaPoints`),
the covariance sum is one weighted product instead of filterpy's dense ``diag(Wc)``
product (:func:`fast_unscented_transform`), the Cholesky goes to LAPACK potrf directly
(:class:`RobustSqrt`), and filterpy's redraw of the sigma points at the end of predict is
deferred to a nonlinear update (the linear update does not use them; with non-negative
weights and a positive diagonal Q the prior is positive definite by construction, so the
redraw could not repair it either: bit-identical posteriors). A linear measurement
(``update(..., H=H)``) is updated in closed form, which is exact for the unscented
transform of a linear function. ``vectorised=False`` is filterpy's stock code and loops;
the two agree to rounding (``tests/unit/test_batched_ukf.py`` checks both against
filterpy's own filter on a small nonlinear problem).

Should a Cholesky factorisation fail (rounding, or a user-chosen alpha < 1),
:class:`RobustSqrt` repairs the matrix - first with a 1e-9 relative diagonal jitter,
else by clipping its eigenvalues (:func:`repair_covariance`) - and the filter keeps the
repaired covariance.
"""

from __future__ import annotations

from typing import Optional

import numpy as np
import scipy.linalg
from scipy.linalg import lapack as _lapack
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter, unscented_transform

_potrf = _lapack.dpotrf

__all__ = ("RobustSqrt", "repair_covariance", "StackedSigmaPoints", "fast_unscented_transform", "BatchedUKF")

class RobustSqrt:
    """Upper Cholesky factor for filterpy's sigma points, repairing non-PD input."""

    def __init__(self, min_eigenvalue: float) -> None:
        self.min_eigenvalue = min_eigenvalue
        self.repaired: Optional[np.ndarray] = None   # last repaired matrix, if any
        self.n_repairs = 0

    def __call__(self, a: np.ndarray) -> np.ndarray:
        self.repaired = None
        u = _cholesky_upper(a)
        if u is not None:
            return u
        self.n_repairs += 1
        scale = max(1e-300, float(np.max(np.abs(np.diag(a)))))
        # cheap first: rounding-level indefiniteness goes away with a tiny jitter
        jittered = 0.5 * (a + a.T) + np.eye(a.shape[0]) * (1e-9 * scale)
        u = _cholesky_upper(jittered)
        if u is not None:
            self.repaired = jittered
            return u
        fixed = repair_covariance(a, self.min_eigenvalue * scale)
        self.repaired = fixed
        return scipy.linalg.cholesky(fixed, lower=False, check_finite=False)


def _cholesky_upper(a: np.ndarray) -> Optional[np.ndarray]:
    """Upper Cholesky factor U (U^T U = a), as scipy.linalg.cholesky(lower=False)
    returns it to filterpy, via LAPACK potrf directly (less overhead); None if
    ``a`` is not positive definite or not finite."""
    if not np.isfinite(a).all():
        return None
    c, info = _potrf(a, lower=0, clean=1, overwrite_a=0)
    return c if info == 0 else None


def repair_covariance(p: np.ndarray, min_eigenvalue: float) -> np.ndarray:
    """Nearest symmetric matrix with eigenvalues >= min_eigenvalue (NaN -> 0)."""
    p = np.nan_to_num(0.5 * (p + p.T))
    w, vecs = np.linalg.eigh(p)
    w = np.maximum(w, min_eigenvalue)
    out = (vecs * w) @ vecs.T
    return 0.5 * (out + out.T)


class StackedSigmaPoints(MerweScaledSigmaPoints):
    """filterpy's Merwe scaled sigma points, filled in two numpy calls (same values:
    row 0 = x, rows 1..n = x + U[k], rows n+1..2n = x - U[k])."""

    def sigma_points(self, x, P):
        x = np.asarray(x, dtype=float)
        n = self.n
        lambda_ = self.alpha ** 2 * (n + self.kappa) - n
        U = self.sqrt((lambda_ + n) * P)
        out = np.empty((2 * n + 1, n))
        out[0] = x
        np.add(x, U, out=out[1:n + 1])
        np.subtract(x, U, out=out[n + 1:])
        return out


def fast_unscented_transform(sigmas, Wm, Wc, noise_cov=None, mean_fn=None, residual_fn=None):
    """filterpy's unscented_transform (default mean/residual) without its dense
    ``diag(Wc)`` product (a 457 x 457 matrix for the joint filter):
    ``x = Wm sigmas``, ``P = sum_k Wc_k y_k y_k^T + noise`` as one weighted product."""
    x = Wm @ sigmas
    y = sigmas - x[None, :]
    P = (y.T * Wc) @ y
    if noise_cov is not None:
        P += noise_cov
    return x, P


class BatchedUKF(UnscentedKalmanFilter):
    """filterpy's UnscentedKalmanFilter with batched sigma-point propagation and a bound hook.

    ``fx_batch(sigmas, dt, **fx_args)`` propagates all sigma points at once (rows);
    ``bound(filter)`` is called after every predict and update to clip ``x`` and
    symmetrise ``P`` (or to do nothing); ``sqrt_fn`` is the :class:`RobustSqrt` that
    the sigma points (``points``, a :class:`StackedSigmaPoints` in vectorised mode) use,
    so that a repaired covariance is written back. ``vectorised=False`` runs filterpy's
    own loops (``fx`` per sigma point). The other keywords are filterpy's.
    """

    def __init__(self, *, fx_batch, vectorised: bool, bound, sqrt_fn: RobustSqrt, **kw):
        super().__init__(**kw)
        self._wc_non_negative = bool(np.all(self.Wc >= 0.0))
        self._sigmas_stale = False
        self._q_checked, self._q_diagonal_positive = None, False
        self._fx_batch = fx_batch
        self._vectorised = vectorised
        self._bound = bound
        self._sqrt_fn = sqrt_fn

    # --- sigma points, with write-back of a repaired covariance
    def _sigma_points(self, x, P):
        sig = self.points_fn.sigma_points(x, P)
        if self._sqrt_fn.repaired is not None:
            scale = self.points_fn.alpha ** 2 * (self._dim_x + self.points_fn.kappa)
            self.P = self._sqrt_fn.repaired / scale
            self._sqrt_fn.repaired = None
        return sig

    def compute_process_sigmas(self, dt, fx=None, **fx_args):
        sigmas = self._sigma_points(self.x, self.P)
        if self._vectorised:
            self.sigmas_f = self._fx_batch(sigmas, dt, **fx_args)
        else:
            fx = self.fx if fx is None else fx
            for i, s in enumerate(sigmas):          # filterpy's reference loop
                self.sigmas_f[i] = fx(s, dt, **fx_args)

    def cross_variance(self, x, z, sigmas_f, sigmas_h):
        if not self._vectorised:
            return super().cross_variance(x, z, sigmas_f, sigmas_h)
        return (sigmas_f - x[None, :]).T @ ((sigmas_h - z[None, :]) * self.Wc[:, None])

    def predict(self, dt=None, UT=None, fx=None, **fx_args):
        """filterpy's predict, with the prior clipped to bounds before the sigma
        points are redrawn from it."""
        dt = self._dt if dt is None else dt
        self.compute_process_sigmas(dt, fx, **fx_args)
        self.finish_predict(UT)

    def finish_predict(self, UT=None):
        """Second half of predict once ``sigmas_f`` holds the propagated sigma points
        (lets a caller propagate several filters' points in one call, as
        :class:`~ecolc_estimator.ukf_core.TrafficUKF` does for its lane blocks)."""
        UT = (fast_unscented_transform if self._vectorised else unscented_transform) if UT is None else UT
        self.x, self.P = UT(self.sigmas_f, self.Wm, self.Wc, self.Q, self.x_mean, self.residual_x)
        self._bound(self)
        if self._vectorised and self._prior_is_positive_definite():
            # filterpy redraws the sigma points from the prior here for the update's
            # unscented transform; the linear update (``H``) does not use them, and the
            # redraw can change nothing else, so it is deferred to a nonlinear update
            self._sigmas_stale = True
        else:
            self.sigmas_f = self._sigma_points(self.x, self.P)
            self._sigmas_stale = False
        self.x_prior = np.copy(self.x)
        self.P_prior = np.copy(self.P)

    def _prior_is_positive_definite(self) -> bool:
        """True when the prior ``P = sum_k Wc_k y_k y_k^T + Q`` is positive definite by
        construction: every Wc_k >= 0 and Q diagonal with a positive diagonal. Then the
        redraw's Cholesky cannot fail, so it cannot repair (change) P either."""
        Q = self.Q
        if Q is not self._q_checked:     # the same Q object every step of the same dt
            self._q_checked = Q
            self._q_diagonal_positive = bool(np.ndim(Q) == 2 and np.all(np.diag(Q) > 0.0)
                                             and np.count_nonzero(Q) == Q.shape[0])
        return self._wc_non_negative and self._q_diagonal_positive

    def update(self, z, R=None, UT=None, hx=None, H=None, **hx_args):
        """filterpy's update; in vectorised mode ``hx`` is applied to all sigma points
        at once. Posterior clipped to bounds.

        ``H`` (vectorised mode): the measurement function is linear, ``h(x) = H x``.
        The unscented transform of a linear function is exact - its mean is ``H x``,
        its covariance ``H P H^T`` and the cross covariance ``P H^T`` (the sigma
        points are symmetric about x and reproduce P) - so these are computed
        directly instead of from the 2n+1 points; the gain and the update are
        filterpy's equations unchanged."""
        if z is not None and self._vectorised and H is not None:
            R = self.R if R is None else R
            PHt = self.P @ H.T
            zp = H @ self.x
            self.S = H @ PHt + R
            self.SI = self.inv(self.S)
            self.K = PHt @ self.SI
            self.y = self.residual_z(z, zp)
            self.x = self.state_add(self.x, self.K @ self.y)
            self.P = self.P - self.K @ self.S @ self.K.T
            self.z = np.array(z, copy=True)
            self._log_likelihood = self._likelihood = self._mahalanobis = None
        elif z is None or not self._vectorised:
            super().update(z, R=R, UT=UT, hx=hx, **hx_args)
        else:
            if self._sigmas_stale:      # deferred at predict (finish_predict)
                self.sigmas_f = self._sigma_points(self.x, self.P)
                self._sigmas_stale = False
            hx = self.hx if hx is None else hx
            R = self.R if R is None else R
            self.sigmas_h = np.atleast_2d(hx(self.sigmas_f, **hx_args))
            zp, self.S = fast_unscented_transform(self.sigmas_h, self.Wm, self.Wc, R)
            self.SI = self.inv(self.S)
            Pxz = self.cross_variance(self.x, zp, self.sigmas_f, self.sigmas_h)
            self.K = Pxz @ self.SI
            self.y = self.residual_z(z, zp)
            self.x = self.state_add(self.x, self.K @ self.y)
            self.P = self.P - self.K @ self.S @ self.K.T
            self.z = np.array(z, copy=True)
            self._log_likelihood = None
            self._likelihood = None
            self._mahalanobis = None
        self._bound(self)
        self.x_post = self.x.copy()
        self.P_post = self.P.copy()
