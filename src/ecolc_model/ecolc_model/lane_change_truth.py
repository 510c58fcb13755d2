"""A true lane change: one that happened in the simulated traffic (no rclpy import).

The one type for every true lane change of the project: the bridge's record of each lane
change on the corridor (``sumo_bridge.sim.SumoSession.lane_changes``), the run's
``lane_changes.json`` that an oracle replay reads back (``ecolc_eval.studies.oracle_replay``), the
lane changes read from a recorded ground truth (``ecolc_eval.studies.accuracy_metrics``,
``ecolc_eval.studies.lc_diagnose``). A *predicted* lane change is
:class:`ecolc_model.lane_change.LaneChangeEvent`.

The JSON file is a list of objects with the keys ``time_s``, ``vehicle_id``,
``from_lane``, ``to_lane``, ``speed_mps``, ``position_m`` (:meth:`TrueLaneChange.to_dict`
writes them in this order; :meth:`TrueLaneChange.from_dict` reads them, with their types
checked).
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any, Dict, Iterable, List

__all__ = ["TrueLaneChange", "lane_changes_to_json", "lane_changes_from_json"]

_KEYS = ("time_s", "vehicle_id", "from_lane", "to_lane", "speed_mps", "position_m")


@dataclass(frozen=True)
class TrueLaneChange:
    """One lane change in the ground truth.

    ``time_s`` is the middle of the simulation step in which the lane index changed
    (SUMO changes lanes instantaneously within a step), ``position_m`` (front bumper,
    metres along the corridor) and ``speed_mps`` are the vehicle's after the step; lanes
    are SUMO lane indices (0 = rightmost).
    """

    time_s: float
    position_m: float
    from_lane: int
    to_lane: int
    speed_mps: float
    vehicle_id: str

    def to_dict(self) -> Dict[str, Any]:
        """The JSON object of one lane change (keys in the file's order)."""
        return {"time_s": self.time_s, "vehicle_id": self.vehicle_id, "from_lane": self.from_lane,
                "to_lane": self.to_lane, "speed_mps": self.speed_mps, "position_m": self.position_m}

    @staticmethod
    def from_dict(d: Any) -> "TrueLaneChange":
        """One lane change from its JSON object; ValueError names what is wrong (not a
        mapping, a missing key, a field of the wrong type). Extra keys are ignored."""
        if not isinstance(d, dict):
            raise ValueError(f"a lane change is not a mapping: {d!r}")
        missing = set(_KEYS) - set(d)
        if missing:
            raise ValueError(f"a lane change lacks {', '.join(sorted(missing))}: {d}")
        try:
            return TrueLaneChange(time_s=float(d["time_s"]), position_m=float(d["position_m"]),
                                  from_lane=int(d["from_lane"]), to_lane=int(d["to_lane"]),
                                  speed_mps=float(d["speed_mps"]), vehicle_id=str(d["vehicle_id"]))
        except (TypeError, ValueError) as exc:
            raise ValueError(f"a lane change has a field of the wrong type ({exc}): {d}") from exc


def lane_changes_to_json(events: Iterable[TrueLaneChange]) -> str:
    """The text of a ``lane_changes.json`` file (one line, newline-terminated)."""
    return json.dumps([e.to_dict() for e in events]) + "\n"


def lane_changes_from_json(text: str) -> List[TrueLaneChange]:
    """The lane changes of a ``lane_changes.json`` file's text (ValueError: what is wrong)."""
    doc = json.loads(text)
    if not isinstance(doc, list):
        raise ValueError(f"a lane-change file holds a list, not {type(doc).__name__}")
    return [TrueLaneChange.from_dict(d) for d in doc]
