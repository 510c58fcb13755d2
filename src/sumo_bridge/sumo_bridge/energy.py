"""Road-load traction power of the CAV -- fallback for ``ecolc_controller.road_load``.

The session's summary uses ``ecolc_controller.road_load`` when that package is
importable (the controller and the evaluation then share one vehicle model); this
module has the same names, parameters and physics so that ``sumo_bridge`` also works
alone::

    P(v, a) = 1/2 rho_air C_D A_f v^3 + C_RR m g v + k_m m a v + m g Z v

Traction energy counts the positive part of ``P`` only (no recuperation).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["RoadLoadParams", "traction_power_w", "positive_traction_power_w"]


@dataclass(frozen=True)
class RoadLoadParams:
    """Vehicle constants; defaults equal :class:`~sumo_bridge.scenario.CavEnergy`."""

    mass_kg: float = 1550.0
    rotating_mass_factor: float = 1.1  # k_m
    rolling_resistance: float = 0.008  # C_RR (0.8 %)
    drag_coefficient: float = 0.30  # C_D
    frontal_area_m2: float = 2.3  # A_f
    air_density_kgpm3: float = 1.2041
    gravity_mps2: float = 9.81
    road_grade: float = 0.0


def traction_power_w(speed_mps: float, accel_mps2: float,
                     params: RoadLoadParams = RoadLoadParams()) -> float:
    """Signed traction power at the wheels [W] (negative while braking)."""
    v, a, p = float(speed_mps), float(accel_mps2), params
    aero = 0.5 * p.air_density_kgpm3 * p.drag_coefficient * p.frontal_area_m2 * v ** 3
    rolling = (p.rolling_resistance + p.road_grade) * p.mass_kg * p.gravity_mps2 * v
    inertia = p.rotating_mass_factor * p.mass_kg * a * v
    return aero + rolling + inertia


def positive_traction_power_w(speed_mps: float, accel_mps2: float,
                              params: RoadLoadParams = RoadLoadParams()) -> float:
    """``max(P, 0)`` [W]: the traction power drawn."""
    return max(0.0, traction_power_w(speed_mps, accel_mps2, params))
