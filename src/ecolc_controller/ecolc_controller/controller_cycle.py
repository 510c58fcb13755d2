"""The controller node's decisions between its messages and :class:`ControllerCore` (no rclpy).

* when to re-plan, as pure functions of stamps (:meth:`ControllerCycle.ego_action`):
  plans are made on the ``replan_period_s`` grid of ROS time only (where the predictor
  publishes), once per period; at such a step the ego state waits for the prediction
  of its own stamp (:meth:`ControllerCycle.prediction_answers`) unless that is in hand;
  between re-plans the supervisor holds the accepted plan, and an ego state whose
  period's prediction is in flight (the one of the period before is in hand: the
  predictor is alive, and DDS does not order its messages against the bridge's ego
  state) waits for it too, so the answer does not depend on which message came first;
  a prediction older than that is not waited for (the supervisor's age rules answer);
* safety rules of one answer (:meth:`ControllerCycle.answer`):

  - a SPaT that is malformed or contradicts itself leaves the signal there with no known
    phase, which counts as red, until a valid one comes (:meth:`ControllerCycle.on_spat`);
  - ``map_stop_line_m`` (finite): the stop line known from the map counts as such a
    signal while no SPaT has come at all (a SPaT that never comes is "missing", not
    "no signal");
  - a cut-in probability outside [0, 1] (NaN) with a cut-in trajectory is taken as 1, a
    certain cut-in (the paper's reading), and reported (``cut_in_probability_invalid``);
  - a non-finite command becomes comfort braking, and the published plan carries no NaN.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import List, Optional

import numpy as np

from ecolc_common.schedule import TIME_EPS_S, is_due, on_grid, period_index
from ecolc_controller.controller_core import ControllerCore, ControlStep
from ecolc_controller.queue_arrival import LaneDensity, vehicles_between
from ecolc_model.preceding import PrecedingTrajectory
from ecolc_model.signal import SpatInfo
from ecolc_controller.supervisor import InputAges
from ecolc_model.ego import EgoState

#: What an ego state asks for (:meth:`ControllerCycle.ego_action`): answer now without or
#: with a re-plan, or wait for the prediction of its period and then re-plan (WAIT) or not
#: (WAIT_STEP).
STEP, REPLAN, WAIT, WAIT_STEP = "step", "replan", "wait", "wait_step"


@dataclass(frozen=True)
class PredictionInput:
    """What the controller uses of one ``/traffic/prediction``."""
    stamp_s: float
    leader: Optional[PrecedingTrajectory] = None     # the measured leader's prediction
    cut_in: Optional[PrecedingTrajectory] = None     # a predicted entrant's, from its entry on
    cut_in_probability: float = 0.0
    # the estimate the prediction starts from: lanes x cells density [veh/m], cell i of
    # every lane spanning origin_m + i cell_length_m (None: not sent)
    density_now_veh_per_m: Optional[np.ndarray] = None
    origin_m: float = math.nan
    cell_length_m: float = math.nan
    horizon_s: float = math.nan   # the prediction's span (NaN: not stated, e.g. no cells)

    def lane_density(self, lane: int) -> Optional[LaneDensity]:
        """One lane of :attr:`density_now_veh_per_m`, or None."""
        d = self.density_now_veh_per_m
        if d is None or d.ndim != 2 or not 0 <= lane < d.shape[0] \
                or not (math.isfinite(self.origin_m) and self.cell_length_m > 0.0):
            return None
        return LaneDensity(self.origin_m, self.cell_length_m, d[lane])


@dataclass
class Command:
    """One answer: what ``/ego/accel_cmd`` carries, and what diagnostics need."""
    accel_mps2: float
    planned_accels_mps2: List[float]
    mode: str
    reason: str
    solve_time_s: float
    step: ControlStep
    cut_in_probability_invalid: bool = False
    cause: str = ""


class ControllerCycle:
    """Inputs in hand, re-plan schedule and safety rules around one :class:`ControllerCore`."""

    def __init__(self, core: ControllerCore, replan_period_s: float = 1.0, map_stop_line_m: float = math.nan):
        self.core = core
        self.replan_period_s = float(replan_period_s)
        self.map_stop_line_m = float(map_stop_line_m)
        self.prediction: Optional[PredictionInput] = None
        self.spat: Optional[SpatInfo] = None
        self.spat_stamp_s: Optional[float] = None
        self.last_replan_s: Optional[float] = None

    def on_spat(self, spat: Optional[SpatInfo], stop_line_m: float, stamp_s: float) -> bool:
        """A parsed SPaT, or None when the message was malformed (then its ``stop_line_m``
        and ``stamp_s`` as sent). False when rejected."""
        if spat is not None:
            self.spat, self.spat_stamp_s = spat, stamp_s
            return True
        if math.isfinite(stop_line_m) and math.isfinite(stamp_s):
            # A signal is there but its plan is unknown: no phase is known, so no
            # crossing is planned (unknown counts as red) until a valid SPaT comes.
            self.spat, self.spat_stamp_s = SpatInfo(float(stop_line_m), ()), stamp_s
        return False

    def on_prediction(self, prediction: PredictionInput) -> bool:
        """Take a prediction; False (refused) when its horizon is not the MPC's: the two
        nodes were started with different ``horizon_s``, and the safe law answers until
        predictions of the MPC's horizon come."""
        h = prediction.horizon_s
        if math.isfinite(h) and abs(h - self.core.mpc.params.horizon_s) > 1e-6:
            return False
        self.prediction = prediction
        return True

    def period_stamp_s(self, t_s: float) -> float:
        """The stamp of the prediction an ego state of ``t_s`` is answered with: the grid
        point ``n * replan_period_s`` at or before it."""
        return period_index(t_s, self.replan_period_s) * self.replan_period_s

    def prediction_answers(self, ego_stamp_s: float) -> bool:
        """The prediction in hand is the one of this ego state's period (on the grid: of
        its own stamp)."""
        return self.prediction is not None and \
            abs(self.prediction.stamp_s - self.period_stamp_s(ego_stamp_s)) <= TIME_EPS_S

    def ego_action(self, t_s: float) -> str:
        """``STEP`` (no re-plan: hold or safe law), ``REPLAN`` (now), ``WAIT`` (for the
        prediction of ``t_s``, then re-plan) or ``WAIT_STEP`` (for the prediction of its
        period, then no re-plan); a wait lasts at most the node's wall-clock
        ``prediction_wait_s``."""
        replan_due = on_grid(t_s, self.replan_period_s) and is_due(t_s, self.last_replan_s,
                                                                    self.replan_period_s)
        if self.prediction_answers(t_s):
            return REPLAN if replan_due else STEP
        if replan_due:
            return WAIT
        previous_s = self.period_stamp_s(t_s) - self.replan_period_s
        if self.prediction is not None and abs(self.prediction.stamp_s - previous_s) <= TIME_EPS_S:
            return WAIT_STEP    # this period's prediction is in flight
        # before the first grid step (the CAV appeared at t = n + 0.5) the safe law answers
        return STEP

    def answer(self, ego: EgoState, replan: bool) -> Command:
        """The command for the step of ``ego`` (module docstring for the rules)."""
        now_s = ego.time_s
        pred = self.prediction
        ages = InputAges(prediction_s=None if pred is None else now_s - pred.stamp_s, ego_s=0.0,
                         spat_s=None if self.spat_stamp_s is None else now_s - self.spat_stamp_s)
        leader = pred.leader if pred is not None else None
        cut_in = pred.cut_in if pred is not None else None
        p_cut_in = float(pred.cut_in_probability) if pred is not None else 0.0
        invalid = cut_in is not None and not (0.0 <= p_cut_in <= 1.0)   # NaN or out of range
        if invalid:
            p_cut_in = 1.0
        if replan:
            self.last_replan_s = now_s
        spat = self.spat
        if spat is None and math.isfinite(self.map_stop_line_m):
            spat = SpatInfo(self.map_stop_line_m, ())   # no phase known: unknown = red
        ahead = 0.0
        if replan and pred is not None and spat is not None and math.isfinite(spat.stop_line_m):
            # vehicles in the CAV's lane between its front and the line (queue-aware arrival;
            # only a re-plan uses it)
            ahead = vehicles_between(pred.lane_density(int(ego.lane)), ego.position_m, spat.stop_line_m)
        step = self.core.step(now_s, ego, ages, replan=replan, leader=leader, spat=spat,
                              cut_in=cut_in, cut_in_probability=p_cut_in, vehicles_ahead=ahead)
        d = step.decision
        comfort = self.core.supervisor.params.safe_law.comfort_decel_mps2
        return Command(accel_mps2=float(d.accel_mps2) if math.isfinite(d.accel_mps2) else -comfort,
                       planned_accels_mps2=[float(a) for a in np.nan_to_num(d.planned_accels_mps2)],
                       mode=d.mode, reason=d.reason,
                       solve_time_s=float(step.result.solve_time_s) if step.result is not None else 0.0,
                       step=step, cut_in_probability_invalid=invalid, cause=d.cause)
