"""Cell grid helpers: which cell a position falls in, and linear interpolation of
cell values at a position (the interpolation of eqs. (eqvmeasure), (eqrhomeasure)).

Cell ``j`` covers ``[origin + j dx, origin + (j+1) dx)``. Cell values are taken to
sit at the cell centres (``offset = 0.5``): a vehicle in the middle of a cell sees
that cell's value alone, one on a boundary sees the mean of the two cells. The
paper writes ``lambda = d/dx - j`` with ``j`` the last cell passed, which places the
values on the upstream cell edges (``offset = 0.0``); both are supported, the
centre convention is the default because it is unbiased for a vehicle anywhere in
a homogeneous cell.
"""

from __future__ import annotations

from typing import Tuple

import numpy as np


def cell_index(position_m, origin_m: float, cell_length_m: float) -> np.ndarray:
    """Index of the cell containing each position (may be < 0 or >= n_cells)."""
    return np.floor((np.asarray(position_m, dtype=float) - origin_m) / cell_length_m).astype(np.int64)


def interp_weights(position_m, origin_m: float, cell_length_m: float, n_cells: int,
                   offset: float = 0.5) -> Tuple[np.ndarray, np.ndarray]:
    """``(j, lam)`` such that the value at the position is ``(1-lam) f[j] + lam f[j+1]``.

    ``j`` is clipped to ``[0, n_cells-2]`` and ``lam`` to ``[0, 1]``, so positions
    before the first / after the last cell centre take the end cell's value.
    """
    if n_cells < 2:
        raise ValueError("interpolation needs at least two cells")
    u = (np.asarray(position_m, dtype=float) - origin_m) / cell_length_m - offset
    j = np.minimum(np.maximum(np.floor(u).astype(np.int64), 0), n_cells - 2)
    lam = np.minimum(np.maximum(u - j, 0.0), 1.0)      # (np.clip is slower on small arrays)
    return j, lam


def interp_field(field: np.ndarray, lane, position_m, origin_m: float, cell_length_m: float,
                 offset: float = 0.5) -> np.ndarray:
    """Cell field ``(n_lanes, n_cells)`` interpolated at (lane, position) pairs."""
    lane = np.asarray(lane, dtype=np.int64)
    j, lam = interp_weights(position_m, origin_m, cell_length_m, field.shape[-1], offset)
    return (1.0 - lam) * field[lane, j] + lam * field[lane, j + 1]
