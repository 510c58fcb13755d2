"""One control step of the CAV (no rclpy): re-plan with the MPC when due, let the
supervisor pick optimal / hold / fallback.

The node turns its messages into the plain records used here: the CAV's measurement
(:class:`~ecolc_model.ego.EgoState`), the predicted preceding
vehicle (:class:`~ecolc_model.preceding.PrecedingTrajectory`, rear-bumper
positions as published by the predictor) and the signal plan
(:class:`~ecolc_model.signal.SpatInfo`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from ecolc_controller.mpc import EcoMpc
from ecolc_controller.mpc_params import MpcParams
from ecolc_controller.cut_in_entry import compose_replace
from ecolc_controller.mpc_types import MpcInput, MpcResult
from ecolc_model.preceding import PrecedingTrajectory
from ecolc_model.signal import SpatInfo
from ecolc_model.ego import EgoState
from ecolc_controller.supervisor import (ControlDecision, ControlSupervisor, InputAges,
                                         SupervisorParams)


@dataclass
class ControlStep:
    decision: ControlDecision
    result: Optional[MpcResult]     # None when no re-plan happened this step


class ControllerCore:
    """MPC (eq. eqobjective2 s.t. eqcons) + supervisor, one instance per CAV."""

    def __init__(self, mpc_params: MpcParams = MpcParams(),
                 supervisor_params: Optional[SupervisorParams] = None):
        self.mpc = EcoMpc(mpc_params)
        self.supervisor = ControlSupervisor(supervisor_params if supervisor_params is not None
                                            else SupervisorParams.from_mpc(mpc_params))
        self.last_applied_mps2 = 0.0
        self.solve_times_s: list[float] = []

    def step(self, now_s: float, ego: EgoState, ages: InputAges, *, replan: bool,
             leader: Optional[PrecedingTrajectory] = None, spat: Optional[SpatInfo] = None,
             cut_in: Optional[PrecedingTrajectory] = None, cut_in_probability: float = 1.0,
             vehicles_ahead: float = 0.0) -> ControlStep:
        """Acceleration for the step starting at ``now_s``.

        With ``replan`` the MPC is solved first (warm-started from the shifted last
        plan). ``leader`` is the measured leader's prediction and ``cut_in`` a predicted
        entrant's from its entry time on, handled as ``MpcParams.cut_in_mode`` says (the
        paper's "replace" composes them into one leader) and its entrant as
        ``MpcParams.entrant_model`` says (:mod:`ecolc_controller.cut_in_entry`). The
        supervisor checks the plan against the measured leader and the signal, and falls
        back to the safe law when it fails or inputs are stale.
        ``vehicles_ahead`` (estimated, in the CAV's lane, up to the stop line) makes the
        arrival target queue-aware.
        """
        result = None
        if replan and ego.is_finite():
            p = self.mpc.params
            if p.cut_in_mode == "replace" and p.entrant_model == "paper":   # cut_in_entry
                leader, cut_in = compose_replace(leader, cut_in, now_s, p), None
            measured = ego.has_leader and ego.leader_is_finite()
            inp = MpcInput(time_s=now_s, ego_position_m=ego.position_m, ego_speed_mps=ego.speed_mps,
                           last_accel_mps2=self.last_applied_mps2, leader=leader, spat=spat,
                           cut_in=cut_in, cut_in_probability=float(cut_in_probability),
                           measured_gap_m=ego.gap_m if measured else math.nan,
                           measured_leader_speed_mps=ego.leader_speed_mps if measured else math.nan,
                           vehicles_ahead=float(vehicles_ahead))
            result = self.mpc.solve(inp)
            self.solve_times_s.append(result.solve_time_s)
        decision = self.supervisor.decide(now_s, ego, ages, result, spat)
        if np.isfinite(decision.accel_mps2):
            self.last_applied_mps2 = float(decision.accel_mps2)
        if result is not None and decision.mode != "optimal":
            # warm-start the next solve from what is actually applied, not the rejected plan
            self.mpc.remember(now_s, decision.planned_accels_mps2)
        return ControlStep(decision, result)
