"""The controlled vehicle's own state: one type for the bridge's SUMO side, the estimator,
the predictor, the controller and the evaluation (fields as in ``ecolc_msgs/EgoState``).

The CAV measures itself and, with its own sensor, the gap to and speed of its leader
(paper, "Framework"). Each node package's ``convert`` module builds an :class:`EgoState`
from the message; the SUMO session builds it from the simulation.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ecolc_model.reports import V2VReport


@dataclass(frozen=True)
class EgoState:
    """The CAV's state at ``time_s`` (ROS seconds; NaN where the producer has no stamp yet).
    ``position_m`` is the front bumper on the corridor, ``gap_m`` bumper to bumper; without
    a leader ``gap_m`` and ``leader_speed_mps`` carry no meaning."""

    position_m: float
    speed_mps: float
    accel_mps2: float = 0.0
    lane: int = 0
    has_leader: bool = False
    gap_m: float = math.nan
    leader_speed_mps: float = math.nan
    leader_id: str = ""        # "" when there is no leader (or the producer does not know it)
    vehicle_id: str = ""
    time_s: float = math.nan

    def is_finite(self) -> bool:
        """Own state usable (stamp, position, speed, acceleration all finite)."""
        return all(math.isfinite(v) for v in (self.time_s, self.position_m, self.speed_mps,
                                              self.accel_mps2))

    def leader_is_finite(self) -> bool:
        """The leader part is usable, or there is no leader."""
        return (not self.has_leader) or (math.isfinite(self.gap_m)
                                         and math.isfinite(self.leader_speed_mps))

    def report(self) -> V2VReport:
        """The CAV as one more V2V report (the predictor and estimator merge it with the others)."""
        return V2VReport(self.vehicle_id, int(self.lane), float(self.position_m), float(self.speed_mps),
                         float(self.accel_mps2), float(self.time_s), bool(self.has_leader),
                         float(self.gap_m), float(self.leader_speed_mps))
