"""Modified Payne-Whitham (PW) cell model, vectorised over lanes x cells.

Equations (paper, section "Modified PW model"):

* density, eq. (eqmodifyrho)::

    rho_j' = rho_j - dt/dx (rho_j V_j - rho_{j-1} V_{j-1}) + dt/dx rho_LC,j V_LC,j

* speed, eq. (eqmodifyv)::

    V_j' = V_j - dt/dx V_j (V_j - V_{j-1}) + dt (V_e(rho_j) - V_j) / tau
           - dt/dx c0^2 (rho_{j+1} - rho_j) / (rho_j + eps)
           + dt/dx rho_LC,j V_LC,j (V_LC,j - V_j) / (rho_j + eps)

* equilibrium speed, eq. (eqVe): V_e = v0 for rho <= rho_c, c (rho_jam/rho - 1)
  above, rho_c = rho_jam / (v0/c + 1).

With rho_LC = 0 the LC terms vanish identically and the update is the standard PW
model (the paper's baseline): :func:`step` with ``rho_lc=None`` *is* that baseline.

Arrays have shape ``(..., n_lanes, n_cells)``; any leading batch dimensions (e.g.
the UKF's sigma points) are propagated in one call. The sub-steps run in the compiled
kernel :mod:`ecolc_model.cell_kernel` (the one implementation of the three equations). Cell ``j`` covers
``[origin + j dx, origin + (j+1) dx)``; traffic flows towards increasing ``j``.

Red light (paper, after eq. (eqVe), and docs/method.md): while the signal is red
(yellow counts as red) the speed of the stop-line cell is zero, so nothing leaves
it, and the equilibrium speed of the last ``red_light_cells`` cells before the stop
line is capped by a linear ramp ``v0 * k / red_light_cells`` where ``k`` is the
number of cells between the cell and the stop-line cell (k = 0 at the stop-line
cell). The ramp is our reading of the "enhanced equilibrium speed" of the cited
work, which the paper does not spell out. While red, the cell just beyond the stop
line takes its own speed as upstream speed in the convective term (the stopped
stop-line cell would otherwise brake vehicles that already passed the signal).

Boundaries: the upstream ghost cell (index -1) has density/speed ``inflow_rho`` /
``inflow_v`` (default: copy of cell 0, zero gradient); the downstream ghost cell
(index n_cells) has density ``outflow_rho`` (default: copy of the last cell) and
the last cell discharges freely (its flux rho V leaves the corridor).

Lanes that end (``lane_end``, :class:`LaneEndCells` of an
:class:`ecolc_model.road_layout.RoadLayout`; docs/method.md "Lanes that end"): the
receiving capacity of a cell past its lane's end is 0, so nothing flows into it (the
sending cell keeps its vehicles), and the lane's last open cell is a stop line that is
always red (speed 0, the red-light cap of V_e before it). Without lane ends the update is
the one above, bit for bit.

Stability: every step of length dt is split into ``n`` equal sub-steps with
``(v0 + c0) h / dx <= cfl_max``, ``h <= max_substep_s`` and ``h <= tau``
(:func:`substeps_for`). Speeds are clipped to [0, v0], so the CFL number
``V h / dx`` never exceeds ``cfl_max``. Densities are clipped to [0, rho_jam]
after every sub-step (the only place where vehicles can be lost or created;
conservation is exact while no clip is active).

With ``step(..., clip=False)`` (UKF sigma points) densities are not clipped, see
:func:`step`; vehicles are then conserved exactly except for the receiving limit.

Receiving limit (``params.flux_limiter``, default on): the explicit PW flux
``rho_{j-1} V_{j-1}`` can push a cell beyond ``rho_jam`` (the upstream cell's
V_e does not know the cell ahead is full), and clipping would then delete
vehicles - about 0.4 veh/s per queued lane in our red-light runs. The flux into
cell j is therefore limited to ``(rho_jam - rho_j) dx / h``; the same value is
the sending cell's outflow, so vehicles are conserved. The limit is inactive
(the update is eq. (eqmodifyrho) verbatim) unless a cell would overflow; it is
a numerical guard, not a change of the model, and it is applied identically to
the baseline (rho_LC = 0) and the modified model.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from functools import lru_cache
from typing import NamedTuple, Optional, Sequence, Tuple

import numpy as np

from .cell_kernel import advance_rows, equilibrium_speeds
from .params import CellModelParams

@dataclass(frozen=True)
class SignalTiming:
    """Red periods of the signal at the end of the stop-line cell.

    ``red_intervals_s`` are half-open ``[start, end)`` times on the same clock as
    the ``t_s`` / ``t0_s`` arguments of :func:`step` and :func:`rollout`; include the
    yellow time in the red intervals (docs/method.md: yellow counts as red).
    """

    stop_line_cell: int
    red_intervals_s: Tuple[Tuple[float, float], ...] = ()

    def __post_init__(self) -> None:
        ivs = tuple(sorted((float(a), float(b)) for a, b in self.red_intervals_s))
        object.__setattr__(self, "red_intervals_s", ivs)
        disjoint = all(ivs[i][1] <= ivs[i + 1][0] for i in range(len(ivs) - 1))
        object.__setattr__(self, "_starts", [a for a, _ in ivs] if disjoint else None)

    def is_red(self, t_s: float) -> bool:
        """True if the signal is red (or yellow) at time ``t_s``."""
        starts = self._starts
        if starts is None:
            return any(start <= t_s < end for start, end in self.red_intervals_s)
        i = bisect.bisect_right(starts, t_s) - 1
        return i >= 0 and t_s < self.red_intervals_s[i][1]

    @staticmethod
    def always_red(stop_line_cell: int) -> "SignalTiming":
        """A signal that stays red for ever (handy for tests and worst cases)."""
        return SignalTiming(stop_line_cell, ((-math.inf, math.inf),))

    @staticmethod
    def at_stop_line(stop_line_m: float, red_intervals_s, origin_m: float,
                     cell_length_m: float) -> "SignalTiming":
        """The red periods of a signal whose stop line is at ``stop_line_m`` on a grid of
        ``cell_length_m`` cells from ``origin_m``: the one conversion of a SPaT
        (``SignalTiming.at_stop_line(spat.stop_line_m, spat.red_intervals(), ...)``) or a
        fixed-time plan into the cell model's red-light treatment (eq. eqVe)."""
        return SignalTiming(stop_line_cell_index(stop_line_m, origin_m, cell_length_m), tuple(red_intervals_s))


