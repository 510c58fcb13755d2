"""Parameters of the energy-optimal MPC (paper, "Optimal control"; table ``tableparams``).

Every default is the paper's value where the paper gives one; the rest is our choice
and says why.  Build variants with ``dataclasses.replace`` or :meth:`MpcParams.from_dict`
(the ROS adapter passes its YAML parameters there).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Mapping

from ecolc_model.vehicle import CAV as _RL
from ecolc_model.vehicle import VehicleParams

from .safe_set import SafeSetParams

__all__ = ["MpcParams"]


#: the values of MpcParams.entrant_model (ecolc_controller.cut_in_entry)
ENTRANT_MODELS = ("paper", "ramped")

@dataclass(frozen=True)
class MpcParams:
    """Horizon, bounds, weights and vehicle of the MPC (eqobjective2, eqcons)."""

    # --- horizon (docs/method.md: 20 steps of 0.5 s = the 10 s prediction horizon)
    horizon_steps: int = 20
    dt_s: float = 0.5

    # --- physical bounds (eqspdbound, eqaccbound; table tableparams)
    accel_min_mps2: float = -_RL.decel_max_mps2  # a_min = -b (ecolc_model.vehicle)
    accel_max_mps2: float = _RL.accel_max_mps2  # a_max
    speed_min_mps: float = 0.0  # v_min
    speed_max_mps: float = 15.0  # v_max = v0, the free-flow speed / limit

    # --- car following (eqdmax, eqdmin)
    time_headway_min_s: float = 1.5  # h_min
    gap_min_m: float = 2.5  # d_min (bumper to bumper)
    d_max_per_v0_s: float = 5.0  # d_max = 5 * v0 (= 75 m)
    confidence_beta: float = 1.0  # beta
    # Our addition: a hard floor ``gap >= gap_floor_m`` to the predicted leader's mean
    # trajectory.  The slack s2 of eqdmin may relax the headway and uncertainty part of
    # the minimum spacing, never the bumper-to-bumper minimum gap itself.
    gap_floor_m: float = 2.5
    # Our addition, the safe set (ecolc_controller.safe_set): on the first
    # ``safe_set_steps`` steps (the ones applied before the next re-plan, which the plan
    # check inspects) the plan keeps the measured leader's worst-case gap >= d_min and
    # can still stop d_min behind where that leader stops braking at
    # ``leader_decel_mps2`` now (hard rows); beyond them the same stopping condition
    # holds behind the predicted leader, softened by s2.
    leader_decel_mps2: float = 4.5
    safe_set_steps: int = 2

    # --- objective weights (eqobjective2; table tableparams; text after it)
    w_accel: float = 3000.0  # w1 on a^2
    w_jerk: float = 150.0  # w2 on (Delta a)^2
    # "Weights for slack variables are limited to 5 % of weights on decision
    # variables": the decision variable is a, so w3 = w4 = 0.05 * w1 = 150.
    slack_weight_fraction: float = 0.05
    # Our addition against the finite-horizon artefact of the signed power sum:
    # sum_k k_m m a_k v_k ~ k_m m (v_N^2 - v_0^2) / (2 dt) rewards ending the horizon
    # slow, so a pure eqobjective2 sheds kinetic energy every cycle and crawls.  With
    # this flag the kinetic energy still missing at the horizon end w.r.t. v0,
    # k_m m (v0^2 - v_N^2) / (2 dt), is added (same units as the sum of powers), which
    # makes acceleration energy-neutral over a cycle: only resistive losses, comfort
    # and the constraints shape the plan.  False = the paper's objective verbatim.
    terminal_kinetic_energy: bool = True
    # Which energy the objective counts (our addition, issue "the energy it optimises is
    # the energy we measure"):
    # * "paper": eqobjective2's signed road-load power sum_k P(v_k, a_k): braking earns
    #   as much as accelerating costs, so a brake-and-re-accelerate dip looks free.
    # * "traction": the evaluated energy, sum_k [P_k^+ - eta P_k^-] with P^+ = max(P, 0)
    #   made smooth by a softplus of scale ``traction_smoothing_w`` (C-infinity, so
    #   SLSQP's BFGS sees a smooth function) and eta = ``recuperation_efficiency``, the
    #   share of braking power recovered: 0 = none (the road-load energy the evaluation
    #   reports), 0.6 = the scenario's SUMO battery device (a BEV).
    energy_objective: str = "traction"
    recuperation_efficiency: float = 0.0
    traction_smoothing_w: float = 200.0  # softplus scale; overestimates P^+ by <= 139 W
    # Keeping pace (our addition, a gap-closing term): w_pace sum_k max(0, g_k - g_pace(v_k))^2
    # with g_k the mean gap to the measured leader and g_pace = gap_min_m + pace_headway_s v_k,
    # in both regimes (inside the SPaT range the paper has no mobility term towards a leader;
    # outside it eqdmax's 75 m is loose).  0 = off (the paper).  A large open gap costs
    # travel time and invites cut-ins.  Default 10: chosen on tuning seeds 201-210
    # (experiments/pace_tuning.yaml, eco-nolc over 0/5/10/20) as the smallest weight whose
    # travel time vs Krauss has its upper 95 % bound <= +3 % (+0.7 [-1.1, +2.5] %, energy
    # -31.3 %); results/REPORT.md "Keeping pace" reports it on seeds 1-20.
    pace_weight: float = 10.0
    pace_headway_s: float = 2.0
    # A predicted cut-in (our addition to the paper's replacement):
    # * "replace": the paper -- the entrant replaces the measured leader from its
    #   predicted entry time on (a false prediction is as strong as a true one);
    # * "probabilistic": the measured leader's constraints stay; the entrant adds its own
    #   eqdmin rows from its entry on, softened by a slack s3 of weight
    #   w5 = probability * w4 (the expected cost of violating the gap to a vehicle that
    #   is there with that probability).
    cut_in_mode: str = "probabilistic"
    # How the entrant of a predicted cut-in constrains the plan (ecolc_controller.cut_in_entry):
    # * "paper": it moves as predicted and asks for the whole eqdmin spacing at entry;
    # * "ramped" (our addition): its own entry speed and a constant acceleration
    #   entrant_accel_mps2 after entry, the time headway of its spacing ramping from 0 to
    #   h_min over entrant_headway_ramp_s, always as its own soft constraint.  Both values
    #   fitted on calibration seeds 601-640 from SUMO's true lane changes (docs/method.md,
    #   "The entrant model").
    entrant_model: str = "paper"
    entrant_headway_ramp_s: float = 11.1
    entrant_accel_mps2: float = 0.76

    # --- vehicle (road load, eqobjective2): ecolc_model.vehicle.CAV, the one description
    mass_kg: float = _RL.mass_kg  # m_t
    rotating_mass_factor: float = _RL.rotating_mass_factor  # k_m
    rolling_resistance: float = _RL.rolling_resistance  # C_RR
    drag_coefficient: float = _RL.drag_coefficient  # C_D (our choice)
    frontal_area_m2: float = _RL.frontal_area_m2  # A_f (our choice)
    air_density_kgpm3: float = _RL.air_density_kgpm3  # rho_air
    gravity_mps2: float = _RL.gravity_mps2  # g
    road_grade: float = _RL.road_grade  # Z

    # --- signal (eqspdspat, eqdsig, eqcons)
    spat_range_m: float = 350.0  # V2I range (paper, Numerical results)
    # The front bumper stays this far before the stop line while it may not cross,
    # and must be this far past it to count as "through" (d_signal -/+ margin).
    stop_line_margin_m: float = 0.5
    # Time margin before the end of green: the latest feasible (critical) arrival is
    # green_end - margin (green_end itself when only that is still reachable).  Yellow
    # counts as "may not cross" (docs/method.md).
    green_end_margin_s: float = 0.5
    # Last-cell ramp-up (text after eqspdspat): inside the last cell before the line
    # while green, v_optimal rises uniformly to v0 at v0 / ramp_up_time_s (1.5 m/s^2).
    last_cell_length_m: float = 15.0
    ramp_up_time_s: float = 10.0
    # Our addition, the arrival target.  eqobjective2 sums power over a fixed 10 s
    # horizon, so covering less distance is always cheaper; with only the lower bound
    # v_optimal from the *latest* feasible arrival the plan crawls at v_optimal and
    # reaches the line at the end of the green (no margin, long travel time).  With this
    # flag the objective also gets w3 * max(0, x_target - d(t_target))^2: be past the
    # line at the start of the targeted green (or when free-flow driving from the
    # current state would get there, if later) + arrival_buffer_s, or at the minimum
    # spacing behind the predicted leader at that time.  It plays the mobility role
    # that eqdmax plays outside the SPaT range.  False = the paper's constraints only.
    arrival_target: bool = True
    # Our addition, queue-aware arrival (ecolc_controller.queue_arrival): the arrival
    # target aims at the moment the queue in front of the CAV has cleared the line, and
    # while that is ahead the terminal kinetic-energy credit stops at the glide speed and
    # the pace term is off unless ``pace_while_gliding``.  False = aim at green onset,
    # as SPaT alone says.  Chosen on the fresh seeds 301-340 (1300 veh/h/lane, 70 % MPR,
    # eco-nolc vs Krauss, docs/method.md): gliding with the pace term kept saved 32.2 %
    # at +0.7 % travel time, without it 36.3 % at +3.4 % (over the +3 % limit), no glide
    # 29.1 % at +0.5 %.
    queue_aware_arrival: bool = True
    pace_while_gliding: bool = True
    arrival_buffer_s: float = 1.0

    # --- solver
    # "sqp" (default): ecolc_controller.sqp, the exact Hessian of mpc_problem with the
    # dense active-set QP DAQP; "slsqp": scipy's SLSQP (BFGS Hessian), the reference
    # (same program, same limits below, same status codes towards the plan check).
    solver: str = "sqp"
    max_iterations: int = 100
    ftol: float = 1e-6  # on the scaled objective
    cost_scale: float = 1e4  # the objective is divided by this for conditioning
    slack_unit: float = 5.0  # solver variable = slack / slack_unit (conditioning only)
    timeout_s: float = 0.5  # wall-time limit of one solve (the cycle is 1 s)
    constraint_tol: float = 1e-4  # max violation accepted as "feasible" [m, m/s]

    def __post_init__(self) -> None:
        if self.horizon_steps < 2:
            raise ValueError("horizon_steps must be >= 2")
        if self.dt_s <= 0.0:
            raise ValueError("dt_s must be > 0")
        if not self.accel_min_mps2 < 0.0 < self.accel_max_mps2:
            raise ValueError("need accel_min < 0 < accel_max")
        if not 0.0 <= self.speed_min_mps < self.speed_max_mps:
            raise ValueError("need 0 <= speed_min < speed_max")
        if self.energy_objective not in ("paper", "traction"):
            raise ValueError("energy_objective must be 'paper' or 'traction'")
        if not 0.0 <= self.recuperation_efficiency <= 1.0:
            raise ValueError("recuperation_efficiency must be in [0, 1]")
        if self.traction_smoothing_w <= 0.0:
            raise ValueError("traction_smoothing_w must be > 0")
        if self.cut_in_mode not in ("replace", "probabilistic"):
            raise ValueError("cut_in_mode must be 'replace' or 'probabilistic'")
        if self.entrant_model not in ENTRANT_MODELS:
            raise ValueError("entrant_model must be 'paper' or 'ramped'")
        if self.entrant_headway_ramp_s < 0.0:
            raise ValueError("entrant_headway_ramp_s must be >= 0")
        if self.solver not in ("slsqp", "sqp"):
            raise ValueError("solver must be 'slsqp' or 'sqp'")
        if not 1 <= self.safe_set_steps <= self.horizon_steps:
            raise ValueError("safe_set_steps must be in [1, horizon_steps]")
        if self.leader_decel_mps2 <= 0.0:
            raise ValueError("leader_decel_mps2 must be > 0")
        if self.pace_weight < 0.0 or self.pace_headway_s < 0.0:
            raise ValueError("pace_weight and pace_headway_s must be >= 0")

    # --- derived values
    @property
    def horizon_s(self) -> float:
        return self.horizon_steps * self.dt_s

    def with_horizon_s(self, horizon_s: float) -> "MpcParams":
        """These parameters over ``horizon_s`` [s] (the horizon the predictor shares):
        ``horizon_s / dt_s`` steps, which must be a whole number >= 2, else a clear error."""
        from ecolc_common.cli import UserError

        steps = round(float(horizon_s) / self.dt_s)
        if not (steps >= 2 and abs(steps * self.dt_s - float(horizon_s)) <= 1e-9):
            raise UserError(f"horizon_s: {horizon_s} s is not a whole number (>= 2) of MPC steps of {self.dt_s} s")
        return dataclasses.replace(self, horizon_steps=int(steps))

    @property
    def d_max_m(self) -> float:
        """d_max = 5 v0 (table tableparams)."""
        return self.d_max_per_v0_s * self.speed_max_mps

    @property
    def w_slack_max_gap(self) -> float:
        """w3, weight of s1 (mobility slack)."""
        return self.slack_weight_fraction * self.w_accel

    @property
    def w_slack_min_gap(self) -> float:
        """w4, weight of s2 (minimum-spacing slack)."""
        return self.slack_weight_fraction * self.w_accel

    @property
    def ramp_up_rate_mps2(self) -> float:
        return self.speed_max_mps / self.ramp_up_time_s

    @property
    def safe_set(self) -> SafeSetParams:
        """The invariant's constants: d_min, the leader's and the CAV's braking, dt."""
        return SafeSetParams(gap_min_m=self.gap_min_m, leader_decel_mps2=self.leader_decel_mps2,
                             ego_decel_mps2=-self.accel_min_mps2, dt_s=self.dt_s)

    @property
    def road_load(self) -> VehicleParams:
        """The vehicle as :class:`ecolc_model.vehicle.VehicleParams`."""
        return VehicleParams(
            mass_kg=self.mass_kg, rotating_mass_factor=self.rotating_mass_factor,
            rolling_resistance=self.rolling_resistance,
            drag_coefficient=self.drag_coefficient, frontal_area_m2=self.frontal_area_m2,
            air_density_kgpm3=self.air_density_kgpm3, gravity_mps2=self.gravity_mps2,
            road_grade=self.road_grade, accel_max_mps2=self.accel_max_mps2,
            decel_max_mps2=-self.accel_min_mps2)

    # --- (de)serialisation for the ROS adapter / YAML
    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> "MpcParams":
        """Defaults overridden by ``values``; unknown keys raise ``KeyError``."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(values) - names)
        if unknown:
            raise KeyError(f"unknown MPC parameter(s): {', '.join(unknown)}")
        return cls(**dict(values))

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)
