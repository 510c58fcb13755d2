"""Read the corridor movement of an ``ecolc_msgs/SPaT`` as the one signal-plan type,
:class:`ecolc_model.signal.SpatInfo` (no rclpy).

Both the traffic model (red periods of the stop-line cell) and the controller
(earliest reachable green, red to avoid) need the signal plan as time intervals.
"""
from __future__ import annotations

import math

from ecolc_model.signal import PhaseInterval, SpatInfo
from ecolc_msgs.msg import MovementState

#: J2735 event states that allow entering the intersection.
_GREEN = {MovementState.PERMISSIVE_MOVEMENT_ALLOWED, MovementState.PROTECTED_MOVEMENT_ALLOWED}
_YELLOW = {MovementState.PERMISSIVE_CLEARANCE, MovementState.PROTECTED_CLEARANCE}


def state_name(event_state: int) -> str:
    """'green', 'yellow' or 'red'; any state that is not a go or clearance state is red
    (unavailable, dark, stop-then-proceed, stop-and-remain, pre-movement): the safe reading."""
    if event_state in _GREEN:
        return "green"
    if event_state in _YELLOW:
        return "yellow"
    return "red"


def spat_intervals(msg, stamp_s: float) -> SpatInfo | None:
    """The signal plan of the first movement, stamped ``stamp_s``; None when the message is unusable
    (no movement, non-finite stop line or times, intervals out of order or
    overlapping, or the current ``event_state`` contradicting the interval that
    covers ``stamp_s``)."""
    if not msg.movements or not math.isfinite(msg.stop_line_position_m):
        return None
    movement = msg.movements[0]
    intervals = []
    prev_end = -math.inf
    for p in movement.upcoming:
        if not (math.isfinite(p.start_time_s) and math.isfinite(p.end_time_s)) or p.end_time_s < p.start_time_s:
            return None
        if p.start_time_s < prev_end - 1e-6:
            return None   # overlapping intervals: the message contradicts itself
        intervals.append((state_name(p.event_state), float(p.start_time_s), float(p.end_time_s)))
        prev_end = p.end_time_s
    current = state_name(movement.event_state)
    if any(a - 1e-6 <= stamp_s < b - 1e-6 and state != current for state, a, b in intervals):
        return None   # the current state says otherwise: which one is right is unknown
    if not intervals:
        # Only the current state is known: it lasts until its likely end.
        end = movement.likely_end_time_s
        if not math.isfinite(end):
            return None
        intervals.append((state_name(movement.event_state), stamp_s, float(end)))
    return SpatInfo(float(msg.stop_line_position_m), tuple(PhaseInterval(*iv) for iv in intervals), stamp_s)
