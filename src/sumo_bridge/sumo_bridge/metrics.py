"""Per-run CAV metrics over the evaluated segment (pure Python, fed by the session).

Segment: ``[geometry.segment_start_m, geometry.segment_end_m]`` (350 m before the signal
to 350 m after it).  A step whose travelled distance straddles a segment boundary
contributes the fraction of that distance that lies inside.

* Road-load traction energy: ``max(P(v_mid, a), 0) * dt`` per step, with ``a`` the
  step's acceleration and ``v_mid`` the mean of the speeds at both ends of the step
  (exact for the kinetic-energy term).  ``P`` is :mod:`ecolc_model.vehicle`'s, the one
  road-load implementation, with the scenario's vehicle description.
* Energy at equal boundary states: the same traction energy less the change of kinetic
  energy between the CAV's segment entry and exit, ``E - (K(v_exit) - K(v_entry))``
  (:func:`ecolc_model.vehicle.dissipated_energy_j`): what road load and the brakes took
  on the segment.  ``v_entry``/``v_exit`` are the speeds at the segment's ends, ``v^2``
  interpolated linearly in distance within the step that crosses an end (exact under the
  step's constant acceleration, and the same share of the step's kinetic-energy term that
  the energy counts, so the correction removes exactly what the sum charged).
* SUMO's own models on the same samples (:mod:`sumo_bridge.sumo_energy`): MMPEVEM
  battery energy and an HBEFA4 petrol car's fuel, computed once at the end of the run.
* Battery energy: SUMO's ``vehicle.getElectricityConsumption`` (Wh/s during the step)
  times the step length, converted to J; the net value includes recuperation
  (negative steps), ``battery_consumed`` counts the positive steps only.
* Stops: transitions from moving (>= 0.1 m/s) to stopped (< 0.1 m/s) inside the segment.
* Travel time: interpolated crossing times of the segment start and end.
* Minimum gap and time-to-collision: inside the segment, from the CAV's leader sensor;
  TTC only while closing in (``v > v_leader``).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Callable, Dict, List, Optional

from ecolc_model import vehicle

__all__ = ["CavMetrics", "SegmentEnergy", "road_load_model", "road_load_params", "STOP_SPEED_MPS"]

# A stop is a fall below 2 m/s inside the segment (a near-stop behind a queue costs the
# kinetic energy of a stop: at 1.5 m/s only 1 % of the 15 m/s energy is left); it is
# re-armed once the CAV is at 3 m/s again, so crawling in a queue counts once.
STOP_SPEED_MPS = 2.0
STOP_REARM_SPEED_MPS = 3.0
J_PER_WH = 3600.0


def road_load_params(cav_energy) -> vehicle.VehicleParams:
    """The scenario's CAV (``scenario.cav_energy``) as the road-load model's description."""
    return dataclasses.replace(
        vehicle.CAV, mass_kg=cav_energy.mass_kg,
        rotating_mass_factor=cav_energy.rotating_mass_factor,
        rolling_resistance=cav_energy.rolling_resistance,
        drag_coefficient=cav_energy.drag_coefficient,
        frontal_area_m2=cav_energy.frontal_area_m2,
        air_density_kgpm3=cav_energy.air_density_kgpm3)


def road_load_model(cav_energy) -> tuple:
    """``(power_fn(v, a) -> W, model_name)`` for the scenario's CAV."""
    params = road_load_params(cav_energy)

    def power_fn(speed_mps: float, accel_mps2: float) -> float:
        return float(vehicle.positive_traction_power_w(speed_mps, accel_mps2, params))

    return power_fn, "ecolc_model.vehicle"


