"""Plain records the SUMO session produces each step (SI units in the field names).

Conventions: positions are metres along the corridor from its entrance to the front
bumper; lanes are SUMO lane indices (0 = rightmost); times are simulation seconds (the
bridge's ``/clock``).  When ``has_leader`` is false, ``gap_m`` is ``inf`` and
``leader_speed_mps`` is ``nan``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Tuple

from ecolc_model.ego import EgoState   # the one ego type
from ecolc_model.reports import V2VReport   # what one connected vehicle broadcasts (one type)
from ecolc_model.signal import PhaseInterval   # one interval of the signal plan (one type)

__all__ = ["Spat", "VehicleTruth", "StepResult", "CAV_WAITING", "CAV_DRIVING", "CAV_DONE"]

CAV_WAITING = "waiting"
CAV_DRIVING = "driving"
CAV_DONE = "done"


@dataclass(frozen=True)
class Spat:
    """Signal phase and timing for the CAV's movement (SAE J2735-like).

    ``min_end_s``, ``max_end_s`` and ``likely_end_s`` are absolute simulation times of
    the end of the current state (equal for a fixed-time plan).  ``upcoming`` starts
    with the current interval (``start_s <= now``) and covers at least 60 s ahead.
    """

    intersection_id: str
    signal_group: int  # 1-based: SUMO link index of the CAV's lane + 1
    stop_line_m: float
    distance_to_stop_line_m: float
    state: str  # 'green' | 'yellow' | 'red'
    min_end_s: float
    max_end_s: float
    likely_end_s: float
    upcoming: Tuple[PhaseInterval, ...]


@dataclass(frozen=True)
class VehicleTruth:
    """Ground truth of one vehicle (evaluation and recording only)."""

    vehicle_id: str
    vtype: str  # 'hv' | 'cv' | 'slow' | 'cav'
    lane: int
    position_m: float
    speed_mps: float
    accel_mps2: float


@dataclass(frozen=True)
class StepResult:
    """Everything observed after one simulation step."""

    time_s: float
    v2v: Tuple[V2VReport, ...]
    ego: Optional[EgoState]
    spat: Optional[Spat]
    truth: Tuple[VehicleTruth, ...]
    cav_state: str  # 'waiting' | 'driving' | 'done'
