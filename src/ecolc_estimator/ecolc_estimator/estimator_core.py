"""One estimation cycle: validate V2V reports, predict and update the UKF (no rclpy).

The node calls :meth:`EstimatorCore.cycle` every estimation period (0.5 s, docs/method.md)
with the reports received since the last cycle. The CAV's own state and sensor are
one more report (it is a connected vehicle too). The signal's red periods enter the
process model (eq. eqVe's red-light treatment via ``SignalTiming``).
"""
from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from ecolc_model.report_filter import ReportFilter, ReportLimits
from ecolc_model.reports import V2VReport
from ecolc_estimator.banded_ukf import BandedTrafficUKF
from ecolc_estimator.ukf_core import TrafficUKF, UKFParams
from ecolc_model import cell_model as cm
from ecolc_model.grid import CellGrid
from ecolc_model.params import CellModelParams


@dataclass
class Estimate:
    """Result of one cycle; arrays are (n_lanes, n_cells)."""
    t_s: float
    rho_veh_per_m: np.ndarray
    v_mps: np.ndarray
    rho_var: np.ndarray
    v_var: np.ndarray
    n_measurements: int
    rejected: Counter
    predict_only: bool
    reset: bool                  # time went backwards or jumped ahead: the filter restarted
    nonfinite_reset: bool = False  # the filter produced NaN/inf and was restarted


class EstimatorCore:
    """Report validation + :class:`TrafficUKF`, with time bookkeeping.

    ``grid`` is the estimated corridor's cells (its cell length the cell model's);
    ``limits`` default to reports on the grid's lanes up to its last cell's end."""

    def __init__(self, grid: CellGrid, cell_params: CellModelParams = CellModelParams(),
                 ukf_params: UKFParams = UKFParams(), limits: Optional[ReportLimits] = None,
                 period_s: float = 0.5, max_gap_s: float = 30.0):
        if grid.cell_length_m != cell_params.cell_length_m:
            raise ValueError(f"grid cells of {grid.cell_length_m} m, cell model of {cell_params.cell_length_m} m")
        self.grid = grid
        #: a longer silence restarts the filter: predicting across it would cost
        #: ~dt/(CFL step) model sub-steps for a state no better than the prior
        self.max_gap_s = float(max_gap_s)
        self.cell_params = cell_params
        self.ukf_params = ukf_params
        self.period_s = float(period_s)
        self.n_cells = grid.n_cells
        self.limits = limits or ReportLimits(corridor_length_m=grid.end_m, n_lanes=grid.n_lanes)
        self.filter = ReportFilter(self.limits)
        self.ukf = self._new_ukf()
        self.last_t_s: Optional[float] = None
        self.n_resets = 0

    def _new_ukf(self):
        """The filter ``ukf_params.filter_form`` names: the dense reference or the banded one."""
        cls = BandedTrafficUKF if self.ukf_params.filter_form == "banded" else TrafficUKF
        return cls(self.grid.n_lanes, self.n_cells, self.cell_params, self.ukf_params,
                   origin_m=self.grid.origin_m)

    def cycle(self, t_s: float, reports: Sequence[V2VReport],
              signal: Optional[cm.SignalTiming] = None) -> Estimate:
        """Estimate at ``t_s`` from the reports received since the last cycle.

        A time that goes backwards (a replayed bag restarted, a clock reset) starts
        the filter afresh and is reported as ``reset``; so does a jump forward by more
        than ``max_gap_s`` (a clock jump or a corrupt stamp).
        """
        reset = False
        if self.last_t_s is not None and not 0.0 <= t_s - self.last_t_s <= self.max_gap_s:
            self.ukf = self._new_ukf()
            self.filter = ReportFilter(self.limits)
            self.last_t_s = None
            self.n_resets += 1
            reset = True
        dt_s = self.period_s if self.last_t_s is None else t_s - self.last_t_s
        accepted, rejected = self.filter.filter(reports, now_s=t_s)
        if dt_s > 0.0:
            self.ukf.predict(dt_s, signal=signal, t_s=t_s - dt_s)
        n_meas = self.ukf.update(accepted)   # no measurements: the prior is kept
        self.last_t_s = t_s
        fields = self.ukf.fields()      # new arrays, not views of the filter's state
        nonfinite = not all(np.all(np.isfinite(a)) for a in fields)
        if nonfinite:
            # Never publish or keep a corrupted state: start afresh from the prior.
            self.ukf = self._new_ukf()
            self.n_resets += 1
            fields = self.ukf.fields()
        return Estimate(t_s, *fields, n_meas, rejected, predict_only=n_meas == 0,
                        reset=reset, nonfinite_reset=nonfinite)