class Rollout(NamedTuple):
    """Predicted states at ``times_s`` (one entry per output step, initial state excluded)."""

    times_s: np.ndarray   # (K,) [s]
    rho: np.ndarray       # (K, ..., n_lanes, n_cells) [veh/m]
    v: np.ndarray         # (K, ..., n_lanes, n_cells) [m/s]


def stop_line_cell_index(stop_line_m: float, origin_m: float, cell_length_m: float) -> int:
    """Index of the cell in which the first queued vehicle waits (cell whose span
    ends at or beyond the stop line): ``ceil((s - origin)/dx) - 1``."""
    return int(math.ceil((stop_line_m - origin_m) / cell_length_m - 1e-9)) - 1


def substeps_for(dt_s: float, params: CellModelParams) -> int:
    """Number of equal sub-steps for a step of ``dt_s`` that keep the scheme stable:
    ``(v0 + c0) h / dx <= cfl_max``, ``h <= max_substep_s``, ``h <= tau``."""
    if not dt_s > 0.0:
        raise ValueError("dt_s must be > 0")
    wave_mps = params.v0_mps + params.c0_mps
    n_cfl = dt_s * wave_mps / (params.cell_length_m * params.cfl_max)
    n = max(1.0, n_cfl, dt_s / params.max_substep_s, dt_s / params.tau_s)
    return int(math.ceil(n - 1e-9))


@lru_cache(maxsize=64)
def _red_cap_cached(n_cells: int, stop_line_cell: int, red_cells: int, v0: float) -> np.ndarray:
    cap = np.full(n_cells, v0)
    for k in range(red_cells):
        j = stop_line_cell - k
        if 0 <= j < n_cells:
            cap[j] = v0 * k / red_cells
    cap.setflags(write=False)
    return cap


