"""Mandatory (strategic) lane changes at a lane's end (no rclpy).

The paper's lane-change model (section "Lane change model") predicts speed-gain changes
only. Where a lane ends (:class:`ecolc_model.road_layout.RoadLayout`) its vehicles must
leave it, whatever the benefit of eq. (eqbenefit) says, and nobody changes into it shortly
before its end. Both rules follow the strategic part of SUMO's LC2013
(``MSLCM_LC2013::_wantsChange``, read in SUMO's source and documentation; our own
formulation, docs/method.md "Lanes that end"):

* strategic lookahead distance (LC2013's ``laDist``)::

      d_la = v * T_la * s * (lookahead_left if the change is to the left else 1) + 2 (L + g_min)

  with v the vehicle's speed (at least ``mandatory_min_lookahead_speed_mps``: SUMO's
  lookahead speed is a slowly decaying memory), ``T_la`` = 10 s (LC2013's LOOK_FORWARD), ``s`` the strategic
  eagerness (lcStrategic, ``LaneChangeParams.mandatory_strategic``), ``lookahead_left`` 2.0
  (lcLookaheadLeft) and L + g_min the vehicle's length with its minimum gap;
* usable distance: ``d_use = (x_end - x) - occupation``, the distance to the lane's end
  less the length (with gaps) of the vehicles in the target lane between the vehicle and
  the end (LC2013's ``best.occupation``, JAM_FACTOR 1);
* urgency: ``u = clip(1 - d_use / d_la, 0, 1)``: 0 while the end is farther than the
  lookahead, rising linearly to 1 at the end. ``u > 0`` is LC2013's condition for an
  urgent strategic change (``usableDist < laDist`` with one lane to cross); the vehicle
  then wants the open neighbour lane in every step, strategic before speed gain, and
  changes when the gap test of the variant in use passes (the paper's footprint, or
  LC2013's secure gaps divided by ``assertive (1 + mandatory_gap_relief u)``: the target
  lane's followers make room for an urgent merger, SUMO's cooperative braking);
* closed target: no change (speed gain or mandatory) into a lane that ends before the
  vehicle's own lane and less than ``max(closed_lane_lookahead_m, d_la / 2)`` ahead of the
  vehicle, or that ended behind it (d_la of the change back) (LC2013 stays in its lane when the neighbour leads elsewhere within TURN_LANE_DIST
  = 200 m, or when ``2 neighLeftPlace < laDist``).

An urgent vehicle that cannot change drives to the end and waits there (the particles stop
at the end, :func:`ecolc_model.lane_change_vehicles.follow_speeds`), as SUMO's do.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .params import LaneChangeParams
from .road_layout import RoadLayout

#: LC2013's LOOK_FORWARD [s]: the strategic lookahead time at speed v
LOOK_FORWARD_S = 10.0
#: one-change-per-cell priority of a mandatory change over any speed-gain one (its strength
#: is this plus its urgency; a speed-gain change's is its memory)
MANDATORY_STRENGTH = 1.0e6


def lookahead_distance_m(speed_mps, to_left, lc: LaneChangeParams = LaneChangeParams()) -> np.ndarray:
    """Strategic lookahead distance d_la [m] (module docstring) of a change at ``speed_mps``
    to the left (``to_left`` True) or to the right."""
    v = np.maximum(np.asarray(speed_mps, float), lc.mandatory_min_lookahead_speed_mps)
    side = np.where(np.asarray(to_left, bool), lc.lookahead_left, 1.0)
    return v * LOOK_FORWARD_S * lc.mandatory_strategic * side + 2.0 * (lc.vehicle_length_m + lc.min_gap_m)


def urgency(distance_to_end_m, occupation_m, lookahead_m) -> np.ndarray:
    """Urgency ``u = clip(1 - (d_end - occupation) / d_la, 0, 1)`` (module docstring)."""
    usable = np.asarray(distance_to_end_m, float) - np.asarray(occupation_m, float)
    la = np.maximum(np.asarray(lookahead_m, float), 1e-9)
    return np.clip(1.0 - usable / la, 0.0, 1.0)


class MandatoryState(NamedTuple):
    """Per vehicle (sorted by lane, position): the lane it must change into (-1: none),
    its urgency (0: no mandatory change wanted), and per direction (0 right, 1 left)
    whether that neighbour is closed to it (ends within the lookahead or behind it)."""

    target: np.ndarray       # (N,) int64
    urgency: np.ndarray      # (N,) float
    closed: np.ndarray       # (N, 2) bool

    @property
    def wanted(self) -> np.ndarray:
        """Vehicles that want a mandatory change now."""
        return (self.target >= 0) & (self.urgency > 0.0)


def mandatory_state(lane: np.ndarray, position_m: np.ndarray, speed_mps: np.ndarray, keys: np.ndarray,
                    n_lanes: int, road: RoadLayout, key_stride_m: float,
                    lc: LaneChangeParams = LaneChangeParams()) -> MandatoryState:
    """:class:`MandatoryState` of the vehicles (arrays sorted by lane, position; ``keys`` =
    ``lane * key_stride_m + position``) on ``road``."""
    n = lane.shape[0]
    ends = road.lane_end_m(n_lanes)
    target = np.full(n, -1, np.int64)
    u = np.zeros(n)
    closed = np.zeros((n, 2), bool)
    brutto_m = lc.vehicle_length_m + lc.min_gap_m
    own_end = ends[lane] if n else np.zeros(0)
    for col, d in enumerate((-1, +1)):
        tl = lane + d
        exists = (tl >= 0) & (tl < n_lanes)
        t_end = np.where(exists, ends[np.clip(tl, 0, n_lanes - 1)], np.inf)
        back = lookahead_distance_m(speed_mps, d < 0, lc)       # to come back: the other way
        ahead = t_end - position_m
        # a neighbour that ends before the own lane does (never the way out of an ending lane)
        closed[:, col] = exists & np.isfinite(t_end) & (t_end < own_end) & (
            (ahead < lc.closed_lane_lookahead_m) | (2.0 * ahead < back))
    for l_from in range(n_lanes):
        tl = road.open_target(l_from, n_lanes)
        if tl is None:
            continue
        idx = np.nonzero(lane == l_from)[0]
        if idx.size == 0:
            continue
        end = ends[l_from]
        x = position_m[idx]
        # target-lane vehicles between each vehicle and the end: their length with gaps
        lo = np.searchsorted(keys, tl * key_stride_m + x, side="left")
        hi = np.searchsorted(keys, tl * key_stride_m + end, side="right")
        occupation = np.maximum(hi - lo, 0) * brutto_m
        la = lookahead_distance_m(speed_mps[idx], tl > l_from, lc)
        target[idx] = tl
        u[idx] = urgency(end - x, occupation, la)
    return MandatoryState(target, u, closed)


__all__ = ("LOOK_FORWARD_S", "MANDATORY_STRENGTH", "lookahead_distance_m", "urgency", "MandatoryState", "mandatory_state")
