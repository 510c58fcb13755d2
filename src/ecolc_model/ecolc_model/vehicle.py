"""The CAV's vehicle description and its road-load power (no rclpy import).

One description of the car, read by the controller (``MpcParams``), the bridge's energy
metering (``sumo_bridge.metrics``) and the scenario (``sumo_bridge.scenario.CavEnergy``,
which hands it to SUMO's battery device).

The paper's objective (eqobjective, eqobjective2) sums the power needed to overcome air
resistance, rolling resistance, grade and to accelerate the vehicle::

    P(v, a) = 1/2 rho_air C_D A_f v^3  +  C_RR m g v  +  k_m m a v  +  m g Z v

(the paper's aero term ``0.5 rho C_D a v^3`` is read with ``A_f``, the frontal area, in
place of ``a``; ``C_RR = 0.8 %`` is 0.008).  This module is the one implementation of
that equation.  The MPC uses the signed power (paper objective) or its positive part
(traction objective); the evaluation's road-load energy is the positive part only (no
recuperation): ``E = sum_k max(P(v_k, a_k), 0) * dt_k``.

The kinetic energy the acceleration term charges is ``K(v) = 1/2 k_m m v^2`` (the
power ``k_m m a v`` is its time derivative), so the energy *dissipated* on a stretch
of road, ``E - (K(v_exit) - K(v_entry))``, no longer depends on the speeds the car
carries across the stretch's ends; :func:`dissipated_energy_j` is the one
implementation of that correction (docs/method.md, "Energy at equal boundary states").

Defaults: m = 1550 kg, k_m = 1.1, C_RR = 0.008, a_max = 2.6 m/s^2, b = 4.5 m/s^2 (paper,
table ``tableparams`` and the text after eqobjective2); C_D = 0.30 and A_f = 2.3 m^2 are
our choice (a compact electric car, C_D A_f = 0.69 m^2); rho_air = 1.2041 kg/m^3 (dry
air at 20 degC, the paper's "~1.2"), g = 9.81 m/s^2, grade Z = 0 (flat corridor).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Union

import numpy as np

ArrayLike = Union[float, np.ndarray]

__all__ = ["VehicleParams", "CAV", "traction_power_w", "positive_traction_power_w",
           "traction_energy_j", "kinetic_energy_j", "dissipated_energy_j", "JOULES_PER_KWH"]

JOULES_PER_KWH = 3.6e6


@dataclass(frozen=True)
class VehicleParams:
    """Mass, resistance coefficients and limits of the CAV (eqobjective2, eqaccbound)."""

    mass_kg: float = 1550.0  # m_t
    rotating_mass_factor: float = 1.1  # k_m
    rolling_resistance: float = 0.008  # C_RR (0.8 %)
    drag_coefficient: float = 0.30  # C_D (our choice)
    frontal_area_m2: float = 2.3  # A_f (our choice)
    air_density_kgpm3: float = 1.2041  # rho_air
    gravity_mps2: float = 9.81  # g
    road_grade: float = 0.0  # Z, rise over run (0.01 = 1 %)
    accel_max_mps2: float = 2.6  # a_max
    decel_max_mps2: float = 4.5  # b (a_min = -b)

    @property
    def aero_coeff_w_per_m3s3(self) -> float:
        """``1/2 rho_air C_D A_f``: aerodynamic power = this * v^3 [W]."""
        return 0.5 * self.air_density_kgpm3 * self.drag_coefficient * self.frontal_area_m2

    @property
    def rolling_grade_coeff_n(self) -> float:
        """``(C_RR + Z) m g``: rolling + grade power = this * v [W]."""
        return (self.rolling_resistance + self.road_grade) * self.mass_kg * self.gravity_mps2

    @property
    def inertia_kg(self) -> float:
        """``k_m m``: acceleration power = this * a * v [W]."""
        return self.rotating_mass_factor * self.mass_kg


#: The CAV of the shipped scenario.
CAV = VehicleParams()


def traction_power_w(speed_mps: ArrayLike, accel_mps2: ArrayLike,
                     params: VehicleParams = CAV) -> ArrayLike:
    """Signed road-load traction power [W] (eqobjective2, the P terms).

    ``0.5 rho C_D A_f v^3 + C_RR m g v + k_m m a v + m g Z v``; negative while braking.
    Works element-wise on arrays.
    """
    v = np.asarray(speed_mps, dtype=float)
    a = np.asarray(accel_mps2, dtype=float)
    p = (params.aero_coeff_w_per_m3s3 * v ** 3
         + params.rolling_grade_coeff_n * v
         + params.inertia_kg * a * v)
    return p if p.ndim else float(p)


def positive_traction_power_w(speed_mps: ArrayLike, accel_mps2: ArrayLike,
                              params: VehicleParams = CAV) -> ArrayLike:
    """``max(P, 0)`` [W]: the traction power drawn, braking energy not recovered."""
    p = np.maximum(traction_power_w(speed_mps, accel_mps2, params), 0.0)
    return p if np.ndim(p) else float(p)


def traction_energy_j(speed_mps: np.ndarray, accel_mps2: np.ndarray, dt_s: ArrayLike,
                      params: VehicleParams = CAV, positive_only: bool = True) -> float:
    """Traction energy [J] of a sampled trajectory: ``sum_k P(v_k, a_k) * dt_k``.

    Sample ``k`` holds speed and acceleration over its interval ``dt_k`` (scalar or one
    per sample; left rectangle rule, matching a simulator that applies a_k over the step).
    With ``positive_only`` (the evaluation's CAV energy) only the positive part of the
    power counts; otherwise the signed power is integrated.
    """
    v = np.asarray(speed_mps, dtype=float).ravel()
    a = np.asarray(accel_mps2, dtype=float).ravel()
    if v.shape != a.shape:
        raise ValueError(f"speed and accel differ in length: {v.size} != {a.size}")
    dt = np.broadcast_to(np.asarray(dt_s, dtype=float), v.shape)
    p = traction_power_w(v, a, params)
    if positive_only:
        p = np.maximum(p, 0.0)
    return float(np.sum(np.asarray(p) * dt))


def kinetic_energy_j(speed_mps: ArrayLike, params: VehicleParams = CAV) -> ArrayLike:
    """``1/2 k_m m v^2`` [J]: the kinetic energy (rotating parts included) whose rate of
    change is the acceleration term ``k_m m a v`` of :func:`traction_power_w`."""
    v = np.asarray(speed_mps, dtype=float)
    k = 0.5 * params.inertia_kg * v ** 2
    return k if k.ndim else float(k)


def dissipated_energy_j(traction_j: float, entry_speed_mps: float, exit_speed_mps: float,
                        params: VehicleParams = CAV) -> float:
    """Traction energy at equal boundary states [J]:
    ``E - (K(v_exit) - K(v_entry))`` with ``K`` of :func:`kinetic_energy_j`.

    For the positive-only traction energy ``E = sum max(P, 0) dt`` this is what road
    load (aero + rolling + grade) and the brakes took on the stretch: ``E = W_road +
    Delta K + W_brake`` with ``W_brake = sum max(-P, 0) dt``, so a run that only leaves
    faster differs by its extra road load, and one that brakes and re-accelerates pays
    its braking.  With the signed traction energy it is ``W_road`` alone.
    """
    return float(traction_j) - (kinetic_energy_j(exit_speed_mps, params)
                                - kinetic_energy_j(entry_speed_mps, params))
