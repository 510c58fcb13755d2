"""Traffic-state UKF (core, no ROS): the batched UKF (:mod:`ecolc_estimator.batched_ukf`,
filterpy's UnscentedKalmanFilter with batched numpy) over all cells.

State ``x = [rho (lanes x cells, row-major), v (lanes x cells, row-major)]``
(``n = 2 L C``; 228 for the default 2 x 57 corridor). Process model: the modified
PW cell model (``ecolc_model.cell_model.step``, eqs. eqmodifyrho/eqmodifyv) with
its red-light treatment; rho_LC defaults to zero in estimation (lane changes that
already happened show up in the measurements). Measurement model
(:mod:`ecolc_estimator.measurements`), built anew for every update from the V2V
reports, so its length changes every step: speeds, eq. (eqvmeasure); spacings,
eq. (eqrhomeasure); and, by default, the vehicle counts of the cells the reports
cover, with a weak pull of uncovered cells to the empty-road prior.

Bounds in the process model: sigma points go through the cell model unclipped
(``clip_sigma_points=False``; clipped points bias the mean, see
:class:`UKFParams`); the mean is clipped below.

The vectorised mode (default) is :class:`~ecolc_estimator.batched_ukf.BatchedUKF`'s: the
process model runs once on all sigma points of all lane blocks together, the measurement
function likewise, and the sigma-point redraw after predict is deferred (bit-identical
posteriors, 30 % less estimator CPU on a default run). ``vectorised=False`` is filterpy's
stock code and loops (the reference the benchmark compares against); the two agree to
~1e-13.

Lane blocks (default): one filterpy filter per lane; exact for this model (see
:class:`TrafficUKF`), 4x cheaper than one filter over 228 states.

Bounds: after predict and after update, densities are clipped to [0, rho_jam] and
speeds to [0, v0] and P is symmetrised. With the default non-negative weights P
stays PSD by construction; should a Cholesky factorisation still fail (rounding,
or user-chosen alpha < 1), P is repaired - first with a 1e-9 relative diagonal
jitter, else by clipping its eigenvalues to ``min_eigenvalue`` - and the repaired
P is kept (``covariance_repairs`` counts this).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence, Tuple

import numpy as np
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter

from ecolc_model import cell_model as cm
from ecolc_model.params import CellModelParams
from ecolc_model.reports import VehicleReport
from ecolc_estimator.measurements import MeasurementSet, build_measurements
from ecolc_estimator.batched_ukf import BatchedUKF, RobustSqrt, StackedSigmaPoints
from ecolc_model.grid import CellGrid


@dataclass(frozen=True)
class UKFParams:
    """Noise, measurement and sigma-point settings of :class:`TrafficUKF` (tunable from YAML).

    Defaults calibrated against SUMO (default scenario, Krauss drivers, 70 % MPR;
    ``python -m ecolc_eval.studies.accuracy`` and docs/method.md, "Unscented Kalman filter", give the numbers);
    :meth:`paper` gives the paper's measurement equations verbatim.

    Process noise Q (diagonal, per second of prediction, scaled by dt):
      q_density_per_s: variance rate of each cell density [(veh/m)^2/s]; 0.01^2
        (0.15 veh per cell per sqrt(s): the cell model moves a vehicle's density
        smoothly, SUMO moves the vehicle from one cell to the next within a step).
        Against SUMO (3 seeds x 200 s, accuracy runs): 4e-5 lets the estimate lag
        the counts (0.286 vs 0.261 veh/cell), 2e-4 follows them a little closer
        (0.247) but costs speed accuracy (1.51 vs 1.20 m/s).
      q_speed_per_s: variance rate of each cell speed [(m/s)^2/s]; 0.8^2.
    Measurement noise R (diagonal; how far one report is from the cell value it is
    compared with, not the sensor, which is far more accurate):
      sigma_speed_mps: one vehicle's speed vs the interpolated cell speed; 0.5 m/s
        (cells of 15 m hold 0-2 vehicles; 1.0 gave 1.77 m/s estimate RMSE, 0.5: 1.20).
      sigma_spacing_rel, sigma_spacing_min_m: spacing std = max(min, rel * y)
        (a single spacing vs the cell's mean spacing 1/rho); 0.25 and 1.5 m.
      max_spacing_m: longer spacings are clipped to it [m]; 60 m.
      long_spacing: "clip" (default) or "drop" (the former: unused beyond max).
      spacing_form: "density" (default, linear: y = 1/s) or "spacing" (the paper's
        y = s against 1/rho; biased high in the UKF, see ``measurements``).
      coverage_std_veh: std of a covered cell's vehicle count [veh]; 0.1 (0 = no
        coverage rows). coverage_mode: "count" (default) or "smooth".
      uncovered_std_veh: std of the pull of uncovered cells to the prior [veh]; 0.5
        (0 = none; with sigma_speed 1: 0.3 and 1.0 gave 0.271 / 0.289 vs 0.257
        veh/cell, and prediction RMSE 0.425 / 0.430 vs 0.417).
      uncovered_target: "prior" (default: the empty-road prior) or "share": the
        vehicles the reports imply but do not place (CV share among the sensed
        leaders as MPR estimate), spread over the uncovered cells. 3 seeds x 200 s
        at 1300 veh/h/lane, estimate RMSE prior / share [veh/cell]: MPR 10 % 0.624 /
        0.530 (constant 0.02 veh/m: 0.608), 40 % 0.395 / 0.435, 70 % 0.271 / 0.304.
      sensing_range_m: range of a CV's leader sensor [m] (the scenario's
        ``v2v.sensing_range_m``): "no leader" means this much free road; 150 m.
      min_spacing_m: no other front within this distance of a known front [m]
        (5 m length + 2.5 m minimum gap, with margin); 7 m.
      coverage_tol_m: a cell covered to within this length counts as covered; 0.5 m.
    Prior and boundary:
      rho_prior_veh_per_m: initial density (and the uncovered-cell target); 0: the
        estimator starts on an empty road (the prior 0.02 veh/m put 17 phantom
        vehicles per lane on the corridor that nothing measured away).
      inflow_rho_veh_per_m: density entering at the upstream boundary; 0: what
        enters is seen when a report covers it. None = zero gradient (copy of
        cell 0), which kept feeding cell 0's density in after the demand ended
        (SUMO, default scenario, 90 s, t >= 50 s, paper measurements: estimate
        RMSE 0.69 veh/cell; empty prior alone 0.69; with zero inflow 0.49).
      p0_density_std [veh/m] 0.03, p0_speed_std [m/s] 4.0: initial covariance.
    clip_sigma_points: clip sigma-point densities to [0, rho_jam] in the process
      model; False (default) extends the model linearly below zero
      (``cell_model.step(clip=False)``) and only the mean is clipped. Clipping the
      points created vehicles: E[max(rho, 0)] > 0 in every empty cell, about one
      vehicle per lane per second at the default noise (measured: +6 vehicles per
      lane in the first 10 s with no inflow at all).
    Sigma points (filterpy MerweScaledSigmaPoints): alpha, beta, kappa. Default
      alpha = 1, beta = 2, kappa = 0: all weights are non-negative (Wm0 = 0,
      Wc0 = 2), so the predicted covariance is PSD by construction and the mean
      is a convex combination of propagated points. Small alphas (the usual 1e-3
      ... 0.3) give a large negative centre weight (Wm0 = 1 - 1/alpha^2 for
      kappa = 0); with the clipped (non-smooth) cell model that extrapolates the
      mean, and with beta = 2 it made P indefinite (negative density variances)
      within a few open-loop predictions. Synthetic red-light run (model truth,
      3-20 CVs per 0.5 s, last 40 s, paper measurements): density RMSE 0.12
      veh/cell at alpha 0.3, 0.077 at 0.5, 0.065 at 1 (per-lane filters; joint
      filter at alpha 0.1: 0.13-0.17); open loop 0.44. kappa > 0 (wider points,
      positive centre weight) helped speed a little (0.61 -> 0.52 m/s at kappa =
      114). ``beta=None`` picks beta = alpha^2 - 1 - Wm0, i.e. Wc0 = 0, which keeps
      P PSD for alpha < 1 (the mean extrapolation remains).
    vehicle_length_m: turns a gap into a front-to-front spacing; 5 m.
    leader_dedupe_m: a reported leader within this distance of a reporting CV in
      the same lane is that CV, and its speed is not used twice; 3.5 m.
    min_eigenvalue: floor used when P has to be repaired.
    cell_value_offset: interpolation anchor (0.5 = cell centres, 0 = paper edges).
    Filter form (:class:`~ecolc_estimator.banded_ukf.BandedTrafficUKF`):
      filter_form: "banded" (default: the localized filter, cost linear in cells;
        needs spacing_form "density") or "dense" (the reference: this module's
        filter, a full P per lane; the paper's 1/rho spacing rows need it). alpha, beta, kappa scale the banded filter's
        points by its local dimension, see that module.
      band_cells: P keeps the covariances of cells at most this far apart; 4.
      analysis_cells: cells updated together in one local analysis; 8.
      analysis_halo_cells: a local analysis uses the measurements within this many
        cells of its group (>= band_cells); 4. band/group/halo were chosen on
        calibration seeds 301-320 (docs/method.md, "Localized (banded) filter").
    """

    q_density_per_s: float = 0.01 ** 2
    q_speed_per_s: float = 0.8 ** 2
    sigma_speed_mps: float = 0.5
    sigma_spacing_rel: float = 0.25
    sigma_spacing_min_m: float = 1.5
    max_spacing_m: float = 60.0
    long_spacing: str = "clip"
    spacing_form: str = "density"
    coverage_std_veh: float = 0.1
    coverage_mode: str = "count"
    uncovered_std_veh: float = 0.5
    uncovered_target: str = "prior"
    sensing_range_m: float = 150.0
    min_spacing_m: float = 7.0
    coverage_tol_m: float = 0.5
    rho_prior_veh_per_m: float = 0.0
    inflow_rho_veh_per_m: Optional[float] = 0.0
    p0_density_std: float = 0.03
    p0_speed_std: float = 4.0
    clip_sigma_points: bool = False
    alpha: float = 1.0
    beta: Optional[float] = 2.0
    kappa: float = 0.0
    vehicle_length_m: float = 5.0
    leader_dedupe_m: float = 3.5
    min_eigenvalue: float = 1e-10
    cell_value_offset: float = 0.5
    filter_form: str = "banded"
    band_cells: int = 4
    analysis_cells: int = 8
    analysis_halo_cells: int = 4

    def __post_init__(self) -> None:
        choices = {"long_spacing": ("clip", "drop"), "spacing_form": ("density", "spacing"),
                   "coverage_mode": ("count", "smooth"), "uncovered_target": ("prior", "share"),
                   "filter_form": ("dense", "banded")}
        for name, allowed in choices.items():
            if getattr(self, name) not in allowed:
                raise ValueError(f"UKFParams.{name} must be one of {allowed}")
        if not (self.band_cells >= 1 and self.analysis_cells >= 1
                and self.analysis_halo_cells >= self.band_cells):
            raise ValueError("UKFParams: band_cells >= 1, analysis_cells >= 1 and "
                             "analysis_halo_cells >= band_cells are required")

    @staticmethod
    def paper(**changes) -> "UKFParams":
        """The paper's measurement equations verbatim (eqs. eqvmeasure, eqrhomeasure at
        the midpoint of two fronts, spacings above max_spacing_m unused), no coverage
        rows, the 0.02 veh/m prior, zero-gradient inflow, clipped sigma points and
        the noise of the first version - for synthetic (macroscopic) truths and as
        the reference of the SUMO calibration."""
        base = dict(q_density_per_s=0.004 ** 2, sigma_speed_mps=1.0, long_spacing="drop",
                    spacing_form="spacing", coverage_std_veh=0.0, uncovered_std_veh=0.0,
                    rho_prior_veh_per_m=0.02, inflow_rho_veh_per_m=None, clip_sigma_points=True,
                    filter_form="dense")      # the 1/rho spacing rows need the dense filter
        base.update(changes)
        return UKFParams(**base)


def scaled_beta(p: "UKFParams", n: int) -> float:
    """beta of the scaled transform of dimension ``n``; ``p.beta = None`` -> the value
    giving Wc0 = 0 (``alpha^2 - 1 - lambda / (n + lambda)``)."""
    if p.beta is not None:
        return float(p.beta)
    lam = p.alpha ** 2 * (n + p.kappa) - n
    return p.alpha ** 2 - 1.0 - lam / (n + lam)

def _lane_slice(value, lanes: Sequence[int]):
    """Per-lane boundary value (scalar or (n_lanes,)) restricted to ``lanes``."""
    if value is None or np.ndim(value) == 0:
        return value
    return np.asarray(value, float)[list(lanes)]


class TrafficUKF:
    """UKF over all cells of all lanes with the modified PW model as process model.

    Parameters
    ----------
    n_lanes, n_cells: grid size (2 x 57 for the default scenario).
    cell_params: cell-model parameters (process model and bounds).
    ukf_params: noise and sigma-point settings (:class:`UKFParams`).
    origin_m: position [m] of the upstream edge of cell 0.
    vectorised: batched sigma-point propagation (default) or filterpy's loops.
    lane_blocks: one filterpy UKF per lane (default) instead of one over all
        lanes. This is exact for this model, not an approximation: the process
        model couples lanes only through rho_LC, which is a known input (not a
        state), every measurement concerns one lane, and Q, R and the initial P
        are diagonal, so the true cross-lane covariance is zero at all times. A
        joint filter keeps it zero only approximately (the nonlinear mean shift of
        one lane's sigma points leaks into spurious cross terms) and costs ~4x
        more (n = 228 states, 457 sigma points, vs 2 x (114 states, 229 sigma
        points)). ``lane_blocks=False`` is the single joint filter.
    rho_init, v_init: initial mean (default: 0.02 veh/m at v0, i.e. light free flow).
    """

    def __init__(self, n_lanes: int, n_cells: int, cell_params: CellModelParams = CellModelParams(),
                 ukf_params: UKFParams = UKFParams(), *, origin_m: float = 0.0,
                 vectorised: bool = True, lane_blocks: bool = True,
                 rho_init=None, v_init=None) -> None:
        if n_lanes < 1 or n_cells < 2:
            raise ValueError("need at least one lane and two cells")
        self.n_lanes = int(n_lanes)
        self.n_cells = int(n_cells)
        self.cell_params = cell_params
        self.params = ukf_params
        self.origin_m = float(origin_m)
        self.vectorised = bool(vectorised)
        self.lane_blocks = bool(lane_blocks)
        self.n_state = 2 * self.n_lanes * self.n_cells
        self.blocks: Tuple[Tuple[int, ...], ...] = (
            tuple((lane,) for lane in range(self.n_lanes)) if lane_blocks
            else (tuple(range(self.n_lanes)),))
        self._sqrt = RobustSqrt(ukf_params.min_eigenvalue)
        self._process_noise: dict = {}
        self._filters = [self._make_filter(lanes) for lanes in self.blocks]
        # global state index of each block entry ([rho(lanes), v(lanes)] layout)
        self._gidx = []
        n_half = self.n_lanes * self.n_cells
        cells = np.arange(self.n_cells)
        for lanes in self.blocks:
            r = np.concatenate([lane * self.n_cells + cells for lane in lanes])
            self._gidx.append(np.concatenate((r, r + n_half)))
        self.grid = CellGrid(self.n_lanes, self.n_cells, cell_params.cell_length_m, self.origin_m)
        self.last_measurements: Optional[MeasurementSet] = None
        self.reset(rho_init, v_init)

    def _make_filter(self, lanes: Tuple[int, ...]) -> "BatchedUKF":
        p = self.params
        n = 2 * len(lanes) * self.n_cells
        points_cls = StackedSigmaPoints if self.vectorised else MerweScaledSigmaPoints
        points = points_cls(n, alpha=p.alpha, beta=self._beta(n), kappa=p.kappa,
                            sqrt_method=self._sqrt)
        n_half = n // 2
        lo = np.zeros(n)
        hi = np.concatenate((np.full(n_half, self.cell_params.rho_jam_veh_per_m),
                             np.full(n_half, self.cell_params.v0_mps)))
        shape = (len(lanes), self.n_cells)
        # The closures take what they need as locals, not ``self``: a filter that refers
        # back to this object makes a reference cycle, and then a replaced filter (clock
        # restart) is only freed by a full garbage collection - measured +20 MB per
        # simulated hour of 2-minute episodes in a long-lived estimator process.
        cell_params, clip_sigma_points = self.cell_params, self.params.clip_sigma_points

        def bound(f):
            x = np.clip(f.x, lo, hi)
            if not np.isfinite(x.sum()):
                x = np.clip(np.nan_to_num(x, nan=0.0), lo, hi)
            f.x = x
            P = f.P
            f.P = 0.5 * (P + P.T)

        def fx_batch(sigmas, dt, **kw):
            s = sigmas.shape[0]
            rho = sigmas[:, :n_half].reshape((s,) + shape)
            v = sigmas[:, n_half:].reshape((s,) + shape)
            rho, v = cm.step(rho, v, dt, cell_params, clip=clip_sigma_points, **kw)
            return np.concatenate((rho.reshape(s, n_half), v.reshape(s, n_half)), axis=1)

        def fx_single(x, dt, **kw):
            return fx_batch(x[None, :], dt, **kw)[0]

        return BatchedUKF(fx_batch=fx_batch, vectorised=self.vectorised, bound=bound,
                              sqrt_fn=self._sqrt, dim_x=n, dim_z=1, dt=0.5, hx=None,
                              fx=fx_single, points=points)

    def _beta(self, n: int) -> float:
        return scaled_beta(self.params, n)

    # ------------------------------------------------------------------ state access
    @property
    def filters(self) -> Tuple[UnscentedKalmanFilter, ...]:
        """The underlying filterpy filters, one per lane block (see ``blocks``)."""
        return tuple(self._filters)

    @property
    def x(self) -> np.ndarray:
        """Mean, ``[rho (lanes x cells), v (lanes x cells)]``, length 2 L C."""
        out = np.empty(self.n_state)
        for f, g in zip(self._filters, self._gidx):
            out[g] = f.x
        return out

    @property
    def P(self) -> np.ndarray:
        """Covariance in the layout of :attr:`x` (zero between lane blocks)."""
        out = np.zeros((self.n_state, self.n_state))
        for f, g in zip(self._filters, self._gidx):
            out[np.ix_(g, g)] = f.P
        return out

    def _diag(self) -> np.ndarray:
        out = np.empty(self.n_state)
        for f, g in zip(self._filters, self._gidx):
            out[g] = np.diag(f.P)
        return out

    def _split(self, vec: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        n_half = self.n_state // 2
        shape = (self.n_lanes, self.n_cells)
        return vec[:n_half].reshape(shape), vec[n_half:].reshape(shape)

    @property
    def rho(self) -> np.ndarray:
        """Density estimate [veh/m], (n_lanes, n_cells)."""
        return self._split(self.x)[0]

    @property
    def v(self) -> np.ndarray:
        """Speed estimate [m/s], (n_lanes, n_cells)."""
        return self._split(self.x)[1]

    @property
    def rho_var(self) -> np.ndarray:
        """Density variance [(veh/m)^2], (n_lanes, n_cells)."""
        return self._split(self._diag())[0]

    @property
    def v_var(self) -> np.ndarray:
        """Speed variance [(m/s)^2], (n_lanes, n_cells)."""
        return self._split(self._diag())[1]

    def fields(self) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(rho, v, rho_var, v_var), each (n_lanes, n_cells): :attr:`rho`, :attr:`v`,
        :attr:`rho_var` and :attr:`v_var` from one gather of the blocks (new arrays)."""
        rho, v = self._split(self.x)
        rho_var, v_var = self._split(self._diag())
        return rho, v, rho_var, v_var

    @property
    def covariance_repairs(self) -> int:
        """How many times a P had to be repaired (not positive definite)."""
        return self._sqrt.n_repairs

    def reset(self, rho_init=None, v_init=None, P=None) -> None:
        """Set the mean (arrays (n_lanes, n_cells) or scalars) and the covariance
        (full matrix in the layout of :attr:`x`; blocks are taken from it)."""
        shape = (self.n_lanes, self.n_cells)
        rho0 = np.broadcast_to(np.asarray(self.params.rho_prior_veh_per_m if rho_init is None else rho_init, float), shape)
        v0 = np.broadcast_to(np.asarray(self.cell_params.v0_mps if v_init is None else v_init, float), shape)
        x = np.concatenate((rho0.ravel(), v0.ravel())).astype(float)
        n_half = self.n_state // 2
        if P is None:
            p = self.params
            P = np.diag(np.concatenate((np.full(n_half, p.p0_density_std ** 2),
                                        np.full(n_half, p.p0_speed_std ** 2))))
        P = np.asarray(P, dtype=float)
        for f, g in zip(self._filters, self._gidx):
            f.x = x[g].copy()
            f.P = P[np.ix_(g, g)].copy()
            f._bound(f)
            f.x_prior, f.P_prior = f.x.copy(), f.P.copy()
            f.x_post, f.P_post = f.x.copy(), f.P.copy()

    def process_noise(self, dt_s: float, n_lanes_block: Optional[int] = None) -> np.ndarray:
        """Q for a step of dt_s: diag(q_density, q_speed) * dt (for a block of lanes).

        Built once per (dt, block size) and shared: every cycle of the usual fixed
        period uses the same (read-only) matrix."""
        key = (float(dt_s), self.n_lanes if n_lanes_block is None else int(n_lanes_block))
        q = self._process_noise.get(key)
        if q is None:
            n_half = key[1] * self.n_cells
            p = self.params
            q = np.diag(np.concatenate((np.full(n_half, p.q_density_per_s * dt_s),
                                        np.full(n_half, p.q_speed_per_s * dt_s))))
            q.setflags(write=False)
            if len(self._process_noise) > 8:      # irregular periods: do not grow without bound
                self._process_noise.clear()
            self._process_noise[key] = q
        return q

    # ------------------------------------------------------------------ filter steps
    def predict(self, dt_s: float, *, signal: Optional[cm.SignalTiming] = None, t_s: float = 0.0,
                rho_lc=None, v_lc=None, inflow_rho=None, inflow_v=None, outflow_rho=None) -> None:
        """Propagate mean and covariance by dt_s with the modified PW model.

        ``signal``/``t_s``: red periods and the current time on the signal's clock;
        ``rho_lc``/``v_lc``: lane-change density and speed, (n_lanes, n_cells)
        (default none); boundary values (scalar or per lane) as in
        :func:`ecolc_model.cell_model.step`.
        """
        if inflow_rho is None and self.params.inflow_rho_veh_per_m is not None:
            inflow_rho = self.params.inflow_rho_veh_per_m
        kw = dict(signal=signal, t_s=t_s, rho_lc=rho_lc, v_lc=v_lc, inflow_rho=inflow_rho,
                  inflow_v=inflow_v, outflow_rho=outflow_rho)
        for f, lanes in zip(self._filters, self.blocks):
            f.Q = self.process_noise(dt_s, len(lanes))
        if self.vectorised:
            self._predict_batched(dt_s, kw)
            return
        for f, lanes in zip(self._filters, self.blocks):
            f.predict(dt=dt_s, signal=signal, t_s=t_s,
                      rho_lc=None if rho_lc is None else np.asarray(rho_lc, float)[list(lanes)],
                      v_lc=None if v_lc is None else np.asarray(v_lc, float)[list(lanes)],
                      inflow_rho=_lane_slice(inflow_rho, lanes), inflow_v=_lane_slice(inflow_v, lanes),
                      outflow_rho=_lane_slice(outflow_rho, lanes))

    def _predict_batched(self, dt_s: float, kw) -> None:
        """All blocks' sigma points through the cell model in ONE call: the blocks
        have the same size, so sigma point k of every block is packed into one
        (n_lanes, n_cells) state (block lanes side by side) - lanes do not interact
        in the process model, so this is the same as propagating them apart."""
        C = self.n_cells
        rho_parts, v_parts = [], []
        for f, lanes in zip(self._filters, self.blocks):
            sig = f._sigma_points(f.x, f.P)
            nb = len(lanes) * C
            rho_parts.append(sig[:, :nb].reshape(sig.shape[0], len(lanes), C))
            v_parts.append(sig[:, nb:].reshape(sig.shape[0], len(lanes), C))
        order = [lane for lanes in self.blocks for lane in lanes]
        rho = np.concatenate(rho_parts, axis=1) if len(rho_parts) > 1 else rho_parts[0]
        v = np.concatenate(v_parts, axis=1) if len(v_parts) > 1 else v_parts[0]
        if order != list(range(self.n_lanes)):
            raise RuntimeError("lane blocks must cover the lanes in order")
        rho, v = cm.step(rho, v, dt_s, self.cell_params, clip=self.params.clip_sigma_points, **kw)
        lane0 = 0
        for f, lanes in zip(self._filters, self.blocks):
            nl = len(lanes)
            s = rho.shape[0]
            f.sigmas_f = np.concatenate((rho[:, lane0:lane0 + nl].reshape(s, nl * C),
                                         v[:, lane0:lane0 + nl].reshape(s, nl * C)), axis=1)
            lane0 += nl
            f.finish_predict()

    def build_measurements(self, reports: Sequence[VehicleReport]) -> MeasurementSet:
        """Measurement rows of this step's reports, indexed into :attr:`x` (see
        :mod:`ecolc_estimator.measurements`)."""
        return build_measurements(reports, self.params, self.grid, self.cell_params.v0_mps)

    def update(self, reports: Sequence[VehicleReport]) -> int:
        """Correct the state with this step's V2V reports; returns the number of
        scalar measurements used (0: nothing to correct, the prior is kept)."""
        meas = self.build_measurements(reports)
        self.last_measurements = meas
        for f, lanes in zip(self._filters, self.blocks):
            mb = meas if len(self.blocks) == 1 else meas.for_lanes(lanes, self.n_cells)
            if len(mb) == 0:
                f.update(None)
                continue
            hx = mb.h if self.vectorised else (lambda x, mb=mb: mb.h(x[None, :])[0])
            f.update(mb.z, R=mb.R, hx=hx, H=mb.linear_H(f._dim_x) if self.vectorised else None)
        return len(meas)

    def step(self, dt_s: float, reports: Sequence[VehicleReport], **predict_kw) -> int:
        """predict(dt_s, **predict_kw) followed by update(reports)."""
        self.predict(dt_s, **predict_kw)
        return self.update(reports)


__all__ = ("UKFParams", "scaled_beta", "TrafficUKF")
