"""The cell model's sub-step as it was written in numpy before the compiled kernel
(:mod:`ecolc_model.cell_kernel`) replaced it: the reference of the kernel's bit-identity
test, nothing else uses it. It keeps the numpy formulation's operation order."""

from __future__ import annotations

from typing import Optional, Tuple

import numpy as np

from ecolc_model import cell_model as cm
from ecolc_model.params import CellModelParams

SignalTiming = cm.SignalTiming


def _reference_equilibrium_speed(rho: np.ndarray, params: CellModelParams,
                          speed_cap_mps: Optional[np.ndarray] = None) -> np.ndarray:
    """Equilibrium speed V_e(rho) [m/s], eq. (eqVe), optionally capped per cell (red light).

    ``v0`` for ``rho <= rho_c``; ``c (rho_jam / rho - 1)`` for ``rho_c <= rho <= rho_jam``;
    0 at and beyond jam density. Written as ``min(v0, c (rho_jam / max(rho, rho_c) - 1))``
    (the two branches meet at ``rho_c``) with in-place operations on one new array: this
    is the function every sub-step of :func:`step` calls, on all UKF sigma points at once.
    """
    ve = np.maximum(np.asarray(rho, dtype=float), params.rho_c_veh_per_m)
    np.divide(params.c_mps * params.rho_jam_veh_per_m, ve, out=ve)
    ve -= params.c_mps
    np.minimum(ve, params.v0_mps, out=ve)
    np.maximum(ve, 0.0, out=ve)
    if speed_cap_mps is not None:
        np.minimum(ve, speed_cap_mps, out=ve)
    return ve



def _substep(rho: np.ndarray, v: np.ndarray, h_s: float, p: CellModelParams,
             q_lc: Optional[np.ndarray], v_lc: Optional[np.ndarray],
             red_cell: Optional[int], speed_cap: Optional[np.ndarray],
             inflow_rho, inflow_v, outflow_rho, clip: bool = True) -> Tuple[np.ndarray, np.ndarray]:
    """One explicit sub-step of eqs. (eqmodifyrho), (eqmodifyv); inputs are in bounds
    (``clip=True``) or anywhere (``clip=False``, see :func:`step`).

    Written with in-place operations (it runs on all UKF sigma points at once).
    """
    k = h_s / p.cell_length_m
    if red_cell is not None:
        v = v.copy()
        v[..., red_cell] = 0.0
    rho_in = rho[..., 0] if inflow_rho is None else cm._broadcast_boundary(inflow_rho, rho)
    v_in = v[..., 0] if inflow_v is None else cm._broadcast_boundary(inflow_v, v)

    # ---- eq. (eqmodifyrho): flux_in_j = rho_{j-1} V_{j-1}, flux_out_j = rho_j V_j
    flux = rho * v
    net = np.empty_like(flux)                 # becomes rho_new
    net[..., 1:] = flux[..., :-1]
    net[..., 0] = rho_in * v_in
    if p.flux_limiter:
        # receiving limit: never push a cell beyond rho_jam; the same limited value
        # is the sending cell's outflow, so vehicles are conserved
        room = np.subtract(p.rho_jam_veh_per_m, rho)
        if not clip:
            np.maximum(room, 0.0, out=room)
        room *= 1.0 / k
        np.minimum(net, room, out=net)
        flux[..., :-1] = net[..., 1:]
    net -= flux
    net *= k
    net += rho
    if q_lc is not None:
        net += k * q_lc
    rho_new = net

    # ---- eq. (eqmodifyv)
    inv_rho = rho + p.epsilon_veh_per_m if clip else np.maximum(rho, 0.0) + p.epsilon_veh_per_m
    np.reciprocal(inv_rho, out=inv_rho)       # 1 / (rho_j + eps)
    ve = _reference_equilibrium_speed(rho, p, speed_cap)   # eq. (eqVe), capped if red (a new array)
    relax = h_s / p.tau_s
    v_new = ve
    v_new *= relax                            # dt V_e / tau
    tmp = v * (1.0 - relax)                   # V_j - dt V_j / tau
    v_new += tmp
    dv = tmp                                  # V_j - V_{j-1}
    np.subtract(v[..., 1:], v[..., :-1], out=dv[..., 1:])
    dv[..., 0] = v[..., 0] - v_in
    if red_cell is not None and red_cell + 1 < v.shape[-1]:
        # a red signal separates the road: the stopped stop-line cell does not drag
        # the speed of the cell beyond the stop line through the convective term
        dv[..., red_cell + 1] = 0.0
    dv *= v
    dv *= -k                                  # -dt/dx V_j (V_j - V_{j-1})
    v_new += dv
    drho = dv                                 # rho_{j+1} - rho_j
    np.subtract(rho[..., 1:], rho[..., :-1], out=drho[..., :-1])
    drho[..., -1] = (rho[..., -1] if outflow_rho is None
                     else cm._broadcast_boundary(outflow_rho, rho)) - rho[..., -1]
    drho *= inv_rho
    drho *= -k * p.c0_sq_m2_per_s2            # -dt/dx c0^2 (rho_{j+1}-rho_j)/(rho_j+eps)
    v_new += drho
    if q_lc is not None:
        v_new += k * q_lc * (v_lc - v) * inv_rho  # LC term: dt/dx rho_LC V_LC (V_LC - V_j)/(rho_j+eps)

    if clip:
        _clamp(rho_new, 0.0, p.rho_jam_veh_per_m)
    _clamp(v_new, 0.0, p.v0_mps)
    return rho_new, v_new


def _clamp(a: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """In-place clip of a float array (np.clip has a large per-call overhead)."""
    np.maximum(a, lo, out=a)
    np.minimum(a, hi, out=a)
    return a


def reference_step(rho: np.ndarray, v: np.ndarray, dt_s: float, params: CellModelParams = CellModelParams(),
         *, rho_lc: Optional[np.ndarray] = None, v_lc: Optional[np.ndarray] = None,
         signal: Optional[SignalTiming] = None, t_s: float = 0.0,
         inflow_rho=None, inflow_v=None, outflow_rho=None,
         n_substeps: Optional[int] = None, clip: bool = True) -> Tuple[np.ndarray, np.ndarray]:
    """Today's step, driving :func:`_substep` once per sub-step."""
    p = params
    if clip:
        rho, v = cm.clip_state(rho, v, p)
    else:
        rho = np.array(rho, dtype=float)
        v = np.array(v, dtype=float)
        if not (np.isfinite(rho.sum()) and np.isfinite(v.sum())):
            np.nan_to_num(rho, copy=False, nan=0.0)
            np.nan_to_num(v, copy=False, nan=0.0)
        _clamp(v, 0.0, p.v0_mps)
    n = cm.substep_count(dt_s, p, n_substeps)
    h = dt_s / n
    q_lc, v_lc = cm.lane_change_terms(rho_lc, v_lc)
    n_cells = rho.shape[-1]
    for i in range(n):
        red_cell = None
        cap = None
        if signal is not None and signal.is_red(t_s + i * h) and 0 <= signal.stop_line_cell < n_cells:
            red_cell = signal.stop_line_cell
            cap = cm.red_speed_cap_mps(n_cells, red_cell, p)
        rho, v = _substep(rho, v, h, p, q_lc, v_lc, red_cell, cap, inflow_rho, inflow_v, outflow_rho, clip)
    if signal is not None and signal.is_red(t_s + dt_s) and 0 <= signal.stop_line_cell < n_cells:
        v[..., signal.stop_line_cell] = 0.0
    return rho, v
