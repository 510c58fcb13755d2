"""Seeded random demand: which vehicles depart when, in which lane, of which type.

Per lane ``l`` (SUMO index), ``n_l = round(volume_l * window_s / 3600)`` vehicles depart
at independent uniform random times in ``[0, window_s)`` (paper, Demand: "a certain
number of vehicles depart over 50 seconds").  Each vehicle is

* ``slow`` with probability ``slow_share[l]`` (slow vehicles are human driven, never
  connected), otherwise
* connected (``cv``) with probability ``p_l = min(1, mpr / (1 - slow_share[l]))``, so
  that the expected share of connected vehicles in the lane is ``mpr`` (when
  ``mpr > 1 - slow_share[l]`` the lane's share saturates at ``1 - slow_share[l]``),
  otherwise
* a human-driven ``hv``.

The controlled CAV is chosen by :class:`~sumo_bridge.scenario.ControlledCav` (rule
``last_connected``); it counts as connected.

Random streams: one independent numpy ``Generator`` per (seed, lane, purpose), so the
departure times do not change when only the MPR or the slow share changes (paired
comparisons across MPRs use the same departures).  Identical seed -> identical demand.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import List, Tuple

import numpy as np

from .corridor_layout import RAMP_ROUTE_ID, ROUTE_ID

__all__ = ["PlannedVehicle", "draw_vehicles", "connected_probability", "DemandError"]

_PURPOSE_DEPART = 0
_PURPOSE_SLOW = 1
_PURPOSE_CONNECTED = 2
#: the on-ramp's random streams (a lane index no corridor has)
_RAMP_STREAM = 1000


class DemandError(ValueError):
    """The demand cannot be realised (e.g. no vehicle in the CAV's lane)."""


@dataclass(frozen=True)
class PlannedVehicle:
    """One generated vehicle (``vtype`` in ``hv``, ``cv``, ``slow``, ``cav``)."""

    vehicle_id: str
    vtype: str
    lane: int
    depart_s: float
    connected: bool
    route: str = ROUTE_ID       # or RAMP_ROUTE_ID: a vehicle of the on-ramp


def connected_probability(mpr: float, slow_share: float) -> float:
    """Probability that a non-slow vehicle is connected so the lane's share is ``mpr``."""
    if slow_share >= 1.0:
        return 0.0
    return float(min(1.0, mpr / (1.0 - slow_share)))


def _lane_rng(seed: int, lane: int, purpose: int) -> np.random.Generator:
    return np.random.default_rng([int(seed), int(lane), int(purpose)])


def _lane_vehicles(scenario, lane: int) -> List[PlannedVehicle]:
    d = scenario.demand
    n = int(round(d.volumes_vphpl[lane] * d.window_s / 3600.0))
    departs = np.sort(_lane_rng(scenario.seed, lane, _PURPOSE_DEPART).uniform(0.0, d.window_s, n))
    # round to centiseconds so the XML text is short and exactly reproducible
    departs = np.round(departs, 2)
    slow = _lane_rng(scenario.seed, lane, _PURPOSE_SLOW).random(n) < d.slow_share[lane]
    p_conn = connected_probability(d.mpr, d.slow_share[lane])
    conn = (_lane_rng(scenario.seed, lane, _PURPOSE_CONNECTED).random(n) < p_conn) & ~slow
    out = []
    for k in range(n):
        vtype = "slow" if slow[k] else ("cv" if conn[k] else "hv")
        out.append(PlannedVehicle(f"l{lane}.{k:03d}", vtype, lane, float(departs[k]),
                                  bool(conn[k])))
    return out


def _ramp_vehicles(scenario) -> List[PlannedVehicle]:
    """The on-ramp's vehicles: as a lane's, with the ramp's volume and slow share."""
    r, d = scenario.on_ramp, scenario.demand
    n = int(round(r.volume_vph * d.window_s / 3600.0))
    departs = np.round(np.sort(_lane_rng(scenario.seed, _RAMP_STREAM, _PURPOSE_DEPART)
                               .uniform(0.0, d.window_s, n)), 2)
    slow = _lane_rng(scenario.seed, _RAMP_STREAM, _PURPOSE_SLOW).random(n) < r.slow_share
    p_conn = connected_probability(d.mpr, r.slow_share)
    conn = (_lane_rng(scenario.seed, _RAMP_STREAM, _PURPOSE_CONNECTED).random(n) < p_conn) & ~slow
    return [PlannedVehicle(f"r.{k:03d}", "slow" if slow[k] else ("cv" if conn[k] else "hv"), 0,
                           float(departs[k]), bool(conn[k]), RAMP_ROUTE_ID) for k in range(n)]


def _choose_cav(vehicles: List[PlannedVehicle], rule) -> Tuple[int, PlannedVehicle]:
    connected = [i for i, v in enumerate(vehicles) if v.connected]
    if len(connected) > rule.index_from_end:
        idx = connected[-1 - rule.index_from_end]
    else:
        human = [i for i, v in enumerate(vehicles) if v.vtype != "slow"]
        if not human:
            raise DemandError(f"controlled_cav.lane: lane {rule.lane} has no vehicle that "
                              f"can become the CAV (demand.volumes_vphpl[{rule.lane}] too low?)")
        idx = human[-1]
    v = vehicles[idx]
    return idx, PlannedVehicle(rule.vehicle_id, "cav", v.lane, v.depart_s, True)


def draw_vehicles(scenario) -> List[PlannedVehicle]:
    """All vehicles of the scenario, sorted by departure time (then lane)."""
    lanes = []
    for lane in range(scenario.geometry.lanes):
        vehicles = _lane_vehicles(scenario, lane)
        if lane == scenario.controlled_cav.lane:
            idx, cav = _choose_cav(vehicles, scenario.controlled_cav)
            vehicles[idx] = cav
        lanes.extend(vehicles)
    if scenario.on_ramp is not None:
        lanes.extend(_ramp_vehicles(scenario))
    return sorted(lanes, key=lambda v: (v.depart_s, v.lane, v.vehicle_id))