def red_speed_cap_mps(n_cells: int, stop_line_cell: int, params: CellModelParams) -> np.ndarray:
    """Cap on V_e [m/s] of each cell while red: ``v0 k / N`` for the ``N =
    red_light_cells`` cells ending at the stop-line cell (k cells upstream of it),
    ``v0`` elsewhere. Shape ``(n_cells,)``, read-only."""
    return _red_cap_cached(int(n_cells), int(stop_line_cell), int(params.red_light_cells),
                           float(params.v0_mps))


def equilibrium_speed_mps(rho: np.ndarray, params: CellModelParams,
                          speed_cap_mps: Optional[np.ndarray] = None) -> np.ndarray:
    """Equilibrium speed V_e(rho) [m/s], eq. (eqVe), optionally capped per cell (red light).

    ``v0`` for ``rho <= rho_c``; ``c (rho_jam / rho - 1)`` for ``rho_c <= rho <= rho_jam``;
    0 at and beyond jam density. The one implementation is the compiled
    :func:`ecolc_model.cell_kernel.equilibrium_speed`, which the sub-steps of :func:`step`
    call too; this applies it to every element of ``rho``.
    """
    p = params
    rho = np.ascontiguousarray(rho, dtype=float)
    ve = np.empty_like(rho)
    equilibrium_speeds(rho.reshape(-1), ve.reshape(-1), float(p.v0_mps), float(p.rho_c_veh_per_m),
                       float(p.c_mps * p.rho_jam_veh_per_m), float(p.c_mps))
    if speed_cap_mps is not None:
        np.minimum(ve, speed_cap_mps, out=ve)
    return ve


def substep_count(dt_s: float, params: CellModelParams, n_substeps: Optional[int] = None) -> int:
    """The sub-steps of one step: ``n_substeps`` if given (>= 1, else ValueError), else
    :func:`substeps_for`."""
    n = substeps_for(dt_s, params) if n_substeps is None else int(n_substeps)
    if n < 1:
        raise ValueError("n_substeps must be >= 1")
    return n


def lane_change_terms(rho_lc, v_lc) -> Tuple[Optional[np.ndarray], Optional[np.ndarray]]:
    """(q_lc, v_lc) of a step: the lane-change flow rho_LC V_LC of eqmodifyrho per cell,
    None when there is none (all zero: the step is the standard PW model's), and V_LC as
    a float array; ValueError for rho_lc without v_lc."""
    if rho_lc is None:
        return None, v_lc
    if v_lc is None:
        raise ValueError("v_lc is required with rho_lc")
    v_lc = np.asarray(v_lc, dtype=float)
    q_lc = np.asarray(rho_lc, dtype=float) * v_lc
    return (q_lc if np.any(q_lc) else None), v_lc


def _broadcast_boundary(value, like: np.ndarray) -> np.ndarray:
    """Boundary value broadcast to the shape of ``like[..., 0]`` (one value per lane)."""
    return np.broadcast_to(np.asarray(value, dtype=float), like.shape[:-1])


# placeholders for absent inputs, read-only like the red-light cap (one compiled signature)
_NO_CAP = np.zeros(1)
_NO_ROW = np.zeros(1)
_NO_FIELD = np.zeros((1, 1))
_NO_CLOSED = np.zeros((1, 1), dtype=np.bool_)
for _a in (_NO_CAP, _NO_ROW, _NO_FIELD, _NO_CLOSED):
    _a.setflags(write=False)


def _rows(value, like: np.ndarray) -> np.ndarray:
    """A boundary value as one float per row of ``like`` (rows = all but the cell axis)."""
    return _read_only(_broadcast_boundary(value, like).reshape(-1))


def _read_only(a: np.ndarray) -> np.ndarray:
    """A C-contiguous float64 read-only array with the values of ``a``."""
    a = np.ascontiguousarray(a, dtype=float)
    if a.flags.writeable:
        a = a.view()
        a.setflags(write=False)
    return a


@lru_cache(maxsize=16)
def _kernel_constants(p: CellModelParams) -> np.ndarray:
    """(dx, v0, rho_jam, rho_c, c rho_jam, c, tau, c0^2, eps), the kernel's ``constants``."""
    out = np.array([p.cell_length_m, p.v0_mps, p.rho_jam_veh_per_m, p.rho_c_veh_per_m,
                    p.c_mps * p.rho_jam_veh_per_m, p.c_mps, p.tau_s, p.c0_sq_m2_per_s2,
                    p.epsilon_veh_per_m], dtype=float)
    out.setflags(write=False)
    return out


