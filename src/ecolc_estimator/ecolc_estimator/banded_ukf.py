"""Localized traffic UKF (core, no ROS): banded covariance, cost linear in cells.

The same filter as :class:`ecolc_estimator.ukf_core.TrafficUKF` - one block per lane,
the modified PW cell model as process model (``ecolc_model.cell_model.step``, eqs.
eqmodifyrho/eqmodifyv), the measurement rows of :mod:`ecolc_estimator.measurements`
(eqs. eqvmeasure, eqrhomeasure in the linear "density" form) - with three
localizations that make one update cost O(cells) instead of O(cells^3):

* **Banded covariance.** Per lane the state is stored cell-interleaved, ``z = (rho_0,
  v_0, rho_1, v_1, ...)``, and P keeps only the entries of cells at most
  ``band_cells`` apart (as 2 x 2 blocks ``B[lane, c, d] = Cov(z_{c+d}, z_c)``). The
  correlations of the dense filter's P decay with cell distance (median largest
  |corr| 0.6 at 1 cell, 0.11 at 3, 0.035 at 5), so the dropped entries are small.
* **Sigma points from the banded Cholesky factor, propagated over the cells they
  reach.** The lower factor L of a banded P has the same band (LAPACK ``dpbtrf``), so
  the sigma point of column (c, component) differs from the mean only in the cells
  c .. c + band. One cell-model sub-step reads the neighbours j - 1 and j + 1 only,
  so after a step of ``r = substeps_for(dt)`` sub-steps the point still equals the
  propagated mean outside c - r .. c + band + r (bit for bit: the same inputs go
  through the same operations). Points whose reach does not overlap - cells
  ``p = band + 2 r + 1`` apart - are therefore superposed in one state and
  propagated together; ``4 p + 1`` cell-model states per step (29 at the default
  band 4, r = 1) replace the dense filter's ``4 C + 1`` (229 at 57 cells), and
  each point's deviation is read back from its own window. The mean and the
  covariance follow from the deviations ``d_k = f(sigma_k) - f(x)`` exactly as the
  unscented transform defines them: ``mean = f(x) + Wm sum_k d_k`` and
  ``P = Wm sum_k d_k d_k^T + (beta - alpha^2) e e^T + Q`` with ``e = f(x) - mean``,
  then truncated to the band.
* **Local analysis.** The cells are split into groups of ``analysis_cells``; each
  group is updated with the measurement rows that lie within ``analysis_halo_cells``
  of it, on the prior of its window (the group and the halo; entries farther apart
  than the band are zero), and keeps the posterior mean of its own cells and the
  posterior covariance of its cells with the ``band_cells`` cells downstream of each
  (hence ``analysis_halo_cells >= band_cells``). The Kalman equations per window are
  the dense filter's linear update (the unscented transform of a linear measurement
  function is exact). All windows of all lanes are solved as one batch.

When band and halo cover the grid (``band_cells``, ``analysis_halo_cells`` >=
``n_cells - 1``) no entry is dropped, every window holds every cell and every
measurement, the superposed states hold one point each, and the filter is the dense
one up to round-off (tests/unit/test_banded_ukf.py).

Sigma-point spread. The scaled transform puts the points at ``+-sqrt(n + lambda)``
standard deviations, ``n + lambda = alpha^2 (n + kappa)``; it is the number of
dimensions the points have to share that fixes it (non-negative weights need
``n + lambda >= n``). Here one cell's propagated value depends only on the points
whose columns reach its input cells, ``n_loc = 2 p`` of them (14 at the defaults:
two components of band + 2 r + 1 cells); the other points sit at the mean for that
cell. So the localized filter scales by ``n_loc`` instead of the lane's ``n = 2 C``:
the default alpha = 1, kappa = 0, beta = 2 keep the same principle as the dense filter
(non-negative weights in every cell's own transform, ``Wm0 = 0`` there, beta = 2 for a
Gaussian prior) while the points sit at ``sqrt(14) = 3.7`` instead of ``sqrt(114) =
10.7`` standard deviations, where the cell model's clamps (speed in [0, v0], the
receiving limit, V_e's branches) act far less often. docs/method.md has the
measured effect. ``n_loc`` is capped at ``n`` (then the filter equals the dense one).

Bounds as in the dense filter: the mean is clipped to [0, rho_jam] x [0, v0] after
predict and update, and the diagonal blocks of P are symmetrised. Truncating a
covariance to a band can leave it indefinite; a factorisation that fails is repaired
by a diagonal load growing from 1e-9 of the largest variance (``covariance_repairs``
counts it).
"""
from __future__ import annotations

