"""Queue-aware arrival: when the queue in front of the CAV will have cleared the stop
line (no rclpy import).

SPaT says when the green starts; the CAV can only pass once every vehicle in front of
it in its lane has.  From the estimated cell densities (the prediction's first step) the
vehicles between the CAV and the line are counted, ``N = sum_i rho_i dx_i``; standing,
they form a queue of length ``L = N / rho_jam`` ending at the CAV's front.  The cell
model's fundamental diagram (eqVe: free flow at v0 up to rho_c, then
``q = c (rho_jam - rho)``) gives the discharge: the wave that starts the queue moving
runs upstream at ``c`` (10.14 m/s), so the vehicle ``L`` before the line starts at
``t_g + L / c``, and then covers ``L`` accelerating at ``a_q`` up to ``v0``::

    t_clear = t_g + L / c + T(L),   T(L) = sqrt(2 L / a_q)            if L <= v0^2 / (2 a_q)
                                         = L / v0 + v0 / (2 a_q)      otherwise

This is the moment the CAV, at the queue's tail, can reach the line; the arrival target
aims there instead of at green onset (SUMO's GLOSA device does the same with a
detector, option ``use-queue``; here it comes from V2V alone).  With a_q = 2.6 m/s^2
(the paper's HV acceleration) a queue of 6 vehicles (46 m) clears 10.5 s after green.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from ecolc_model.params import CellModelParams

__all__ = ["QueueParams", "LaneDensity", "vehicles_between", "queue_clear_time_s"]


@dataclass(frozen=True)
class QueueParams:
    rho_jam_veh_per_m: float = CellModelParams().rho_jam_veh_per_m  # eqVe
    wave_speed_mps: float = CellModelParams().c_mps  # c of eqVe: the discharge wave
    free_speed_mps: float = CellModelParams().v0_mps  # v0
    discharge_accel_mps2: float = 2.6  # a_q, the paper's HV acceleration


@dataclass(frozen=True)
class LaneDensity:
    """Estimated density of one lane's cells [veh/m] (cell i spans origin + i dx)."""

    origin_m: float
    cell_length_m: float
    density_veh_per_m: np.ndarray


def vehicles_between(lane: Optional[LaneDensity], from_m: float, to_m: float) -> float:
    """N = sum of density x covered length over the cells between ``from_m`` and
    ``to_m`` (partial cells pro rata); 0 without a density or a finite interval."""
    if lane is None or not (math.isfinite(from_m) and math.isfinite(to_m)) or to_m <= from_m:
        return 0.0
    rho = np.asarray(lane.density_veh_per_m, dtype=float)
    lo = lane.origin_m + lane.cell_length_m * np.arange(rho.size)
    overlap = np.clip(np.minimum(lo + lane.cell_length_m, to_m) - np.maximum(lo, from_m), 0.0, None)
    rho = np.where(np.isfinite(rho), np.maximum(rho, 0.0), 0.0)
    return float(np.dot(rho, overlap))


def queue_clear_time_s(green_start_s: float, vehicles_ahead: float,
                       p: QueueParams = QueueParams()) -> float:
    """t_clear of the module docstring: when the CAV behind ``vehicles_ahead`` standing
    vehicles can reach the line, the green starting at ``green_start_s``."""
    n = max(vehicles_ahead, 0.0) if math.isfinite(vehicles_ahead) else 0.0
    if n <= 0.0:
        return green_start_s
    length = n / p.rho_jam_veh_per_m
    a, v0 = p.discharge_accel_mps2, p.free_speed_mps
    if length <= v0 * v0 / (2.0 * a):
        travel = math.sqrt(2.0 * length / a)
    else:
        travel = length / v0 + v0 / (2.0 * a)
    return green_start_s + length / p.wave_speed_mps + travel