def _advance(rho: np.ndarray, v: np.ndarray, h_s: float, n: int, red: np.ndarray, red_cell: int,
             cap: np.ndarray, q_lc: Optional[np.ndarray], v_lc: Optional[np.ndarray],
             inflow_rho, inflow_v, outflow_rho, clip: bool,
             p: CellModelParams, lane_end: Optional["LaneEndCells"] = None) -> Tuple[np.ndarray, np.ndarray]:
    """``n`` sub-steps of ``h_s`` by the compiled kernel (:mod:`ecolc_model.cell_kernel`,
    eqs. eqmodifyrho, eqmodifyv, eqVe) on fresh arrays ``rho``, ``v`` (they are overwritten)."""
    shape = rho.shape
    n_cells = shape[-1]
    rho2 = rho.reshape(-1, n_cells)
    v2 = v.reshape(-1, n_cells)
    if q_lc is not None:
        q2 = _read_only(np.broadcast_to(q_lc, shape).reshape(-1, n_cells))
        vl2 = _read_only(np.broadcast_to(v_lc, shape).reshape(-1, n_cells))
    else:
        q2 = vl2 = _NO_FIELD
    rin = _NO_ROW if inflow_rho is None else _rows(inflow_rho, rho)
    vin = _NO_ROW if inflow_v is None else _rows(inflow_v, rho)
    rout = _NO_ROW if outflow_rho is None else _rows(outflow_rho, rho)
    if lane_end is not None:      # (lanes, cells) per row: repeated over any batch dimension
        n_rep = rho2.shape[0] // lane_end.closed.shape[0]
        closed2 = _read_only_mask(np.tile(lane_end.closed, (n_rep, 1)))
        ecap2 = _read_only(np.tile(lane_end.speed_cap_mps, (n_rep, 1)))
    else:
        closed2, ecap2 = _NO_CLOSED, _NO_FIELD
    advance_rows(rho2, v2, float(h_s), int(n), red, int(red_cell), cap, q2, vl2, q_lc is not None,
                 rin, vin, inflow_rho is not None, inflow_v is not None, rout, outflow_rho is not None,
                 bool(clip), bool(p.flux_limiter), _kernel_constants(p), closed2, ecap2, lane_end is not None)
    return rho2.reshape(shape), v2.reshape(shape)


def _read_only_mask(a: np.ndarray) -> np.ndarray:
    """A C-contiguous bool read-only array with the values of ``a``."""
    a = np.ascontiguousarray(a, dtype=np.bool_)
    if a.flags.writeable:
        a = a.view()
        a.setflags(write=False)
    return a


class LaneEndCells(NamedTuple):
    """Lanes that end, as the cell model sees them (``ecolc_model.road_layout``): ``closed``
    ``(n_lanes, n_cells)`` bool, the cells past a lane's end (receiving capacity 0 in eq.
    eqmodifyrho, never holding vehicles), and ``speed_cap_mps`` ``(n_lanes, n_cells)``,
    the cap on V_e (eq. eqVe) before each end, the red-light ramp of a stop line that is
    always red."""

    closed: np.ndarray
    speed_cap_mps: np.ndarray

    @staticmethod
    def of(layout, n_lanes: int, n_cells: int, origin_m: float,
           params: CellModelParams) -> Optional["LaneEndCells"]:
        """The cells of ``layout`` (a :class:`~ecolc_model.road_layout.RoadLayout`) on a grid;
        None when no lane ends on it (the model is then the paper's, bit for bit)."""
        if layout is None or layout.empty:
            return None
        closed = layout.closed_cells(n_lanes, n_cells, origin_m, params.cell_length_m)
        if not closed.any():
            return None
        cap = layout.end_speed_cap_mps(n_lanes, n_cells, origin_m, params.cell_length_m, params.v0_mps,
                                       params.red_light_cells)
        return LaneEndCells(closed, cap)

    def clear(self, rho: np.ndarray) -> np.ndarray:
        """``rho`` with the closed cells emptied (an estimate's residue past a lane's end:
        nobody drives there)."""
        return np.where(self.closed, 0.0, rho)


