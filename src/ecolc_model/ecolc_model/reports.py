"""V2V reports: the one type of a received report, shared by the bridge's SUMO side, the
estimator, the predictor and the evaluation, and the validated form the models use.

A V2V report describes two vehicles (paper, "Framework"): the connected vehicle
itself and, through its own sensors, its leader (gap and leader speed).
:class:`V2VReport` is what a vehicle broadcasts (fields as in ``ecolc_msgs/V2VReport``;
the CAV's own ``EgoState`` is one more such report); each node package's ``convert``
module builds it from messages, the SUMO session builds it from the simulation.
:class:`~ecolc_model.report_filter.ReportFilter` turns the good ones into
:class:`VehicleReport` (the leader part dropped where it failed validation); the core
modules never see ROS types.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple, Sequence

import numpy as np


@dataclass(frozen=True)
class V2VReport:
    """One V2V report as sent, before validation (SI units; ``stamp_s`` in ROS seconds).
    When ``has_leader`` is false, ``gap_m`` and ``leader_speed_mps`` carry no meaning
    (the SUMO session sends ``inf`` and ``nan``)."""
    vehicle_id: str
    lane: int
    position_m: float
    speed_mps: float
    accel_mps2: float
    stamp_s: float
    has_leader: bool
    gap_m: float
    leader_speed_mps: float

    @classmethod
    def from_msg(cls, r, stamp_s: float) -> "V2VReport":
        """From an ``ecolc_msgs/V2VReport`` or ``EgoState`` (any object with those fields)."""
        return cls(str(r.vehicle_id), int(r.lane), float(r.position_m), float(r.speed_mps),
                   float(r.accel_mps2), float(stamp_s), bool(r.has_leader), float(r.gap_m),
                   float(r.leader_speed_mps))


@dataclass(frozen=True)
class VehicleReport:
    """One vehicle known from V2V.

    Attributes
    ----------
    vehicle_id: sender id ('' if unknown).
    lane: lane index, 0 = rightmost (SUMO convention).
    position_m: front-bumper position along the corridor [m].
    speed_mps: speed [m/s].
    has_leader: the vehicle's sensors see a leader in its lane.
    gap_m: bumper-to-bumper gap to that leader [m] (NaN if none).
    leader_speed_mps: leader speed [m/s] (NaN if none).
    leader_dropped: the report had a leader part that validation rejected; then
        ``has_leader`` is False without meaning "no leader within sensor range".
    """

    vehicle_id: str
    lane: int
    position_m: float
    speed_mps: float
    has_leader: bool = False
    gap_m: float = math.nan
    leader_speed_mps: float = math.nan
    leader_dropped: bool = False

    @property
    def leader_usable(self) -> bool:
        """True when the leader gap and speed are finite and physically possible."""
        return (self.has_leader and math.isfinite(self.gap_m) and self.gap_m >= 0.0
                and math.isfinite(self.leader_speed_mps) and self.leader_speed_mps >= 0.0)


class ReportColumns(NamedTuple):
    """:class:`VehicleReport` fields as arrays, one entry per usable report."""

    lane: np.ndarray              # int64
    position_m: np.ndarray
    speed_mps: np.ndarray
    leader_usable: np.ndarray     # bool: ``VehicleReport.leader_usable``
    gap_m: np.ndarray
    leader_speed_mps: np.ndarray
    free: np.ndarray              # bool: no leader within sensor range (none reported, none dropped)
    vehicle_id: np.ndarray        # object array of str


def report_columns(reports: Sequence[VehicleReport], n_lanes: int) -> ReportColumns:
    """The reports as column arrays, keeping those with a lane in ``[0, n_lanes)`` and a
    finite position and speed (the others carry nothing a model can place)."""
    n = len(reports)
    cols = ReportColumns(
        np.fromiter((r.lane for r in reports), np.int64, n),
        np.fromiter((r.position_m for r in reports), float, n),
        np.fromiter((r.speed_mps for r in reports), float, n),
        np.fromiter((r.leader_usable for r in reports), bool, n),
        np.fromiter((r.gap_m for r in reports), float, n),
        np.fromiter((r.leader_speed_mps for r in reports), float, n),
        np.fromiter((not r.has_leader and not r.leader_dropped for r in reports), bool, n),
        np.array([r.vehicle_id for r in reports], dtype=object).reshape(n))
    ok = ((cols.lane >= 0) & (cols.lane < n_lanes) & np.isfinite(cols.position_m)
          & np.isfinite(cols.speed_mps))
    return ReportColumns(*(a[ok] for a in cols))
