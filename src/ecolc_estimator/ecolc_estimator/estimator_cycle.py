"""When the estimator runs a cycle, and with which reports (no rclpy): pure functions of stamps.

The estimator node hands every admitted ``/v2v`` array, every ``/ego/state`` and every
tick of its timer to :class:`EstimatorCycle` and does what it answers, in order: run a
cycle at a time with given reports, count a diagnostic, log a warning. The trigger
also says when the node must start its wall-clock ego wait (:attr:`EstimatorCycle.held_s`
is not None: a timer of ``ego_wait_s``; when it fires, :meth:`EstimatorCycle.on_wait_timeout`).

Rules (the node's docstring tells them for users):

* a ``/v2v`` array stamped in a later period of the ``n x period_s`` grid than the last
  cycle runs a cycle (:func:`~ecolc_common.schedule.is_due`); one of the period of the
  last cycle is skipped (counted ``v2v_arrays_after_cycle`` when it has that cycle's
  stamp), an older one is counted ``v2v_arrays_out_of_order``, one more than
  :data:`RESTART_JUMP_S` older restarts (the core starts its filter afresh); a negative
  stamp is counted ``v2v_arrays_negative_stamp``;
* the CAV's own report: the latest ego state stamped at most ``ego_tolerance_s`` before
  the array (not after it) and not used by an earlier cycle joins the cycle;
* ego hold: while ego states are flowing (one within the last ``2 x period_s``) but none
  is recent enough yet, the array is held (``n_ego_waits``) until an ego state that
  is recent enough arrives, an array of a later step arrives, or the wait times out
  (``ego_state_late``); a second array of the held stamp is merged into it by vehicle
  id (newest report wins, ``v2v_arrays_merged``);
* silence: with no array, no cycle and no start-up within ``3 x period_s`` of ROS time, a
  tick runs a predict-only cycle (no reports).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import List, Optional, Sequence, Tuple

from ecolc_common.schedule import is_due
from ecolc_common.source_gate import merge_by_key
from ecolc_model.reports import V2VReport

#: A /v2v stamp this much older than the last cycle means the clock restarted
#: (a bag replayed again): the filter starts afresh. Smaller steps back are dropped.
RESTART_JUMP_S = 2.0

#: Kinds of :class:`Action`.
CYCLE, COUNT, WARN = "cycle", "count", "warn"


@dataclass(frozen=True)
class Action:
    """``CYCLE``: run a cycle at ``t_s`` with ``reports``; ``COUNT``: count diagnostic
    ``text``; ``WARN``: log warning ``text``."""
    kind: str
    t_s: float = math.nan
    reports: Tuple[V2VReport, ...] = ()
    text: str = ""


def _count(name: str) -> Action:
    return Action(COUNT, text=name)


class EstimatorCycle:
    """The estimator's schedule, ego pairing and ego hold (module docstring)."""

    def __init__(self, period_s: float = 0.5, ego_wait_s: float = 0.05, ego_tolerance_s: float = 0.25):
        self.period_s = float(period_s)
        self.ego_wait_s = max(0.0, float(ego_wait_s))
        self.ego_tolerance_s = max(0.0, float(ego_tolerance_s))
        self.ego: Optional[V2VReport] = None     # latest ego state, as a report
        self.ego_used_s: Optional[float] = None       # stamp of the ego state the last cycle used
        self.held: Optional[Tuple[float, List[V2VReport]]] = None   # (stamp, reports) waiting for the ego
        self.last_cycle_s: Optional[float] = None
        self.last_v2v_rx_s = -math.inf                # ROS time the last admitted array arrived
        self.first_clock_s: Optional[float] = None    # ROS time of the first tick
        self.n_ego_waits = 0

    @property
    def held_s(self) -> Optional[float]:
        """Stamp of the held array (the node's ego-wait timer runs while it is not None)."""
        return None if self.held is None else self.held[0]

    # -- events ----------------------------------------------------------------------
    def on_ego(self, ego: V2VReport) -> List[Action]:
        """A new ``/ego/state`` (as a report with its stamp): releases a held array it is recent enough for."""
        self.ego = ego
        if self.held is not None and ego.stamp_s >= self.held[0] - self.ego_tolerance_s:
            return self._release()
        return []

    def on_v2v(self, t_s: float, reports: Sequence[V2VReport], rx_s: float) -> List[Action]:
        """An admitted ``/v2v`` array stamped ``t_s``, received at ROS time ``rx_s``."""
        if t_s < 0.0:   # int32 seconds can be negative; no time of ours is
            return [_count("v2v_arrays_negative_stamp")]
        self.last_v2v_rx_s = rx_s
        if self.held is not None and self.held[0] == t_s:
            # a second array of this step from the bound source: merged, never a replacement
            self.held = (t_s, merge_by_key(self.held[1], list(reports), lambda r: r.vehicle_id,
                                           lambda r: r.stamp_s))
            return [_count("v2v_arrays_merged")]
        # an array of a later step came first: the held one runs now, with what it has
        out = self._release() if self.held is not None else []
        last = self.last_cycle_s
        if last is not None and t_s < last - RESTART_JUMP_S:
            pass     # clock restarted: the core starts the filter afresh
        elif last is not None and t_s < last:
            return out + [_count("v2v_arrays_out_of_order")]
        elif not is_due(t_s, last, self.period_s):
            return out + ([_count("v2v_arrays_after_cycle")] if t_s == last else [])   # skipped
        if self._ego_expected(t_s):
            self.held = (t_s, list(reports))
            self.n_ego_waits += 1
            return out
        return out + [self._cycle_with_ego(t_s, reports)]

    def on_wait_timeout(self) -> List[Action]:
        """The ego wait of the held array ended: its cycle runs without the ego state."""
        if self.held is None:
            return []
        warn = Action(WARN, text=f"no /ego/state for t={self.held[0]:.2f} s within {self.ego_wait_s} s: "
                                 "cycle without it")
        return [_count("ego_state_late"), warn] + self._release()

    def on_tick(self, now_s: float) -> List[Action]:
        """The node's periodic timer at ROS time ``now_s``: a predict-only cycle after a silence."""
        if now_s <= 0.0:
            return []   # sim time not yet received
        if self.first_clock_s is None:
            # The silence is counted from start-up: a predict-only cycle right away would
            # take the period of the first /v2v array, which is then skipped.
            self.first_clock_s = now_s
        last_input = max(self.last_v2v_rx_s, self.first_clock_s,
                         self.last_cycle_s if self.last_cycle_s is not None else -math.inf)
        if now_s - last_input >= 3.0 * self.period_s:
            return [self._cycle(now_s, ())]   # no /v2v at all: keep predicting, say so
        return []

    # -- decisions -------------------------------------------------------------------
    def usable_ego_s(self, t_s: float) -> Optional[float]:
        """Stamp of the latest ego state if it may join the cycle at ``t_s``: at most
        ``ego_tolerance_s`` older, not newer, and not used by an earlier cycle."""
        if self.ego is None:
            return None
        ego_s = self.ego.stamp_s
        fresh = t_s - self.ego_tolerance_s - 1e-9 <= ego_s <= t_s + 1e-9
        return ego_s if fresh and ego_s != self.ego_used_s else None

    def _ego_expected(self, t_s: float) -> bool:
        """An ego state for ``t_s`` is still to come: ego states are flowing (one
        within the last two periods) but the latest is too old to be used."""
        if self.ego is None or self.ego_wait_s <= 0.0:
            return False
        ego_s = self.ego.stamp_s
        return t_s - 2.0 * self.period_s <= ego_s < t_s - self.ego_tolerance_s - 1e-9

    def _release(self) -> List[Action]:
        t_s, reports = self.held
        self.held = None
        return [self._cycle_with_ego(t_s, reports)]

    def _cycle_with_ego(self, t_s: float, reports: Sequence[V2VReport]) -> Action:
        ego_s = self.usable_ego_s(t_s)
        if ego_s is not None:
            reports = list(reports) + [self.ego]
            self.ego_used_s = ego_s
        return self._cycle(t_s, reports)

    def _cycle(self, t_s: float, reports: Sequence[V2VReport]) -> Action:
        self.last_cycle_s = t_s
        return Action(CYCLE, t_s=t_s, reports=tuple(reports))
