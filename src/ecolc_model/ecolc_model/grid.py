"""The cell grid: :class:`CellGrid` (where the cells are), which cell a position falls in,
and linear interpolation of cell values at a position (the interpolation of eqs.
(eqvmeasure), (eqrhomeasure)).

Cell ``j`` covers ``[origin + j dx, origin + (j+1) dx)``. Cell values are taken to
sit at the cell centres (``offset = 0.5``): a vehicle in the middle of a cell sees
that cell's value alone, one on a boundary sees the mean of the two cells. The
paper writes ``lambda = d/dx - j`` with ``j`` the last cell passed, which places the
values on the upstream cell edges (``offset = 0.0``); both are supported, the
centre convention is the default because it is unbiased for a vehicle anywhere in
a homogeneous cell.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Tuple

import numpy as np
from numba import njit


@dataclass(frozen=True)
class CellGrid:
    """Where the cells are: ``n_lanes`` x ``n_cells`` of ``cell_length_m`` from ``origin_m``
    (the upstream edge of cell 0, metres along the corridor). The one grid type of the
    estimator, its filters and measurement rows, and the estimate the predictor reads."""

    n_lanes: int
    n_cells: int
    cell_length_m: float
    origin_m: float = 0.0

    @property
    def end_m(self) -> float:
        """The downstream edge of the last cell."""
        return self.origin_m + self.n_cells * self.cell_length_m

    @staticmethod
    def covering(n_lanes: int, length_m: float, cell_length_m: float, origin_m: float = 0.0) -> "CellGrid":
        """The grid of ``n_lanes`` lanes whose cells cover ``length_m`` from ``origin_m``
        (``ceil(length / dx)`` cells; the last may reach past the end)."""
        return CellGrid(int(n_lanes), int(math.ceil(length_m / cell_length_m - 1e-9)), float(cell_length_m),
                        float(origin_m))


def cell_index(position_m, origin_m: float, cell_length_m: float) -> np.ndarray:
    """Index of the cell containing each position (may be < 0 or >= n_cells)."""
    return np.floor((np.asarray(position_m, dtype=float) - origin_m) / cell_length_m).astype(np.int64)


@njit(cache=True, inline="always")
def cell_weight(position_m: float, origin_m: float, cell_length_m: float, n_cells: int,
                offset: float):
    """``(j, lam)`` of one position (see :func:`interp_weights`): the one implementation."""
    u = (position_m - origin_m) / cell_length_m - offset
    j = min(max(np.int64(np.floor(u)), 0), n_cells - 2)
    lam = u - j
    lam = 1.0 if lam > 1.0 else (0.0 if lam < 0.0 else lam)
    return j, lam


@njit(cache=True, inline="always")
def value_at(field, lane: int, position_m: float, origin_m: float, cell_length_m: float,
             offset: float) -> float:
    """The cell field ``(n_lanes, n_cells)`` interpolated at one (lane, position)."""
    j, lam = cell_weight(position_m, origin_m, cell_length_m, field.shape[1], offset)
    return (1.0 - lam) * field[lane, j] + lam * field[lane, j + 1]


@njit(cache=True)
def _weights(pos, origin_m, cell_length_m, n_cells, offset, j_out, lam_out):
    for i in range(pos.shape[0]):
        j_out[i], lam_out[i] = cell_weight(pos[i], origin_m, cell_length_m, n_cells, offset)


@njit(cache=True)
def _values(field, lane, pos, origin_m, cell_length_m, offset, out):
    for i in range(pos.shape[0]):
        out[i] = value_at(field, lane[i], pos[i], origin_m, cell_length_m, offset)


def interp_weights(position_m, origin_m: float, cell_length_m: float, n_cells: int,
                   offset: float = 0.5) -> Tuple[np.ndarray, np.ndarray]:
    """``(j, lam)`` such that the value at the position is ``(1-lam) f[j] + lam f[j+1]``.

    ``j`` is clipped to ``[0, n_cells-2]`` and ``lam`` to ``[0, 1]``, so positions
    before the first / after the last cell centre take the end cell's value.
    """
    if n_cells < 2:
        raise ValueError("interpolation needs at least two cells")
    pos = np.asarray(position_m, dtype=float)
    flat = np.ascontiguousarray(pos).reshape(-1)
    j = np.empty(flat.shape[0], np.int64)
    lam = np.empty(flat.shape[0])
    _weights(flat, float(origin_m), float(cell_length_m), int(n_cells), float(offset), j, lam)
    return j.reshape(pos.shape), lam.reshape(pos.shape)


def interp_field(field: np.ndarray, lane, position_m, origin_m: float, cell_length_m: float,
                 offset: float = 0.5) -> np.ndarray:
    """Cell field ``(n_lanes, n_cells)`` interpolated at (lane, position) pairs."""
    pos = np.asarray(position_m, dtype=float)
    if field.shape[-1] < 2:
        raise ValueError("interpolation needs at least two cells")
    lane = np.broadcast_to(np.asarray(lane, dtype=np.int64), pos.shape)
    if lane.size and (lane.min() < 0 or lane.max() >= field.shape[0]):
        n_lanes = field.shape[0]
        if lane.min() < -n_lanes or lane.max() >= n_lanes:
            raise IndexError("lane index out of range")
        lane = np.where(lane < 0, lane + n_lanes, lane)      # numpy's indexing from the end
    out = np.empty(pos.shape)
    _values(np.ascontiguousarray(field, dtype=float), np.ascontiguousarray(lane).reshape(-1),
            np.ascontiguousarray(pos).reshape(-1), float(origin_m), float(cell_length_m),
            float(offset), out.reshape(-1))
    return out