def _clamp(a: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """In-place clip of a float array (np.clip has a large per-call overhead)."""
    np.maximum(a, lo, out=a)
    np.minimum(a, hi, out=a)
    return a


def clip_state(rho: np.ndarray, v: np.ndarray, p: CellModelParams) -> Tuple[np.ndarray, np.ndarray]:
    """Copies of (rho, v) inside [0, rho_jam] x [0, v0]; NaN -> 0."""
    rho = np.minimum(np.maximum(np.asarray(rho, dtype=float), 0.0), p.rho_jam_veh_per_m)
    v = np.minimum(np.maximum(np.asarray(v, dtype=float), 0.0), p.v0_mps)
    if not (np.isfinite(rho.sum()) and np.isfinite(v.sum())):
        np.nan_to_num(rho, copy=False, nan=0.0)
        np.nan_to_num(v, copy=False, nan=0.0)
    return rho, v


def step(rho: np.ndarray, v: np.ndarray, dt_s: float, params: CellModelParams = CellModelParams(),
         *, rho_lc: Optional[np.ndarray] = None, v_lc: Optional[np.ndarray] = None,
         signal: Optional[SignalTiming] = None, t_s: float = 0.0,
         inflow_rho=None, inflow_v=None, outflow_rho=None,
         n_substeps: Optional[int] = None, clip: bool = True,
         lane_end: Optional[LaneEndCells] = None) -> Tuple[np.ndarray, np.ndarray]:
    """Advance the cell states by ``dt_s`` seconds (eqs. eqmodifyrho, eqmodifyv).

    Parameters
    ----------
    rho, v: densities [veh/m] and speeds [m/s], shape ``(..., n_lanes, n_cells)``.
        Inputs are first clipped to [0, rho_jam] x [0, v0] (NaN -> 0).
    dt_s: step length [s]; split into :func:`substeps_for` sub-steps unless
        ``n_substeps`` is given.
    rho_lc, v_lc: lane-change density rho_LC [veh/m] (positive = entering this
        lane, negative = leaving) and speed V_LC [m/s] of the changing vehicles,
        broadcastable to ``rho``; held constant over the step. ``None`` (or zeros)
        gives the standard PW model.
    signal: red periods at the stop-line cell; ``t_s`` is the time at the start of
        the step on the signal's clock (each sub-step looks at its own start time).
    inflow_rho, inflow_v: upstream ghost cell [veh/m], [m/s], scalar or per lane;
        None = zero-gradient (copy of cell 0).
    outflow_rho: downstream ghost-cell density [veh/m]; None = copy of last cell.
    clip: keep states in [0, rho_jam] x [0, v0] (inputs and every sub-step; the
        model proper). ``False`` leaves densities unclipped - the equations are
        extended linearly beyond [0, rho_jam] (the 1/(rho+eps) denominators use
        max(rho, 0), the receiving limit never goes negative) - while speeds stay
        in [0, v0] (negative speeds would make the upwind scheme unstable). For
        UKF sigma points, which are quadrature nodes rather than states: clipping
        them biases the propagated mean (E[max(rho, 0)] > max(E[rho], 0) creates
        vehicles in empty cells).
    lane_end: lanes that end (:class:`LaneEndCells`): nothing flows into a cell past its
        lane's end, V_e is capped before it; None: every cell is open (the paper).

    Returns
    -------
    (rho, v) after dt_s, same shape, inside physical bounds (unless ``clip=False``).
    """
    p = params
    rho = np.array(rho, dtype=float)     # own copies: the kernel works in place and makes
    v = np.array(v, dtype=float)         # them valid first (clip_state, or NaN -> 0 and V in [0, v0])
    if rho.shape != v.shape:
        rho, v = (np.array(a) for a in np.broadcast_arrays(rho, v))
    n = substep_count(dt_s, p, n_substeps)
    h = dt_s / n
    q_lc, v_lc = lane_change_terms(rho_lc, v_lc)
    n_cells = rho.shape[-1]
    red_cell = -1
    red = np.zeros(n, dtype=bool)
    if signal is not None and 0 <= signal.stop_line_cell < n_cells:
        red_cell = int(signal.stop_line_cell)
        red[:] = [signal.is_red(t_s + i * h) for i in range(n)]
    cap = red_speed_cap_mps(n_cells, red_cell, p) if red.any() else _NO_CAP
    rho, v = _advance(rho, v, h, n, red, red_cell, cap, q_lc, v_lc, inflow_rho, inflow_v,
                      outflow_rho, clip, p, lane_end)
    if signal is not None and signal.is_red(t_s + dt_s) and 0 <= signal.stop_line_cell < n_cells:
        v[..., signal.stop_line_cell] = 0.0
    return rho, v


def rollout(rho: np.ndarray, v: np.ndarray, params: CellModelParams = CellModelParams(), *,
            horizon_s: float = 10.0, dt_s: float = 1.0, t0_s: float = 0.0,
            rho_lc_steps: Optional[np.ndarray] = None, v_lc_steps: Optional[np.ndarray] = None,
            signal: Optional[SignalTiming] = None,
            inflow_rho=None, inflow_v=None, outflow_rho=None,
            lane_end: Optional[LaneEndCells] = None) -> Rollout:
    """Predict ``horizon_s`` seconds ahead with output every ``dt_s`` (default 10 x 1 s).

    ``rho_lc_steps`` / ``v_lc_steps`` have shape ``(K, ..., n_lanes, n_cells)`` (or
    broadcast to it): entry ``k`` is applied during the step from ``t0 + k dt`` to
    ``t0 + (k+1) dt``. Returns a :class:`Rollout` with ``K = round(horizon/dt)``
    states at ``t0 + dt, ..., t0 + K dt`` (the initial state is not repeated).
    ``lane_end``: lanes that end (:class:`LaneEndCells`; their closed cells start empty).
    """
    n_steps = int(round(horizon_s / dt_s))
    if n_steps < 1:
        raise ValueError("horizon_s must be at least one dt_s")
    rho, v = clip_state(rho, v, params)
    if lane_end is not None:
        rho = lane_end.clear(rho)
    out_rho = np.empty((n_steps,) + rho.shape)
    out_v = np.empty((n_steps,) + rho.shape)
    n_sub = substeps_for(dt_s, params)
    for k in range(n_steps):
        rl = None if rho_lc_steps is None else rho_lc_steps[k]
        vl = None if v_lc_steps is None else v_lc_steps[k]
        rho, v = step(rho, v, dt_s, params, rho_lc=rl, v_lc=vl, signal=signal,
                      t_s=t0_s + k * dt_s, inflow_rho=inflow_rho, inflow_v=inflow_v,
                      outflow_rho=outflow_rho, n_substeps=n_sub, lane_end=lane_end)
        out_rho[k] = rho
        out_v[k] = v
    times = t0_s + dt_s * np.arange(1, n_steps + 1)
    return Rollout(times, out_rho, out_v)


def vehicle_count(rho: np.ndarray, params: CellModelParams = CellModelParams()) -> np.ndarray:
    """Number of vehicles per lane, sum_j rho_j dx, shape ``(..., n_lanes)``."""
    return np.asarray(rho).sum(axis=-1) * params.cell_length_m


def boundary_flows_veh(rho: np.ndarray, v: np.ndarray, dt_s: float,
                       params: CellModelParams = CellModelParams(), *,
                       inflow_rho=None, inflow_v=None) -> Tuple[np.ndarray, np.ndarray]:
    """(inflow, outflow) vehicles per lane during one sub-step of ``dt_s`` from state
    (rho, v): ``dt rho_in v_in`` and ``dt rho_last v_last``. Used by conservation checks."""
    rho, v = clip_state(rho, v, params)
    rin = rho[..., 0] if inflow_rho is None else _broadcast_boundary(inflow_rho, rho)
    vin = v[..., 0] if inflow_v is None else _broadcast_boundary(inflow_v, v)
    q_in = rin * vin
    if params.flux_limiter:
        q_in = np.minimum(q_in, (params.rho_jam_veh_per_m - rho[..., 0]) * params.cell_length_m / dt_s)
    return dt_s * q_in, dt_s * rho[..., -1] * v[..., -1]


__all__: Sequence[str] = (
    "SignalTiming", "Rollout", "LaneEndCells", "stop_line_cell_index", "substeps_for", "red_speed_cap_mps", "clip_state",
    "equilibrium_speed_mps", "step", "rollout", "vehicle_count", "boundary_flows_veh",
)
