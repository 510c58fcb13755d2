"""Plain records the SUMO session produces each step (SI units in the field names).

Conventions: positions are metres along the corridor from its entrance to the front
bumper; lanes are SUMO lane indices (0 = rightmost); times are simulation seconds (the
bridge's ``/clock``).  When ``has_leader`` is false, ``gap_m`` is ``inf`` and
``leader_speed_mps`` is ``nan``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Tuple

from ecolc_model.ego import EgoState
from ecolc_model.reports import V2VReport
from ecolc_model.signal import SpatInfo

__all__ = ["VehicleTruth", "StepResult", "CAV_WAITING", "CAV_DRIVING", "CAV_DONE"]

CAV_WAITING = "waiting"
CAV_DRIVING = "driving"
CAV_DONE = "done"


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
    # SPaT of the CAV's movement (within V2I range, else None): the stop line and the
    # intervals from the current one (``start_s <= time_s``) to at least 60 s ahead,
    # stamped ``time_s``; the first interval's state is the one in effect from now on
    spat: Optional[SpatInfo]
    truth: Tuple[VehicleTruth, ...]
    cav_state: str  # 'waiting' | 'driving' | 'done'
    spat_signal_group: int = 0  # the SPaT's signal group: SUMO link index of the CAV's lane + 1
