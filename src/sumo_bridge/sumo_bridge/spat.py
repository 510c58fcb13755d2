"""Phase intervals of a fixed-time signal program (pure functions).

SUMO signal characters are classified as ``green`` (G g O o), ``yellow`` (y Y) and
``red`` (r R s u).  Consecutive phases of the same class are merged into one interval.
"""

from __future__ import annotations

from typing import List, Sequence, Tuple

from ecolc_model.signal import PhaseInterval

__all__ = ["classify_signal", "phase_intervals"]

_GREEN = set("GgOo")
_YELLOW = set("yY")
_RED = set("rRsu")


def classify_signal(char: str) -> str:
    """'green' | 'yellow' | 'red' for one SUMO link state character."""
    if char in _GREEN:
        return "green"
    if char in _YELLOW:
        return "yellow"
    if char in _RED:
        return "red"
    raise ValueError(f"unknown SUMO signal state {char!r}")


def phase_intervals(phases: Sequence[Tuple[float, str]], link_index: int, current_phase: int,
                    next_switch_s: float, horizon_s: float = 90.0) -> List[PhaseInterval]:
    """Intervals of one link from the current one up to ``next_switch_s + horizon_s``.

    ``phases`` are ``(duration_s, state_string)`` of the running program,
    ``current_phase`` its index and ``next_switch_s`` the absolute end time of the
    current phase (``trafficlight.getNextSwitch``).  The first interval is the current
    one, with its start found by walking back over earlier phases of the same class.
    """
    n = len(phases)
    if n == 0:
        return []
    cls = [classify_signal(state[link_index]) for _, state in phases]
    dur = [float(d) for d, _ in phases]
    if sum(dur) <= 0:
        raise ValueError("signal program has zero cycle length")
    # start of the current interval
    start = next_switch_s - dur[current_phase]
    k = (current_phase - 1) % n
    walked = 0
    while cls[k] == cls[current_phase] and walked < n - 1:
        start -= dur[k]
        k = (k - 1) % n
        walked += 1
    intervals = [PhaseInterval(cls[current_phase], start, next_switch_s)]
    t = next_switch_s
    k = (current_phase + 1) % n
    limit = next_switch_s + horizon_s
    while t < limit:
        end = t + dur[k]
        if cls[k] == intervals[-1].state:
            last = intervals[-1]
            intervals[-1] = PhaseInterval(last.state, last.start_s, end)
        elif dur[k] > 0:
            intervals.append(PhaseInterval(cls[k], t, end))
        t = end
        k = (k + 1) % n
    return intervals