class SegmentEnergy:
    """Road-load energy of every vehicle on the segment while the CAV is on it.

    Followers pay for the CAV's style: between the CAV's segment entry and exit, each
    step of each vehicle inside the segment adds ``max(P(v_mid, a), 0) dt`` (the same
    vehicle description for all, so the number measures driving, not the fleet) and
    the distance it covered there; ``intensity`` = energy / distance [J/m] does not
    grow with the window's length.
    """

    def __init__(self, segment_start_m: float, segment_end_m: float,
                 power_fn: Callable[[float, float], float]) -> None:
        self.start_m, self.end_m = segment_start_m, segment_end_m
        self._power = power_fn
        self._prev: Dict[str, tuple] = {}
        self.energy_J = 0.0
        self.distance_m = 0.0

    def observe(self, time_s: float, vehicles, active: bool) -> None:
        """``vehicles``: (id, position, speed, accel) after a step; ``active``: CAV inside."""
        prev, now = self._prev, {}
        for vid, x, v, a in vehicles:
            now[vid] = (time_s, x, v)
            p = prev.get(vid)
            if not active or p is None:
                continue
            t0, x0, v0 = p
            w = _inside_fraction(x0, x, self.start_m, self.end_m)
            if w > 0.0:
                self.energy_J += w * self._power(0.5 * (v0 + v), a) * (time_s - t0)
                self.distance_m += w * max(x - x0, 0.0)
        self._prev = now

    def as_dict(self) -> Dict[str, Any]:
        return {"energy_all_road_load_J": self.energy_J,
                "distance_all_m": self.distance_m,
                "energy_all_road_load_J_per_m": (self.energy_J / self.distance_m
                                                 if self.distance_m > 0 else None)}


def _boundary_speed(x0: float, v0: float, x1: float, v1: float, boundary_m: float) -> float:
    """Speed where a step from ``(x0, v0)`` to ``(x1, v1)`` crosses ``boundary_m``:
    ``v^2`` linear in distance (constant acceleration over the step)."""
    f = (boundary_m - x0) / (x1 - x0)
    return math.sqrt(max(0.0, v0 * v0 + f * (v1 * v1 - v0 * v0)))


def _inside_fraction(x0: float, x1: float, lo: float, hi: float) -> float:
    if x1 - x0 <= 1e-9:
        return 1.0 if lo <= x1 <= hi else 0.0
    overlap = min(x1, hi) - max(x0, lo)
    return max(0.0, overlap) / (x1 - x0)


