"""Compiled sub-steps of the modified PW cell model: the one implementation of
eqs. (eqmodifyrho), (eqmodifyv) and (eqVe) that :func:`ecolc_model.cell_model.step` runs.

The kernel is compiled by numba (``cache=True``: the machine code is written to disk
on the first import, ``tools/setup.sh`` does that import, so a vehicle process loads
it and never compiles at run time; numba's wheels carry their own LLVM, no compiler is
needed). It works on rows: any leading dimensions of the state (lanes, UKF sigma
points) are flattened into rows of ``n_cells`` cells, and it runs all sub-steps of one
model step in one call.

Bit-identical to the former numpy formulation: every element sees the same IEEE
operations in the same order (no fused multiply-add, numba's default ``fastmath=False``),
e.g. the receiving limit is ``(rho_jam - rho) * (1/k)``, not a division by ``k``, and
the LC speed term is ``((k q_LC) (V_LC - V)) * (1 / (rho + eps))``. The test
``tests/unit/test_cell_kernel.py`` compares it bit for bit with that formulation
(``tests/helpers/cell_model_reference.py``, kept there as the reference only).

Per cell ``j`` of a row, one sub-step of length ``h`` (``k = h / dx``), in this order:

* red: ``V_stop = 0``; upstream ghost ``(rho_in, V_in)`` (given, or cell 0's);
* eq. (eqmodifyrho): ``f_j = rho_j V_j``, inflow ``f_{j-1}`` (``rho_in V_in`` at j = 0),
  with the receiving limit ``min(inflow_j, (rho_jam - rho_j) / k)`` which is also the
  sending cell's outflow (0 into a cell past its lane's end); ``rho_j' = rho_j + k (in_j - out_j)
  [+ k q_LC,j]``;
* eq. (eqVe): ``V_e = max(0, min(v0, c rho_jam / max(rho, rho_c) - c))``, capped while red
  and before a lane's end;
* eq. (eqmodifyv): ``V_j' = V_e h/tau + V_j (1 - h/tau) - k V_j (V_j - V_{j-1})
  - k c0^2 (rho_{j+1} - rho_j) / (rho_j + eps) [+ k q_LC (V_LC - V_j) / (rho_j + eps)]``,
  the convective difference zero just beyond a red stop line;
* bounds: ``rho`` in [0, rho_jam] (``clip``), ``V`` in [0, v0].
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def _maximum(a: float, b: float) -> float:
    """np.maximum of two floats (NaN propagates; a tie returns ``a``)."""
    return a if (a >= b or a != a) else b


@njit(cache=True, inline="always")
def _minimum(a: float, b: float) -> float:
    """np.minimum of two floats (NaN propagates; a tie returns ``a``)."""
    return a if (a <= b or a != a) else b


@njit(cache=True, inline="always")
def equilibrium_speed(rho: float, v0_mps: float, rho_c: float, c_rho_jam: float,
                      c_mps: float) -> float:
    """V_e(rho) [m/s], eq. (eqVe): ``max(0, min(v0, c rho_jam / max(rho, rho_c) - c))``
    (the two branches meet at rho_c; 0 at and beyond jam density)."""
    ve = c_rho_jam / _maximum(rho, rho_c)
    ve -= c_mps
    return _maximum(_minimum(ve, v0_mps), 0.0)


@njit(cache=True)
def equilibrium_speeds(rho, out, v0_mps, rho_c, c_rho_jam, c_mps):
    """:func:`equilibrium_speed` of every element of the flat array ``rho`` into ``out``."""
    for i in range(rho.shape[0]):
        out[i] = equilibrium_speed(rho[i], v0_mps, rho_c, c_rho_jam, c_mps)


@njit(cache=True)
def advance_rows(rho, v, h_s, n_substeps, red_at_substep, red_cell, speed_cap,
                 q_lc, v_lc, has_lc, inflow_rho, inflow_v, has_inflow_rho, has_inflow_v,
                 outflow_rho, has_outflow, clip, flux_limiter, constants,
                 closed, end_cap, has_closed):
    """``n_substeps`` sub-steps of ``h_s`` on ``rho``, ``v`` (rows x cells, in place).

    The inputs are first made valid: NaN -> 0, speeds into [0, v0], densities into
    [0, rho_jam] (``clip``; without it an infinite density becomes the largest float,
    as ``np.nan_to_num`` does). ``red_at_substep[i]``: the signal is red during sub-step
    i (then ``red_cell`` is the stop-line cell and ``speed_cap`` the V_e cap per cell).
    ``q_lc`` = rho_LC V_LC and ``v_lc`` per row and cell (used when ``has_lc``); the
    boundary values are per row (used when their ``has_`` flag is set). ``constants``:
    (dx, v0, rho_jam, rho_c, c rho_jam, c, tau, c0^2, eps) of the model's parameters.
    With ``has_closed``, ``closed[r, j]`` marks a cell past its lane's end (its receiving
    capacity is 0: no inflow, so the sending cell keeps its vehicles) and ``end_cap[r, j]``
    caps V_e before the lane's end (per row and cell); where it is 0 (the lane's last open
    cell) the speed is 0, as in a red stop-line cell.
    """
    dx_m, v0_mps, rho_jam, rho_c, c_rho_jam = constants[0], constants[1], constants[2], constants[3], constants[4]
    c_mps, tau_s, c0_sq, eps = constants[5], constants[6], constants[7], constants[8]
    n_rows, n_cells = rho.shape
    big = np.finfo(np.float64).max
    for r in range(n_rows):
        for j in range(n_cells):
            x = rho[r, j]
            if x != x:
                x = 0.0
            if clip:
                x = _minimum(_maximum(x, 0.0), rho_jam)
            elif x > big:
                x = big
            elif x < -big:
                x = -big
            rho[r, j] = x
            u = v[r, j]
            v[r, j] = 0.0 if u != u else _minimum(_maximum(u, 0.0), v0_mps)
    k = h_s / dx_m
    inv_k = 1.0 / k
    relax = h_s / tau_s
    keep = 1.0 - relax
    neg_k = -k
    neg_k_c0 = -k * c0_sq
    flux = np.empty(n_cells)
    vv = np.empty(n_cells)
    rho_new = np.empty(n_cells)
    for i in range(n_substeps):
        red = red_at_substep[i]
        for r in range(n_rows):
            for j in range(n_cells):
                vv[j] = v[r, j]
            if red:
                vv[red_cell] = 0.0
            rho_in = inflow_rho[r] if has_inflow_rho else rho[r, 0]
            v_in = inflow_v[r] if has_inflow_v else vv[0]
            # ---- eq. (eqmodifyrho)
            for j in range(n_cells):
                flux[j] = rho[r, j] * vv[j]
            for j in range(n_cells):
                inflow = rho_in * v_in if j == 0 else flux[j - 1]
                if flux_limiter:
                    room = rho_jam - rho[r, j]
                    if not clip:
                        room = _maximum(room, 0.0)
                    room *= inv_k
                    inflow = _minimum(inflow, room)
                if has_closed and closed[r, j]:
                    inflow = 0.0
                rho_new[j] = inflow
            if flux_limiter:
                for j in range(n_cells - 1):
                    flux[j] = rho_new[j + 1]
            elif has_closed:
                for j in range(n_cells - 1):
                    if closed[r, j + 1]:
                        flux[j] = 0.0
            for j in range(n_cells):
                net = (rho_new[j] - flux[j]) * k + rho[r, j]
                if has_lc:
                    net += k * q_lc[r, j]
                rho_new[j] = net
            # ---- eq. (eqmodifyv), with eq. (eqVe)
            for j in range(n_cells):
                rj = rho[r, j]
                inv_rho = 1.0 / ((rj if clip else _maximum(rj, 0.0)) + eps)
                ve = equilibrium_speed(rj, v0_mps, rho_c, c_rho_jam, c_mps)
                if red:
                    ve = _minimum(ve, speed_cap[j])
                if has_closed:
                    ve = _minimum(ve, end_cap[r, j])
                vj = vv[j]
                v_new = ve * relax + vj * keep
                if j == 0:
                    dv = vj - v_in
                elif red and j == red_cell + 1:
                    dv = 0.0
                else:
                    dv = vj - vv[j - 1]
                v_new += dv * vj * neg_k
                if j + 1 < n_cells:
                    drho = rho[r, j + 1] - rj
                else:
                    drho = (outflow_rho[r] if has_outflow else rj) - rj
                v_new += drho * inv_rho * neg_k_c0
                if has_lc:
                    v_new += k * q_lc[r, j] * (v_lc[r, j] - vj) * inv_rho
                if has_closed and end_cap[r, j] <= 0.0:
                    v_new = 0.0                # a lane's last open cell: stopped, as at a red stop line
                v[r, j] = _minimum(_maximum(v_new, 0.0), v0_mps)
            for j in range(n_cells):
                if clip:
                    rho[r, j] = _minimum(_maximum(rho_new[j], 0.0), rho_jam)
                else:
                    rho[r, j] = rho_new[j]
