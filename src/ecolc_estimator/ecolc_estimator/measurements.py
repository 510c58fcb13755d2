"""Measurement model of the traffic UKF: V2V reports -> measurement rows (no ROS).

Built anew for every update, so the number of rows changes every step. A report
describes two vehicles (paper, "Framework"): the CV (front bumper ``x``, speed) and,
through its sensor, its leader (bumper-to-bumper gap ``g``, speed), whose front is
at ``x + s`` with the front-to-front spacing ``s = g + L``. Rows:

* speed, eq. (eqvmeasure): the CV's speed at ``x`` and its leader's at ``x + s``
  (unless that leader is itself a reporting CV): ``y = (1-lam) v_j + lam v_{j+1}``;
* spacing, eq. (eqrhomeasure), at the midpoint of the two fronts. A spacing longer
  than ``max_spacing_m`` is clipped to it (``long_spacing="clip"``: the gap is
  evidence of low density - dropping it, the former behaviour ``"drop"``, left
  sparse traffic unmeasured and the estimate biased high). ``spacing_form``:

  - ``"spacing"``: the paper's form ``y = s = (1-beta)/rho_j + beta/rho_{j+1}``;
  - ``"density"``: the same relation read as ``1/s = (1-beta) rho_j + beta rho_{j+1}``
    (noise by the delta method, ``sd_rho = sd_s / s^2``). Linear in the state, so
    the unscented transform has no bias: with 1/rho, sigma points at low density
    (the spread is sqrt(n) ~ 11 standard deviations per lane block) predict very
    long spacings, the predicted spacing exceeds the measured one and the filter
    raises the density to compensate (SUMO, default scenario, 90 s, t >= 50 s:
    estimate RMSE 0.69 -> 0.56 veh/cell from this change alone);

* coverage counts (``coverage_std_veh > 0``): the reports determine the
  occupancy of whole cells - no front lies between a CV and its sensed leader,
  none within ``sensing_range_m`` ahead of a CV whose sensor sees no leader
  (``has_leader`` false, not a dropped leader part), none within ``min_spacing_m``
  of a known front (vehicle length + minimum gap). A cell that the union of these
  stretches covers (to within ``coverage_tol_m``) holds exactly the known fronts in
  it: ``y = n_j = dx rho_j`` [veh] (``coverage_mode="count"``). This is eq.
  (eqrhomeasure)'s information at cell resolution - the spacing says where the
  next vehicle is, hence which cells are empty - so a spacing row whose midpoint
  cell is covered is not used as well. ``coverage_mode="smooth"`` instead gives
  every cell a gap covers (at least half of it) the gap's density 1/s (0 in a free
  sensing range): eq. (eqrhomeasure) spread over the gap;
* uncovered cells (``uncovered_std_veh > 0``): when there is at least one report,
  every cell no report covers gets a weak row towards the empty-road prior
  (``rho_prior_veh_per_m``; with no report at all nothing is measured and the
  filter only predicts, as a V2V outage must not empty the road; ``uncovered_target
  = "share"`` spreads the vehicles the reports imply but do not place instead, see
  :class:`~ecolc_estimator.ukf_core.UKFParams`). Without it the
  filter's cross-covariances spread each positive innovation of a covered cell
  (a vehicle entering, a CV arriving earlier than the model moved it) into the
  unobserved neighbours, where nothing removes it again.

``j, lam`` come from :func:`ecolc_model.grid.interp_weights` (values at cell
centres; see that module for the paper's edge convention).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence, Tuple

import numpy as np

from ecolc_model.grid import CellGrid, cell_index, interp_weights
from ecolc_model.reports import VehicleReport, report_columns


@dataclass
class MeasurementSet:
    """Measurement vector of one update.

    Row ``i`` concerns lane ``lane[i]`` and is interpolated between cells ``cell[i]``
    and ``cell[i]+1`` with weight ``lam[i]`` on the second:

    * speed [m/s] (``is_spacing`` and ``is_density`` False), eq. (eqvmeasure):
      ``(1-lam) v_j + lam v_{j+1}``;
    * front-to-front spacing [m] (``is_spacing``), eq. (eqrhomeasure):
      ``(1-lam)/rho_j + lam/rho_{j+1}``, densities floored at ``rho_floor``;
    * linear in density (``is_density``): ``scale ((1-lam) rho_j + lam rho_{j+1})``
      (``scale`` 1: a density [veh/m]; ``scale = dx``, ``lam = 0``: a cell's count).

    ``r_var[i]`` is the noise variance. ``idx_a``/``idx_b`` are the matching
    entries of a state vector laid out as ``[rho(lanes x cells), v(lanes x cells)]``
    over ``lanes`` (all lanes by default; :meth:`for_lanes` re-indexes for a lane
    block).
    """

    z: np.ndarray
    r_var: np.ndarray
    lane: np.ndarray
    cell: np.ndarray
    lam: np.ndarray
    is_spacing: np.ndarray
    rho_floor: float
    idx_a: np.ndarray
    idx_b: np.ndarray
    is_density: Optional[np.ndarray] = None
    scale: Optional[np.ndarray] = None

    def __post_init__(self) -> None:
        n = self.z.shape[0]
        if self.is_density is None:
            self.is_density = np.zeros(n, bool)
        if self.scale is None:
            self.scale = np.ones(n)

    @staticmethod
    def create(z, r_var, lane, cell, lam, is_spacing, rho_floor: float,
               lanes: Sequence[int], n_cells: int, is_density=None, scale=None) -> "MeasurementSet":
        n = np.shape(z)[0]
        m = MeasurementSet(np.asarray(z, float), np.asarray(r_var, float),
                           np.asarray(lane, np.int64), np.asarray(cell, np.int64),
                           np.asarray(lam, float), np.asarray(is_spacing, bool), rho_floor,
                           np.zeros(0, np.int64), np.zeros(0, np.int64),
                           np.zeros(n, bool) if is_density is None else np.asarray(is_density, bool),
                           np.ones(n) if scale is None else np.asarray(scale, float))
        return m.for_lanes(lanes, n_cells)

    def for_lanes(self, lanes: Sequence[int], n_cells: int) -> "MeasurementSet":
        """The measurements of ``lanes``, indexed into that block's state vector."""
        lanes = list(lanes)
        pos_of = np.full(max(lanes) + 1 if lanes else 1, -1, np.int64)
        pos_of[lanes] = np.arange(len(lanes))
        sel = np.nonzero((self.lane <= max(lanes)) & (pos_of[np.minimum(self.lane, max(lanes))] >= 0))[0] \
            if lanes else np.zeros(0, np.int64)
        local = pos_of[self.lane[sel]]
        n_half = len(lanes) * n_cells
        base = local * n_cells + self.cell[sel]
        on_rho = self.is_spacing[sel] | self.is_density[sel]
        base = np.where(on_rho, base, base + n_half)
        return MeasurementSet(self.z[sel], self.r_var[sel], self.lane[sel], self.cell[sel],
                              self.lam[sel], self.is_spacing[sel], self.rho_floor, base, base + 1,
                              self.is_density[sel], self.scale[sel])

    def __len__(self) -> int:
        return int(self.z.shape[0])

    @property
    def R(self) -> np.ndarray:
        return np.diag(self.r_var)

    def linear_H(self, n_state: int) -> Optional[np.ndarray]:
        """Dense ``(m, n_state)`` matrix with ``h(x) = H x``, or None when a row is
        nonlinear (a spacing row in the paper's 1/rho form)."""
        if self.is_spacing.any():
            return None
        H = np.zeros((len(self), n_state))
        rows = np.arange(len(self))
        np.add.at(H, (rows, self.idx_a), (1.0 - self.lam) * self.scale)
        np.add.at(H, (rows, self.idx_b), self.lam * self.scale)
        return H

    def h(self, states: np.ndarray) -> np.ndarray:
        """Predicted measurements for states ``(S, n)`` (or ``(n,)``) -> ``(S, m)`` / ``(m,)``."""
        x = np.atleast_2d(states)
        a = x[:, self.idx_a]
        b = x[:, self.idx_b]
        lam = self.lam
        out = (1.0 - lam) * a + lam * b
        if self.is_spacing.any():
            sp = self.is_spacing
            ra = np.maximum(a[:, sp], self.rho_floor)
            rb = np.maximum(b[:, sp], self.rho_floor)
            out[:, sp] = (1.0 - lam[sp]) / ra + lam[sp] / rb
        if self.is_density.any():
            out *= self.scale
        return out if np.ndim(states) == 2 else out[0]


class _Rows:
    """Measurement rows being collected (parallel lists, concatenated at the end)."""

    def __init__(self) -> None:
        self.cols = {k: [] for k in ("lane", "pos", "z", "var", "sp", "den", "scale", "cell")}

    def add(self, lane, pos, z, var, spacing: bool, density: bool, scale: float = 1.0, cell=None) -> None:
        n = np.shape(lane)[0]
        self.cols["lane"].append(np.asarray(lane, np.int64))
        self.cols["pos"].append(np.asarray(pos, float))
        self.cols["z"].append(np.asarray(z, float))
        self.cols["var"].append(np.broadcast_to(np.asarray(var, float), (n,)))
        self.cols["sp"].append(np.full(n, spacing))
        self.cols["den"].append(np.full(n, density))
        self.cols["scale"].append(np.full(n, scale))
        self.cols["cell"].append(np.full(n, -1, np.int64) if cell is None else np.asarray(cell, np.int64))

    def arrays(self):
        return {k: np.concatenate(v) for k, v in self.cols.items()}


def build_measurements(reports: Sequence[VehicleReport], p, grid: CellGrid, v_max_mps: float) -> MeasurementSet:
    """Measurement rows of this step's reports (see the module docstring), indexed into
    the full state ``[rho (lanes x cells), v (lanes x cells)]``. ``p`` is the
    :class:`~ecolc_estimator.ukf_core.UKFParams`. Reports outside the grid or with
    non-finite values contribute nothing (the node validates them first)."""
    dx = grid.cell_length_m
    cols = report_columns(reports, grid.n_lanes)
    inside = (cols.position_m >= grid.origin_m) & (cols.position_m < grid.end_m)
    lane, pos, spd, has, gap, lspd, free, _ = (a[inside] for a in cols)
    spacing = np.where(has, gap + p.vehicle_length_m, np.inf)
    lead_pos = pos + spacing
    rows = _Rows()
    # eq. (eqvmeasure): the CVs' own speeds ...
    rows.add(lane, pos, np.clip(spd, 0.0, v_max_mps), p.sigma_speed_mps ** 2, False, False)
    # ... and their leaders', unless the leader is a reporting CV
    if lane.size:
        dup = ((lane[:, None] == lane[None, :])
               & (np.abs(pos[None, :] - lead_pos[:, None]) <= p.leader_dedupe_m)).any(axis=1)
    else:
        dup = np.zeros(0, bool)
    use_l = has & (lead_pos < grid.end_m) & ~dup
    rows.add(lane[use_l], lead_pos[use_l], np.minimum(lspd[use_l], v_max_mps), p.sigma_speed_mps ** 2,
             False, False)
    # eq. (eqrhomeasure): spacing at the midpoint of the two fronts
    use_s = has & (spacing <= p.max_spacing_m) if p.long_spacing == "drop" else has.copy()
    mid = pos[use_s] + 0.5 * spacing[use_s]
    keep = mid < grid.end_m
    y_sp = np.minimum(spacing[use_s][keep], p.max_spacing_m)
    sd = np.maximum(p.sigma_spacing_min_m, p.sigma_spacing_rel * y_sp)
    if p.spacing_form == "density":
        rows.add(lane[use_s][keep], mid[keep], 1.0 / y_sp, (sd / y_sp ** 2) ** 2, False, True)
    else:
        rows.add(lane[use_s][keep], mid[keep], y_sp, sd ** 2, True, False)
    r = rows.arrays()
    j, lam = interp_weights(r["pos"], grid.origin_m, dx, grid.n_cells, p.cell_value_offset)
    if p.coverage_std_veh > 0.0 and lane.size:
        rows_fn = coverage_counts if p.coverage_mode == "count" else gap_densities
        c_lane, c_cell, c_count = rows_fn(lane, pos, has, lead_pos, free, p, grid)
        covered = np.zeros((grid.n_lanes, grid.n_cells), bool)
        covered[c_lane, c_cell] = True
        # a spacing whose midpoint cell is covered says what the counts say
        mid_cell = np.clip(cell_index(r["pos"], grid.origin_m, dx), 0, grid.n_cells - 1)
        keep = ~((r["sp"] | r["den"]) & covered[r["lane"], mid_cell])
        r = {k: v[keep] for k, v in r.items()}
        j, lam = j[keep], lam[keep]
        extra = _Rows()
        extra.add(c_lane, np.zeros(c_lane.shape), c_count, p.coverage_std_veh ** 2, False, True, dx, c_cell)
        if p.uncovered_std_veh > 0.0:
            u_lane, u_cell = np.nonzero(~covered)
            target = np.full(grid.n_lanes, p.rho_prior_veh_per_m * dx)
            if p.uncovered_target == "share":
                target = _unseen_per_cell(lane, has, dup, c_lane, c_count, covered, p)
            extra.add(u_lane, np.zeros(u_lane.shape), target[u_lane], p.uncovered_std_veh ** 2,
                      False, True, dx, u_cell)
        e = extra.arrays()
        e_j = np.minimum(e["cell"], grid.n_cells - 2)          # cell j as (j, lam = 0) or (n-2, lam = 1)
        r = {k: np.concatenate((r[k], e[k])) for k in r}
        j = np.concatenate((j, e_j))
        lam = np.concatenate((lam, (e["cell"] - e_j).astype(float)))
    return MeasurementSet.create(r["z"], r["var"], r["lane"], j, lam, r["sp"], 1.0 / p.max_spacing_m,
                                 range(grid.n_lanes), grid.n_cells, r["den"], r["scale"])


def _known_fronts(x: np.ndarray, lead: np.ndarray, dedupe_m: float) -> np.ndarray:
    """Sorted fronts of the CVs and their sensed leaders, a leader that is a CV once."""
    fronts = np.sort(np.concatenate((x, lead)))
    if fronts.size > 1:
        fronts = fronts[np.concatenate(([True], np.diff(fronts) > dedupe_m))]
    return fronts


def _union(a: np.ndarray, b: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """Union of the intervals [a_i, b_i] as sorted disjoint intervals."""
    order = np.argsort(a)
    a, b = a[order], b[order]
    out_a, out_b = [a[0]], [b[0]]
    for ai, bi in zip(a[1:], b[1:]):
        if ai <= out_b[-1]:
            out_b[-1] = max(out_b[-1], bi)
        else:
            out_a.append(ai)
            out_b.append(bi)
    return np.asarray(out_a), np.asarray(out_b)


def _overlap(a: np.ndarray, b: np.ndarray, grid: CellGrid) -> np.ndarray:
    """(intervals, cells) overlap lengths [m] of the intervals [a_i, b_i] with the cells."""
    edges = grid.origin_m + grid.cell_length_m * np.arange(grid.n_cells + 1)
    return np.clip(np.minimum(b[:, None], edges[None, 1:]) - np.maximum(a[:, None], edges[None, :-1]), 0.0, None)


def coverage_counts(lane, pos, has, lead_pos, free, p, grid: CellGrid):
    """(lane, cell, count) of the cells whose occupancy the reports determine (module
    docstring, "coverage counts")."""
    dx = grid.cell_length_m
    out_l, out_c, out_n = [], [], []
    for ln in np.unique(lane):
        sel = lane == ln
        x, has_l, lp, fr = pos[sel], has[sel], lead_pos[sel], free[sel]
        fronts = _known_fronts(x, lp[has_l], p.leader_dedupe_m)
        ends = np.where(has_l, lp, np.where(fr, x + p.sensing_range_m, x))
        a = np.maximum(np.concatenate((x, fronts - p.min_spacing_m)), grid.origin_m)
        b = np.minimum(np.concatenate((ends, fronts + p.min_spacing_m)), grid.end_m)
        covered = _overlap(*_union(a, b), grid).sum(axis=0)
        cells = np.nonzero(covered >= dx - p.coverage_tol_m)[0]
        inside = fronts[(fronts >= grid.origin_m) & (fronts < grid.end_m)]
        counts = np.bincount(cell_index(inside, grid.origin_m, dx), minlength=grid.n_cells)
        out_l.append(np.full(cells.shape, ln, np.int64))
        out_c.append(cells)
        out_n.append(counts[cells].astype(float))
    if not out_l:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0)
    return np.concatenate(out_l), np.concatenate(out_c), np.concatenate(out_n)


def gap_densities(lane, pos, has, lead_pos, free, p, grid: CellGrid):
    """(lane, cell, vehicles) of eq. (eqrhomeasure) spread over each gap: a cell a gap
    covers for at least half its length has the gap's density 1/s (0 in a free
    sensing range), overlap-weighted where two gaps meet."""
    dx = grid.cell_length_m
    use = has | free
    a = np.maximum(pos[use], grid.origin_m)
    b_raw = np.where(has[use], lead_pos[use], pos[use] + p.sensing_range_m)
    dens = np.where(has[use], 1.0 / np.maximum(b_raw - pos[use], 1e-6), 0.0)
    over = _overlap(a, np.minimum(b_raw, grid.end_m), grid)
    cov = np.zeros((grid.n_lanes, grid.n_cells))
    mass = np.zeros((grid.n_lanes, grid.n_cells))
    np.add.at(cov, lane[use], over)
    np.add.at(mass, lane[use], over * dens[:, None])
    l_idx, c_idx = np.nonzero(cov >= 0.5 * dx)
    return (l_idx.astype(np.int64), c_idx.astype(np.int64),
            mass[l_idx, c_idx] / cov[l_idx, c_idx] * dx)


def _unseen_per_cell(lane, has, leader_is_cv, c_lane, c_count, covered, p) -> np.ndarray:
    """Vehicles per uncovered cell, per lane, that the reports imply but do not place:
    the share of CVs among the leaders the CVs see estimates the MPR (``(cv + 1) /
    (leaders + 2)``, a uniform prior on the share); a lane with ``n_cv`` reporting
    vehicles then carries about ``n_cv / share`` vehicles, of which those counted
    in covered cells are placed; the rest is spread over the uncovered cells."""
    n_lanes = covered.shape[0]
    share = (float(np.sum(has & leader_is_cv)) + 1.0) / (float(np.sum(has)) + 2.0)
    n_cv = np.bincount(lane, minlength=n_lanes).astype(float)
    placed = np.bincount(c_lane, weights=c_count, minlength=n_lanes)
    n_unc = np.maximum((~covered).sum(axis=1), 1)
    return np.maximum(n_cv / share - placed, 0.0) / n_unc