class CavMetrics:
    """Accumulates the CAV's metrics step by step."""

    def __init__(self, segment_start_m: float, segment_end_m: float, step_s: float,
                 power_fn: Callable[[float, float], float],
                 vehicle_params: vehicle.VehicleParams = vehicle.CAV) -> None:
        self.start_m = segment_start_m
        self.end_m = segment_end_m
        self.step_s = step_s
        self._power = power_fn
        self.vehicle_params = vehicle_params  # the mass of the kinetic-energy correction
        self.entry_speed_mps: Optional[float] = None
        self.exit_speed_mps: Optional[float] = None
        self._prev: Optional[tuple] = None  # (t, x, v)
        self.energy_road_load_J = 0.0
        self.energy_battery_J = 0.0
        self.energy_battery_consumed_J = 0.0
        self.entry_s: Optional[float] = None
        self.exit_s: Optional[float] = None
        self.stops = 0
        self._stopped = False
        self._moved = False
        self.min_gap_m = math.inf
        self.min_speed_mps = math.inf
        self.min_ttc_s = math.inf
        self.samples_in_segment = 0
        # (t, v_mid, a, dt, weight) of every step inside the segment, for SUMO's models
        self.profile: List[tuple] = []

    def observe(self, time_s: float, position_m: float, speed_mps: float, accel_mps2: float,
                electricity_Wh_per_s: float, has_leader: bool, gap_m: float,
                leader_speed_mps: float) -> None:
        """One CAV sample taken after a simulation step."""
        x, v = position_m, speed_mps
        if self._prev is None:
            if x >= self.start_m and self.entry_s is None and x <= self.end_m:
                self.entry_s = time_s
                self.entry_speed_mps = v
        else:
            t0, x0, v0 = self._prev
            w = _inside_fraction(x0, x, self.start_m, self.end_m)
            if w > 0.0:
                dt = time_s - t0
                self.energy_road_load_J += w * self._power(0.5 * (v0 + v), accel_mps2) * dt
                self.profile.append((t0, 0.5 * (v0 + v), accel_mps2, dt, w))
                e_batt = w * electricity_Wh_per_s * dt * J_PER_WH
                self.energy_battery_J += e_batt
                self.energy_battery_consumed_J += max(0.0, e_batt)
            if self.entry_s is None and x0 < self.start_m <= x:
                self.entry_s = t0 + (self.start_m - x0) / (x - x0) * (time_s - t0)
                self.entry_speed_mps = _boundary_speed(x0, v0, x, v, self.start_m)
            if self.exit_s is None and x0 < self.end_m <= x:
                self.exit_s = t0 + (self.end_m - x0) / (x - x0) * (time_s - t0)
                self.exit_speed_mps = _boundary_speed(x0, v0, x, v, self.end_m)
        inside = self.start_m <= x <= self.end_m
        if v >= STOP_REARM_SPEED_MPS:
            self._moved = True
            self._stopped = False
        elif v < STOP_SPEED_MPS and self._moved and not self._stopped:
            self._stopped = True
            if inside:
                self.stops += 1
        if inside:
            self.samples_in_segment += 1
            self.min_speed_mps = min(self.min_speed_mps, v)
            if has_leader:
                self.min_gap_m = min(self.min_gap_m, gap_m)
                closing = v - leader_speed_mps
                if closing > 1e-6:
                    self.min_ttc_s = min(self.min_ttc_s, gap_m / closing)
        self._prev = (time_s, x, v)

    @property
    def completed(self) -> bool:
        return self.entry_s is not None and self.exit_s is not None

    def sumo_model_energy(self) -> Dict[str, Any]:
        """SUMO's MMPEVEM energy [J] and HBEFA4 petrol fuel [g] on the segment samples."""
        from .sumo_energy import cycle_totals

        t, v, a, dt, w = (list(c) for c in zip(*self.profile)) if self.profile else ([],) * 5
        return cycle_totals(t, v, a, dt, w)

    def boundary_energy(self) -> Dict[str, Any]:
        """Entry and exit speeds, the kinetic-energy change between them and the road-load
        energy at equal boundary states (None until the CAV has left the segment)."""
        v0, v1 = self.entry_speed_mps, self.exit_speed_mps
        done = self.completed and v0 is not None and v1 is not None
        p = self.vehicle_params
        return {
            "v_entry_mps": v0,
            "v_exit_mps": v1 if done else None,
            "segment_kinetic_energy_change_J": (vehicle.kinetic_energy_j(v1, p)
                                                - vehicle.kinetic_energy_j(v0, p)) if done else None,
            "energy_road_load_dissipated_J": (vehicle.dissipated_energy_j(
                self.energy_road_load_J, v0, v1, p) if done else None),
        }

    def as_dict(self) -> Dict[str, Any]:
        fin = lambda x: None if (x is None or not math.isfinite(x)) else x  # noqa: E731
        ratio = (self.energy_battery_consumed_J / self.energy_road_load_J
                 if self.energy_road_load_J > 0 else None)
        return {
            "segment_m": [self.start_m, self.end_m],
            "segment_completed": self.completed,
            "energy_road_load_J": self.energy_road_load_J,
            "energy_battery_J": self.energy_battery_J,
            "energy_battery_consumed_J": self.energy_battery_consumed_J,
            "battery_consumed_to_road_load_ratio": ratio,
            "segment_entry_s": self.entry_s,
            "segment_exit_s": self.exit_s,
            "travel_time_s": (self.exit_s - self.entry_s) if self.completed else None,
            "stops": self.stops,
            "stop_speed_mps": STOP_SPEED_MPS,
            "min_speed_mps": fin(self.min_speed_mps),
            "min_gap_m": fin(self.min_gap_m),
            "min_ttc_s": fin(self.min_ttc_s),
            **self.boundary_energy(),
        }
