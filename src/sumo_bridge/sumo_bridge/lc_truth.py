"""Ground truth of SUMO's own lane-change decisions (evaluation only, never sent to the
vehicle-side nodes).

With ``SumoSession(..., record_lc_state=True)`` the session records per vehicle and step
what LC2013 wants (:class:`LaneChangeStateRecord`): ``vehicle.getLaneChangeState`` towards
the left (+1) and the right (-1) -- the bits of the decision SUMO took in that step
(``LCA_SPEEDGAIN``, ``LCA_LEFT``/``LCA_RIGHT``, the ``LCA_BLOCKED_*`` bits) -- and the
speed-gain memory over its threshold, ``vehicle.getParameter(id,
"laneChangeModel.speedGainLP")`` and ``...speedGainRP`` (MSLCM_LC2013::getParameter:
memory / threshold; >= 1 means a speed-gain change is requested).

:func:`label_lane_changes` turns the records into one label per executed lane change:
``wish_start_s`` (start of the first step of the uninterrupted run of steps before the
change in which the vehicle wanted this change: the direction's saved state has a wish
bit, or its LP/RP >= 1; the change's own step if no wish was seen before it),
``blocked_s`` (time in that run with a ``LCA_BLOCKED`` bit of that direction set),
``time_s`` (middle of the step in which the lane index changed, as
``ecolc_eval.studies.accuracy_metrics.LaneChangeDetector``) and ``wish_to_change_s``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Iterable, List

# LaneChangeAction bits (SUMO's SUMOXMLDefinitions.h, also in traci.constants)
LCA_LEFT, LCA_RIGHT = 2, 4
LCA_WANTS_LANECHANGE = LCA_LEFT | LCA_RIGHT
LCA_SPEEDGAIN = 32
LCA_BLOCKED_LEFT = 512 | 1024          # by left leader | by left follower
LCA_BLOCKED_RIGHT = 2048 | 4096
LCA_OVERLAPPING, LCA_INSUFFICIENT_SPACE = 8192, 16384


@dataclass(frozen=True)
class LaneChangeStateRecord:
    time_s: float
    vehicle_id: str
    lane: int
    state_left: int       # getLaneChangeState(id, +1)[0] (0 without a left lane)
    state_right: int      # getLaneChangeState(id, -1)[0]
    speed_gain_lp: float  # laneChangeModel.speedGainLP
    speed_gain_rp: float  # laneChangeModel.speedGainRP


def wants(rec: LaneChangeStateRecord, direction: int) -> bool:
    """LC2013 wanted a change towards ``direction`` (+1 left, -1 right) in this step."""
    if direction > 0:
        return bool(rec.state_left & LCA_LEFT) or rec.speed_gain_lp >= 1.0
    return bool(rec.state_right & LCA_RIGHT) or rec.speed_gain_rp >= 1.0


def blocked(rec: LaneChangeStateRecord, direction: int) -> bool:
    bits = LCA_BLOCKED_LEFT if direction > 0 else LCA_BLOCKED_RIGHT
    state = rec.state_left if direction > 0 else rec.state_right
    return bool(state & (bits | LCA_OVERLAPPING | LCA_INSUFFICIENT_SPACE))


def label_lane_changes(records: Iterable[LaneChangeStateRecord], step_s: float) -> List[Dict]:
    """One label per executed lane change (module docstring)."""
    by_vehicle: Dict[str, List[LaneChangeStateRecord]] = {}
    for r in records:
        by_vehicle.setdefault(r.vehicle_id, []).append(r)
    out = []
    for vid, recs in by_vehicle.items():
        recs.sort(key=lambda r: r.time_s)
        for i in range(1, len(recs)):
            prev, now = recs[i - 1], recs[i]
            if now.lane == prev.lane:
                continue
            direction = 1 if now.lane > prev.lane else -1
            j = i - 1
            n_blocked = 0
            while j >= 0 and recs[j].lane == prev.lane and wants(recs[j], direction):
                n_blocked += blocked(recs[j], direction)
                j -= 1
            t_change = now.time_s - 0.5 * step_s
            # the state is SUMO's saved decision of the step ending at a record's time: a
            # wish first seen at record j+1 began in the step before it; no wish seen
            # before the change: wished and changed within the same step
            start = (recs[j + 1].time_s if j + 1 <= i - 1 else now.time_s) - step_s
            out.append({"vehicle_id": vid, "time_s": t_change, "from_lane": prev.lane, "to_lane": now.lane,
                        "wish_start_s": start, "blocked_s": n_blocked * step_s,
                        "wish_to_change_s": t_change - start})
    out.sort(key=lambda d: d["time_s"])
    return out