import math
from typing import Optional, Sequence, Tuple

import numpy as np
from scipy.linalg import lapack as _lapack

from ecolc_model import cell_model as cm
from ecolc_model.params import CellModelParams
from ecolc_model.reports import VehicleReport
from ecolc_estimator.measurements import MeasurementSet, build_measurements
from ecolc_model.grid import CellGrid
from ecolc_estimator.ukf_core import UKFParams, scaled_beta

_pbtrf = _lapack.dpbtrf


class _BandIndex:
    """Index maps between the block band ``B[c, d, s, t]`` (row cell c + d, component s;
    column cell c, component t) and LAPACK's lower band storage ``ab[i - j, j]`` of
    the cell-interleaved matrix (``i = 2 (c + d) + s``, ``j = 2 c + t``)."""

    def __init__(self, n_cells: int, band: int) -> None:
        c, d, s, t = np.meshgrid(np.arange(n_cells), np.arange(band + 1), np.arange(2), np.arange(2),
                                 indexing="ij")
        i, j = 2 * (c + d) + s, 2 * c + t
        keep = ((c + d) < n_cells) & (i >= j)
        self.n = 2 * n_cells
        self.kd = 2 * band + 1
        self.block = np.ravel_multi_index((c[keep], d[keep], s[keep], t[keep]), c.shape)
        self.ab = (i[keep] - j[keep]) * self.n + j[keep]
        #: entries of B whose row cell lies beyond the grid (kept zero)
        self.outside = (c + d) >= n_cells

    def to_lapack(self, blocks: np.ndarray) -> np.ndarray:
        """(C, band+1, 2, 2) -> LAPACK lower band storage (kd + 1, 2 C)."""
        ab = np.zeros((self.kd + 1) * self.n)
        ab[self.ab] = blocks.reshape(-1)[self.block]
        return ab.reshape(self.kd + 1, self.n)

    def from_lapack(self, ab: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`to_lapack` (entries above the diagonal block are zero)."""
        out = np.zeros(self.outside.shape)
        out.reshape(-1)[self.block] = ab.reshape(-1)[self.ab]
        return out


class _PredictMaps:
    """Gather indices of one predict with reach ``r`` (cells per step), superposition
    period ``p = band + 2 r + 1``:

    * ``y_dst``/``y_src``: Cholesky column (c, t) into superposed offset state
      ``(t, c mod p)`` at cells c .. c + band (``Y[t, m, lane, cell, s]``);
    * ``pair``: for the covariance of cells (c + d, c), the deviation of state k at
      cell c + d if c and c + d lie in the window of the same point of state k, else
      the zero slot; ``(L, C, band + 1, 2, 4 n_res)``;
    * ``e_shift``: cell c + d of an (L, C, 2) array, or the zero slot beyond the lane.
    """

    def __init__(self, n_lanes: int, n_cells: int, band: int, r: int) -> None:
        L, C, b = n_lanes, n_cells, band
        period = b + 2 * r + 1
        self.n_res = n_res = min(period, C)
        lane, c, d, s, t = np.meshgrid(np.arange(L), np.arange(C), np.arange(b + 1), np.arange(2),
                                       np.arange(2), indexing="ij")
        ok = (c + d) < C
        self.y_size = 2 * n_res * L * C * 2
        self.y_dst = np.ravel_multi_index((t[ok], c[ok] % period, lane[ok], (c + d)[ok], s[ok]),
                                          (2, n_res, L, C, 2))
        self.y_src = np.ravel_multi_index((lane[ok], c[ok], d[ok], s[ok], t[ok]), (L, C, b + 1, 2, 2))
        n_k = 4 * n_res
        lane, c, d, s, k = np.meshgrid(np.arange(L), np.arange(C), np.arange(b + 1), np.arange(2),
                                       np.arange(n_k), indexing="ij")
        m = k % n_res
        same = ((c - m + r) // period) == ((c + d - m + r) // period)
        ok = same & ((c + d) < C)
        zero = n_k * L * C * 2
        flat = np.ravel_multi_index((k, lane, np.minimum(c + d, C - 1), s), (n_k, L, C, 2))
        self.pair = np.where(ok, flat, zero).reshape(L, C, 2 * (b + 1), n_k)
        lane, c, d, s = np.meshgrid(np.arange(L), np.arange(C), np.arange(b + 1), np.arange(2), indexing="ij")
        flat = np.ravel_multi_index((lane, np.minimum(c + d, C - 1), s), (L, C, 2))
        self.e_shift = np.where((c + d) < C, flat, L * C * 2)


class BandedTrafficUKF:
    """Localized UKF over all lanes and cells (see the module docstring).

    Same interface as :class:`~ecolc_estimator.ukf_core.TrafficUKF` (``predict``,
    ``update``, ``step``, ``reset``, ``x``, ``P``, ``rho``, ``v``, ``fields``, ...);
    ``P`` is returned dense (zero beyond the band and between lanes) for inspection.
    Needs the linear measurement forms (``spacing_form="density"``).
    """

    def __init__(self, n_lanes: int, n_cells: int, cell_params: CellModelParams = CellModelParams(),
                 ukf_params: Optional[UKFParams] = None, *, origin_m: float = 0.0, rho_init=None, v_init=None) -> None:
        p = UKFParams() if ukf_params is None else ukf_params
        if n_lanes < 1 or n_cells < 2:
            raise ValueError("need at least one lane and two cells")
        if p.spacing_form != "density":
            raise ValueError("the banded filter needs linear measurement rows (spacing_form='density');"
                             " use filter_form='dense' for the paper's 1/rho form")
        self.n_lanes, self.n_cells = int(n_lanes), int(n_cells)
        self.cell_params, self.params = cell_params, p
        self.origin_m = float(origin_m)
        self.n_state = 2 * self.n_lanes * self.n_cells
        C = self.n_cells
        self.band = min(int(p.band_cells), C - 1)
        self.halo = min(max(int(p.analysis_halo_cells), self.band), C - 1)
        self.group = max(1, min(int(p.analysis_cells), C))
        self._bidx = _BandIndex(self.n_lanes * C, self.band)
        self._maps: dict = {}
        self._analysis_maps()
        self.grid = CellGrid(self.n_lanes, C, cell_params.cell_length_m, self.origin_m)
        self.last_measurements: Optional[MeasurementSet] = None
        self.n_repairs = 0
        self._x = np.zeros((self.n_lanes, C, 2))
        self._B = np.zeros((self.n_lanes, C, self.band + 1, 2, 2))
        self._lo = np.array([0.0, 0.0])
        self._hi = np.array([cell_params.rho_jam_veh_per_m, cell_params.v0_mps])
        self.reset(rho_init, v_init)

    # ------------------------------------------------------------------ layout
    def _dense_index(self) -> np.ndarray:
        """(L, C, 2) -> index into the dense layout [rho (lanes x cells), v (lanes x cells)]."""
        L, C = self.n_lanes, self.n_cells
        cells = np.arange(L)[:, None] * C + np.arange(C)[None, :]
        return np.stack((cells, cells + L * C), axis=-1)

    @property
    def x(self) -> np.ndarray:
        out = np.empty(self.n_state)
        out[self._dense_index()] = self._x
        return out

    @property
    def P(self) -> np.ndarray:
        """Covariance in the dense layout (zero beyond the band and between lanes)."""
        out = np.zeros((self.n_state, self.n_state))
        idx = self._dense_index()
        C = self.n_cells
        for d in range(self.band + 1):
            r, c = idx[:, d:, :, None], idx[:, :C - d, None, :]       # row cell c+d, column cell c
            out[r, c] = self._B[:, :C - d, d]
            out[c, r] = self._B[:, :C - d, d]
        return out

    @property
    def rho(self) -> np.ndarray:
        return self._x[..., 0].copy()

    @property
    def v(self) -> np.ndarray:
        return self._x[..., 1].copy()

    @property
    def rho_var(self) -> np.ndarray:
        return self._B[:, :, 0, 0, 0].copy()

    @property
    def v_var(self) -> np.ndarray:
        return self._B[:, :, 0, 1, 1].copy()

    def fields(self) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(rho, v, rho_var, v_var), each (n_lanes, n_cells), new arrays."""
        return self.rho, self.v, self.rho_var, self.v_var

    @property
    def covariance_repairs(self) -> int:
        """How many times a banded P had to be loaded to factorise."""
        return self.n_repairs

    def reset(self, rho_init=None, v_init=None, P=None) -> None:
        """Mean (arrays (n_lanes, n_cells) or scalars) and covariance (full matrix in the
        layout of :attr:`x`; only its band is kept)."""
        L, C = self.n_lanes, self.n_cells
        p = self.params
        shape = (L, C)
        rho0 = np.broadcast_to(np.asarray(p.rho_prior_veh_per_m if rho_init is None else rho_init, float), shape)
        v0 = np.broadcast_to(np.asarray(self.cell_params.v0_mps if v_init is None else v_init, float), shape)
        self._x = np.stack((rho0, v0), axis=-1).astype(float)
        self._B = np.zeros((L, C, self.band + 1, 2, 2))     # entries beyond the lane's end stay 0
        if P is None:
            self._B[:, :, 0, 0, 0] = p.p0_density_std ** 2
            self._B[:, :, 0, 1, 1] = p.p0_speed_std ** 2
        else:
            P = np.asarray(P, float)
            idx = self._dense_index()
            for d in range(self.band + 1):
                r, c = idx[:, d:], idx[:, :C - d]
                self._B[:, :C - d, d] = P[r[..., :, None], c[..., None, :]]
        self._bound()

    def _bound(self) -> None:
        """Mean into [0, rho_jam] x [0, v0] (NaN -> 0), diagonal blocks of P symmetric.
        (Entries of cells beyond a lane's end are zero by construction: predict and
        update never write them.)"""
        x = np.minimum(np.maximum(self._x, self._lo), self._hi)
        if not np.isfinite(x.sum()):
            x = np.clip(np.nan_to_num(x, nan=0.0), self._lo, self._hi)
        self._x = x
        diag = self._B[:, :, 0]
        off = 0.5 * (diag[..., 0, 1] + diag[..., 1, 0])
        diag[..., 0, 1] = off
        diag[..., 1, 0] = off

    # ------------------------------------------------------------------ predict
    def _cholesky_columns(self) -> np.ndarray:
        """Columns of the lower banded Cholesky factor of P as blocks
        ``Lb[lane, c, d, s, t] = L[(c+d, s), (c, t)]``; P repaired if needed. The lanes
        are factorised as one chain of cells: nothing couples them (the entries of a
        lane's last cells with the next lane's first are zero), so each lane's factor
        is its own."""
        ab = self._bidx.to_lapack(self._B)
        cb, info = _pbtrf(ab, lower=1, overwrite_ab=0)
        if info != 0 or not np.all(np.isfinite(cb)):
            cb = self._repair(ab)
        return self._bidx.from_lapack(cb).reshape(self._B.shape)

    def _repair(self, ab: np.ndarray) -> np.ndarray:
        """Diagonal load 1e-9, 1e-7, ... of the largest variance until P factorises;
        the loaded P is kept."""
        self.n_repairs += 1
        ab = np.nan_to_num(ab)
        scale = max(1e-300, float(np.max(np.abs(ab[0]))))
        for rel in (1e-9, 1e-7, 1e-5, 1e-3, 1e-1, 1.0):
            loaded = ab.copy()
            loaded[0] += rel * scale
            cb, info = _pbtrf(loaded, lower=1, overwrite_ab=0)
            if info == 0:
                break
        else:   # not even a load of the largest variance helps: keep the variances only
            loaded = np.zeros_like(ab)
            loaded[0] = np.maximum(np.abs(ab[0]), self.params.min_eigenvalue * scale)
            cb = _pbtrf(loaded, lower=1)[0]
        self._B = self._bidx.from_lapack(loaded).reshape(self._B.shape)
        return cb

    def reach_cells(self, dt_s: float) -> int:
        """Cells a step of ``dt_s`` carries information: one per cell-model sub-step."""
        return cm.substeps_for(dt_s, self.cell_params)

    def local_dimension(self, dt_s: float) -> int:
        """Sigma-point columns that reach one cell's inputs in a step of ``dt_s``
        (the ``n`` of the scaled transform here; capped at the lane's state size)."""
        return min(2 * (self.band + 2 * self.reach_cells(dt_s) + 1), 2 * self.n_cells)

    def _weights(self, n_loc: int) -> Tuple[float, float]:
        """(spread s = sqrt(n + lambda), Wm of every non-centre point) for ``n = n_loc``."""
        p = self.params
        spread_sq = p.alpha ** 2 * (n_loc + p.kappa)
        return math.sqrt(spread_sq), 0.5 / spread_sq

    def _predict_maps(self, r: int) -> "_PredictMaps":
        mp = self._maps.get(r)
        if mp is None:
            if len(self._maps) > 8:          # irregular periods: do not grow without bound
                self._maps.clear()
            mp = self._maps[r] = _PredictMaps(self.n_lanes, self.n_cells, self.band, r)
        return mp

    def predict(self, dt_s: float, *, signal: Optional[cm.SignalTiming] = None, t_s: float = 0.0,
                rho_lc=None, v_lc=None, inflow_rho=None, inflow_v=None, outflow_rho=None) -> None:
        """Propagate mean and banded covariance by dt_s (arguments as
        :meth:`TrafficUKF.predict <ecolc_estimator.ukf_core.TrafficUKF.predict>`)."""
        if inflow_rho is None and self.params.inflow_rho_veh_per_m is not None:
            inflow_rho = self.params.inflow_rho_veh_per_m
        L, C, b = self.n_lanes, self.n_cells, self.band
        r = self.reach_cells(dt_s)
        period = b + 2 * r + 1            # cells between points propagated together
        n_res = min(period, C)
        n_loc = self.local_dimension(dt_s)
        spread, wm = self._weights(n_loc)
        mp = self._predict_maps(r)
        Lb = self._cholesky_columns()                       # (L, C, b+1, 2, 2)
        Y = np.zeros(mp.y_size)                             # (2 t, n_res, L, C, 2 s)
        Y[mp.y_dst] = Lb.reshape(-1)[mp.y_src]
        Y *= spread
        Y = Y.reshape(2 * n_res, L, C, 2)
        x = self._x
        states = np.concatenate((x[None], x[None] + Y, x[None] - Y))  # (1 + 4 n_res, L, C, 2)
        rho_f, v_f = cm.step(states[..., 0], states[..., 1], dt_s, self.cell_params,
                             clip=self.params.clip_sigma_points, signal=signal, t_s=t_s, rho_lc=rho_lc,
                             v_lc=v_lc, inflow_rho=inflow_rho, inflow_v=inflow_v, outflow_rho=outflow_rho)
        F = np.stack((rho_f, v_f), axis=-1)
        f0 = F[0]
        dF = F[1:] - f0[None]                                        # (4 n_res, L, C, 2)
        mean = f0 + wm * dF.sum(axis=0)
        # P: within one superposed state the points' windows (cells c - r .. c + b + r)
        # tile the grid, so the pair (c + d, c) belongs to one point's deviation iff
        # both cells lie in the same window of that state (mp.pair: the deviation at
        # c + d where they do, else zero)
        pair = np.append(dF.reshape(-1), 0.0)[mp.pair]               # (L, C, (b+1) 2, 4 n_res)
        B = np.matmul(pair, dF.transpose(1, 2, 0, 3)).reshape(L, C, b + 1, 2, 2)
        B *= wm
        coef = scaled_beta(self.params, n_loc) - self.params.alpha ** 2
        if coef != 0.0:
            e = f0 - mean
            e_sh = np.append(e.reshape(-1), 0.0)[mp.e_shift]         # (L, C, b+1, 2): e at cell c + d
            B += coef * e_sh[..., None] * e[:, :, None, None, :]
        B[:, :, 0, 0, 0] += self.params.q_density_per_s * dt_s
        B[:, :, 0, 1, 1] += self.params.q_speed_per_s * dt_s
        self._x, self._B = mean, np.ascontiguousarray(B)
        self._bound()

    # ------------------------------------------------------------------ update
    def _analysis_maps(self) -> None:
        """Gather / scatter indices of the local analysis windows (all lanes, all groups)."""
        L, C, b, h, g = self.n_lanes, self.n_cells, self.band, self.halo, self.group
        K = -(-C // g)
        w = g + 2 * h                                   # window cells
        c_pad = K * g + 2 * h                           # padded cells (grid cell c -> c + h)
        self._K, self._w, self._c_pad = K, w, c_pad
        # prior P of window (lane, k): entries (a, s), (a', t) of padded cells k g + a
        lane = np.arange(L)[:, None, None, None, None, None]
        k = np.arange(K)[None, :, None, None, None, None]
        a = np.arange(w)[None, None, :, None, None, None]
        s = np.arange(2)[None, None, None, :, None, None]
        a2 = np.arange(w)[None, None, None, None, :, None]
        t = np.arange(2)[None, None, None, None, None, :]
        lower = a >= a2
        col = k * g + np.where(lower, a2, a)
        d = np.abs(a - a2)
        ss, tt = np.where(lower, s, t), np.where(lower, t, s)
        full = (L, c_pad, b + 1, 2, 2)
        dd = np.minimum(d, b)
        flat = np.ravel_multi_index(np.broadcast_arrays(lane, col, dd, ss, tt), full)
        zero_slot = int(np.prod(full))
        self._p_gather = np.where(np.broadcast_to(d <= b, flat.shape), flat, zero_slot).reshape(L * K, 2 * w, 2 * w)
        # posterior written back from the rows (cells h .. h+g+b-1) x columns (cells
        # h .. h+g-1) of each window: B[cell, d] of the group's cells, d = 0..b
        lane = np.arange(L)[:, None, None, None, None, None]
        k = np.arange(K)[None, :, None, None, None, None]
        ag = np.arange(g)[None, None, :, None, None, None]
        dv = np.arange(b + 1)[None, None, None, :, None, None]
        s = np.arange(2)[None, None, None, None, :, None]
        t = np.arange(2)[None, None, None, None, None, :]
        win = lane * K + k
        src = (win * 2 * (g + b) + 2 * (ag + dv) + s) * 2 * g + 2 * ag + t
        cell = k * g + ag
        dst = np.ravel_multi_index(np.broadcast_arrays(lane, np.minimum(cell, C - 1), dv, s, t),
                                   (L, C, b + 1, 2, 2))
        ok = np.broadcast_to(cell < C, src.shape)
        self._p_src, self._p_dst = src[ok], dst[ok]
        # mean: the group's own cells
        win2 = (np.arange(L)[:, None] * K + np.arange(C)[None, :] // g)
        a_loc = np.arange(C)[None, :] % g
        self._x_src = np.stack((2 * a_loc, 2 * a_loc + 1), axis=-1) + (win2 * 2 * g)[..., None]
        # window means: padded cells k g .. k g + w - 1 of each lane
        cells = np.arange(K)[:, None] * g + np.arange(w)[None, :]
        self._x_gather = ((np.arange(L)[:, None, None, None] * c_pad + cells[None, :, :, None]) * 2
                          + np.arange(2)[None, None, None, :]).reshape(L * K, 2 * w)
        self._cols = slice(2 * h, 2 * (h + g))            # the group's entries in a window
        self._rows = slice(2 * h, 2 * (h + g + b))        # ... and the band below them

    def build_measurements(self, reports: Sequence[VehicleReport]) -> MeasurementSet:
        """Measurement rows of this step's reports (:mod:`ecolc_estimator.measurements`)."""
        return build_measurements(reports, self.params, self.grid, self.cell_params.v0_mps)

    def update(self, reports: Sequence[VehicleReport]) -> int:
        """Local analyses with this step's V2V reports; returns the number of scalar
        measurements (0: nothing to correct, the prior is kept)."""
        meas = self.build_measurements(reports)
        self.last_measurements = meas
        m = len(meas)
        if m == 0:
            return 0
        L, C, b, h, g = self.n_lanes, self.n_cells, self.band, self.halo, self.group
        K, w, c_pad = self._K, self._w, self._c_pad
        lam = meas.lam
        lo = np.where(lam < 1.0, meas.cell, meas.cell + 1)
        hi = np.where(lam > 0.0, meas.cell + 1, meas.cell)
        k_min = np.maximum(0, -((-(hi - h - g + 1)) // g))
        k_max = np.minimum(K - 1, (lo + h) // g)
        n_per = np.maximum(k_max - k_min + 1, 0)
        row = np.repeat(np.arange(m), n_per)
        first = np.cumsum(n_per) - n_per
        grp = k_min[row] + (np.arange(row.size) - first[row])
        win = meas.lane[row] * K + grp
        order = np.argsort(win, kind="stable")
        row, grp, win = row[order], grp[order], win[order]
        counts = np.bincount(win, minlength=L * K)
        pos = np.arange(row.size) - (np.cumsum(counts) - counts)[win]
        n_win, m_max = L * K, max(1, int(counts.max()))
        comp = np.where(meas.is_density[row], 0, 1)
        a = meas.cell[row] + h - grp * g
        H = np.zeros((n_win, m_max, 2 * w))
        H[win, pos, 2 * a + comp] = (1.0 - lam[row]) * meas.scale[row]
        second = lam[row] > 0.0
        H[win[second], pos[second], 2 * (a[second] + 1) + comp[second]] = (lam[row] * meas.scale[row])[second]
        z = np.zeros((n_win, m_max))
        z[win, pos] = meas.z[row]
        r_var = np.ones((n_win, m_max))
        r_var[win, pos] = meas.r_var[row]
        # window priors
        x_pad = np.zeros((L, c_pad, 2))
        x_pad[:, h:h + C] = self._x
        xw = x_pad.reshape(-1)[self._x_gather]                          # (n_win, 2w)
        B_pad = np.zeros((L, c_pad, b + 1, 2, 2))
        B_pad[:, h:h + C] = self._B
        Pw = np.append(B_pad.reshape(-1), 0.0)[self._p_gather]          # (n_win, 2w, 2w)
        PHt = Pw @ np.swapaxes(H, 1, 2)                                  # (n_win, 2w, m)
        S = H @ PHt
        S.reshape(n_win, -1)[:, ::m_max + 1] += r_var
        cols, rows = self._cols, self._rows
        # gain of the group's entries only: K_G^T = S^-1 (P H^T)_G^T
        Kg = np.linalg.solve(S, np.swapaxes(PHt[:, cols], 1, 2))         # (n_win, m, 2g)
        innov = z - np.matmul(H, xw[..., None])[..., 0]
        x_post = xw[:, cols] + np.matmul(innov[:, None, :], Kg)[:, 0]
        P_post = Pw[:, rows, cols] - PHt[:, rows] @ Kg                    # (n_win, 2(g+b), 2g)
        self._x = x_post.reshape(-1)[self._x_src]
        B = np.zeros(self._B.size)
        B[self._p_dst] = P_post.reshape(-1)[self._p_src]
        self._B = B.reshape(self._B.shape)
        self._bound()
        return m

    def step(self, dt_s: float, reports: Sequence[VehicleReport], **predict_kw) -> int:
        """predict(dt_s, **predict_kw) followed by update(reports)."""
        self.predict(dt_s, **predict_kw)
        return self.update(reports)


__all__ = ("BandedTrafficUKF",)
