"""Plain input/output records of the MPC core (no rclpy import).

Conventions (docs/architecture.md): SI units, absolute ROS times in seconds, positions in metres
along the corridor.  The ego position is its front bumper.  A preceding-vehicle
position is where the bumper-to-bumper gap ends, i.e. the leader's *rear* bumper:
``gap = position_m - length_m - ego_position_m``; leave ``length_m = 0`` when the
positions already are rear bumpers, set it to the leader length when they are front
bumpers (SUMO's convention).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from ecolc_model.preceding import PrecedingTrajectory
from ecolc_model.signal import SpatInfo

__all__ = ["MpcInput", "MpcResult", "compose_cut_in"]


def compose_cut_in(leader: Optional[PrecedingTrajectory],
                   cut_in: Optional[PrecedingTrajectory]) -> Optional[PrecedingTrajectory]:
    """The paper's replacement semantics: the predicted cut-in replaces the measured
    leader from its predicted entry on (samples where ``cut_in`` is present), the leader
    stays before.  Both must share the time samples (the predictor's); otherwise, and
    when one is missing, the other is returned unchanged.
    """
    if cut_in is None:
        return leader
    if leader is None:
        return cut_in
    if leader.t_s.shape != cut_in.t_s.shape or not np.array_equal(leader.t_s, cut_in.t_s) \
            or leader.length_m != cut_in.length_m:
        return leader
    cp = cut_in.present if cut_in.present is not None else np.ones(cut_in.t_s.shape, dtype=bool)
    lp = leader.present if leader.present is not None else np.ones(leader.t_s.shape, dtype=bool)
    pick = lambda c, l: np.where(cp, c, l)  # noqa: E731
    return PrecedingTrajectory(leader.t_s, pick(cut_in.position_m, leader.position_m),
                               pick(cut_in.speed_mps, leader.speed_mps),
                               pick(cut_in.sigma_m, leader.sigma_m), present=cp | lp,
                               length_m=leader.length_m)


@dataclass(frozen=True)
class MpcInput:
    """Everything one MPC solve needs (the node fills it from its topics)."""

    time_s: float
    ego_position_m: float  # front bumper
    ego_speed_mps: float
    last_accel_mps2: float = 0.0  # last applied acceleration (for Delta a(0))
    leader: Optional[PrecedingTrajectory] = None  # None = no preceding vehicle
    # A predicted cut-in kept apart from the leader (``present`` from its predicted entry
    # on) and the probability that it happens; None = none, or already composed into
    # ``leader`` (MpcParams.cut_in_mode "replace", the paper).
    cut_in: Optional[PrecedingTrajectory] = None
    cut_in_probability: float = 1.0
    spat: Optional[SpatInfo] = None  # None = no SPaT (or unknown signal)
    # The CAV's own sensor on its leader now (bumper-to-bumper gap, speed): the safe
    # set's hard rows (MpcParams.safe_set_steps) are written against it, as the plan
    # check is.  NaN = no measured leader.
    measured_gap_m: float = math.nan
    measured_leader_speed_mps: float = math.nan
    # Estimated vehicles between the CAV and the stop line in its lane (queue-aware
    # arrival, ecolc_controller.queue_arrival); 0 = none known.
    vehicles_ahead: float = 0.0
    # Last-cell ramp-up (text after eqspdspat): None = decide from the geometry
    # (green now and within last_cell_length_m of the stop line); True/False forces it.
    ramp_up: Optional[bool] = None

    def is_finite(self) -> bool:
        ok = all(math.isfinite(v) for v in (self.time_s, self.ego_position_m,
                                             self.ego_speed_mps, self.last_accel_mps2))
        if self.leader is not None:
            ok = ok and self.leader.is_finite()
        if self.cut_in is not None:
            ok = ok and self.cut_in.is_finite() and math.isfinite(self.cut_in_probability)
        if self.spat is not None:
            ok = ok and self.spat.is_valid()
        if math.isfinite(self.measured_gap_m) != math.isfinite(self.measured_leader_speed_mps):
            ok = False
        return ok

    @property
    def has_measured_leader(self) -> bool:
        return math.isfinite(self.measured_gap_m) and math.isfinite(self.measured_leader_speed_mps)


@dataclass
class MpcResult:
    """Outcome of one solve.  Arrays: accels (N), times/speeds/positions (N+1, k=0..N)."""

    accels_mps2: np.ndarray
    times_s: np.ndarray
    speeds_mps: np.ndarray
    positions_m: np.ndarray
    slack_max_gap: np.ndarray  # s1 (N): mobility slack (eqdmax or eqspdspat)
    slack_min_gap_m: np.ndarray  # s2 (N): minimum-spacing slack (eqdmin)
    success: bool
    status: int  # SLSQP exit mode; -10 timeout, -20 not solved (see message)
    message: str
    solve_time_s: float
    iterations: int
    max_violation: float  # largest violation of any constraint or bound
    objective: float = float("nan")  # unscaled J (eqobjective2 [+ terminal term])
    regime: str = "free"  # "free" (outside SPaT range) or "spat"
    v_optimal_mps: Optional[float] = None
    t_green_s: Optional[float] = None
    t_red_s: Optional[float] = None
    gradients: str = "analytic"
    n_function_evals: int = 0
    info: dict = field(default_factory=dict)

    @property
    def feasible(self) -> bool:
        return bool(np.isfinite(self.max_violation)) and self.max_violation <= self.info.get(
            "constraint_tol", 1e-4)
