"""Parameters of the cell (modified Payne-Whitham) model and of the lane-change model.

Values come from the paper (Zamanpour et al., arXiv:2407.15004): Table ``tableparams`` ("Traffic
modeling, optimization, and simulation parameters"), the section "Method
implementation process" (cell length 15 m, red light acting on the last 6 cells),
and the section "Lane change density parameter" (lane change duration ~1 s).
Where the paper gives no value, the choice is documented next to the field.

Units are SI throughout: m, s, m/s, m/s^2, vehicles per metre.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Optional


@dataclass(frozen=True)
class CellModelParams:
    """Parameters of the modified PW cell model, eqs. (eqmodifyrho), (eqmodifyv), (eqVe).

    Attributes
    ----------
    cell_length_m:
        Delta x [m]; paper, "Method implementation process": 15 m.
    v0_mps:
        Free-flow speed v0 [m/s] of eq. (eqVe); Table tableparams: 15 m/s.
    rho_jam_veh_per_m:
        Jam density [veh/m]; Table tableparams: 130 veh/km = 0.130 veh/m.
    c_mps:
        Slope c [m/s] of the congested branch of eq. (eqVe); Table tableparams: 10.14.
        With V_e = c (rho_jam/rho - 1) the flow is q = c (rho_jam - rho), i.e. c is
        the backward wave speed of a triangular fundamental diagram.
    tau_s:
        Relaxation (speed adaptation) time tau [s] of eq. (eqmodifyv). Table
        tableparams lists tau = 1 s; we use it as the relaxation time (the paper
        does not give a separate value). 1 s also matches SUMO's Krauss drivers,
        which reach the equilibrium speed of a 15 m cell within about a second.
    c0_sq_m2_per_s2:
        Traffic pressure c0^2 [m^2/s^2] of eq. (eqmodifyv); NOT given by the paper.
        Chosen c0^2 = 100 (c0 = 10 m/s, i.e. c0 ~ c, the backward wave speed of
        the fundamental diagram). In our red-light runs (1 lane, 57 cells, 0.5 s)
        it gives a queue-discharge (saturation) flow of ~0.55-0.6 veh/s, close to
        SUMO's Krauss drivers (tau 1 s, accel 2.6 m/s^2), queues that clear within
        a 20 s green at 720 veh/h, and no oscillation at queue tails. c0^2 <= 36
        discharges too slowly (queues grow from cycle to cycle at 720 veh/h, down
        to no discharge at all with c0^2 = 0, because V_e(rho_jam) = 0); c0^2 >=
        400 suppresses PW's stop-and-go instability in dense homogeneous traffic
        (linear stability needs c0 >= c rho_jam / rho, up to v0 + c = 25 m/s)
        but raises saturation flow to ~0.75 veh/s, needs two sub-steps at 0.5 s
        and oscillates at 625. Re-calibrate against SUMO with the accuracy
        command (``python -m ecolc_eval.studies.accuracy``).
    epsilon_veh_per_m:
        Epsilon [veh/m] added to rho_j in the denominators of eq. (eqmodifyv)
        ("a small value to avoid a zero denominator"). The paper gives no value;
        0.005 veh/m (0.075 vehicles per 15 m cell) keeps the pressure and
        lane-change terms bounded in nearly empty cells, where one vehicle is a
        large relative density change.
    red_light_cells:
        Number of cells before the stop line whose equilibrium speed is shaped by a
        red light ("Method implementation process": last 6 cells, 90 m).
    lc_duration_s:
        Duration of one lane change [s] (section "Lane change density parameter",
        citing timeLC: ~1 s). alpha = dt / lc_duration_s in eq. (rhoLCestimation).
    cfl_max:
        Largest Courant number allowed per sub-step; the sub-step h satisfies
        (v0 + c0) h / dx <= cfl_max (speeds are clipped to [0, v0], c0 is the
        pressure wave speed, so this bounds the true CFL number v h / dx too).
    max_substep_s:
        Upper bound on the sub-step [s] (the paper's model step is 0.5 s);
        sub-stepping also keeps h / tau <= 1 for the explicit relaxation term.
    flux_limiter:
        Limit the flux into a cell to the room left below rho_jam (see
        ``cell_model``); False gives the paper's equations verbatim, with
        clipping as the only bound enforcement.
    """

    cell_length_m: float = 15.0
    v0_mps: float = 15.0
    rho_jam_veh_per_m: float = 0.130
    c_mps: float = 10.14
    tau_s: float = 1.0
    c0_sq_m2_per_s2: float = 100.0
    epsilon_veh_per_m: float = 0.005
    red_light_cells: int = 6
    lc_duration_s: float = 1.0
    cfl_max: float = 1.0
    max_substep_s: float = 0.5
    flux_limiter: bool = True

    def __post_init__(self) -> None:
        positive = ("cell_length_m", "v0_mps", "rho_jam_veh_per_m", "c_mps", "tau_s",
                    "epsilon_veh_per_m", "lc_duration_s", "cfl_max", "max_substep_s")
        for name in positive:
            if not getattr(self, name) > 0.0:
                raise ValueError(f"CellModelParams.{name} must be > 0")
        if self.c0_sq_m2_per_s2 < 0.0:
            raise ValueError("CellModelParams.c0_sq_m2_per_s2 must be >= 0")
        if self.red_light_cells < 1:
            raise ValueError("CellModelParams.red_light_cells must be >= 1")

    @property
    def rho_c_veh_per_m(self) -> float:
        """Critical density rho_c = rho_jam / (v0/c + 1) [veh/m] (paper, after eq. eqVe)."""
        return self.rho_jam_veh_per_m / (self.v0_mps / self.c_mps + 1.0)

    @property
    def c0_mps(self) -> float:
        """Pressure wave speed c0 = sqrt(c0^2) [m/s]."""
        return self.c0_sq_m2_per_s2 ** 0.5


@dataclass(frozen=True)
class LaneChangeParams:
    """Parameters of the lane-change model, eqs. (eqsafespeed), (eqbenefit), (rhoLCestimation).

    Attributes
    ----------
    threshold:
        Benefit-memory threshold; paper "LC model performance": 2.5 is the default,
        swept 0.5-3.5 in the results.
    reaction_time_s:
        tau of eq. (eqsafespeed) [s]; docs/method.md check value 0.9 s (the CV
        headway of the paper's vehicle tables).
    decel_mps2:
        b of eq. (eqsafespeed) [m/s^2]; Table tableparams: 4.5.
    vehicle_length_m:
        Vehicle length [m] (paper vehicle tables: 5 m).
    min_gap_m:
        Minimum gap [m]; Table tableparams gap_min = 2.5 m. The gap check needs a
        free space of vehicle_length_m + 2 min_gap_m in the target lane.
    horizon_s:
        How far ahead lane changes are predicted [s]; paper: 4-6 s ("Method
        implementation process"), the worked example uses 6 s.
    v_max_mps:
        v_max(l) of eqs. (eqsafespeed), (eqbenefit) [m/s]; None = the cell model's
        free-flow speed v0 ("assumed to be free flow speed").
    leader_range_m:
        Effective range [m]: a leader farther than this (or none) is treated as
        absent and the vehicle drives at v_max (paper, "LC model for cell
        occupancy estimation").
    match_radius_m:
        A vehicle located from cell occupancy within this distance [m] of a
        vehicle known from V2V (a CV or the leader it reports) is taken to be that
        vehicle and replaced by the measured one; also the tolerance used to carry
        benefit memory of anonymous vehicles from one prediction call to the next.
    transfer:
        How an event becomes lane-change density. "paper": eq. (rhoLCestimation),
        rho_LC = I alpha / dx, so one event moves alpha V_LC dt / dx vehicles (one
        vehicle when dt = lc_duration = 1 s and V_LC = dx/dt = 15 m/s).
        "one_vehicle": rho_LC = I alpha / (V_LC dt), so every event moves exactly
        one vehicle whatever its speed (a documented alternative, not the paper).
    reset_carried_memory_on_change:
        Memory carried from one prediction call to the next (by
        :class:`ecolc_model.lane_change.LaneChangePredictor`) for a vehicle whose lane
        change the call predicted at its first step, i.e. "now". False (the original
        behaviour): the memory after the first step's update, still above the
        threshold, so if the vehicle is observed in its old lane at the next call the
        same change is predicted again at once, every call, while the memory keeps
        growing (diagnosis at threshold 2.5, 3 quick seeds: CVs whose memory rose to
        4-8 predicted "now" in 10-15 successive calls without changing). True: the
        memory is carried as reset to zero, as after an executed change in
        Krajzewicz's model - the model's decision was taken; a vehicle that did not
        act on it must build up its motivation again before it is predicted to
        change again. Eqs. (eqsafespeed), (eqbenefit), the memory update and the
        threshold are unchanged; only the state handed to the next call differs.
    gap_check:
        "paper" (default): the gap check of the paper, the footprint ``[x - L - g_min,
        x + g_min]`` in the target lane must be free (space L + 2 g_min).
        "safe_speed": in addition, the gaps must be safe at the current speeds by eq.
        (eqsafespeed) itself - the changer's safe speed behind the target-lane leader
        is at least its own speed, and the target-lane follower's safe speed behind
        the changer (leader speed = the changer's) is at least the follower's speed
        (the secure-gap condition of Krajzewicz's / SUMO's lane-change models; a fast
        follower closing in on a short gap blocks the change). A blocked change is
        postponed as with the paper's check.
    variant:
        Which lane-change model runs. "paper": the paper's model as printed (benefit
        per step, memory halved, ``threshold`` in benefit-steps, footprint gap check).
        "lc2013": a time-consistent model that mirrors SUMO's LC2013 speed-gain logic
        (``MSLCM_LC2013::_wantsChange``, read in SUMO's source; see
        :func:`ecolc_model.lane_change_lc2013.lc2013_memory_update`): one signed memory per
        vehicle accrues ``dt * relative gain`` (relative gain = (v_safe,neigh -
        v_safe,own) / max(v_safe,neigh, ``relgain_min_speed_mps``)), decays by
        0.5^dt when the own lane is better and 0.8^dt when equal, requests a left
        change above ``0.2 / speed_gain`` and a right one below
        ``-0.2 / (speed_gain * speed_gain_right)`` (seconds of relative gain), is
        reset after a change, and executes only with secure gaps to the new leader and
        the new follower (:func:`ecolc_model.lane_change_lc2013.secure_gap_m`). The memory,
        thresholds and decays are per second, so the prediction step does not change
        the timing.
    speed_gain, speed_gain_right:
        LC2013's lcSpeedGain and lcSpeedGainRight (SUMO defaults 1.0 and 0.1; our
        scenario's vehicle types use lcSpeedGain 1.0). ``speed_gain`` is fitted by
        ``python -m ecolc_eval.studies.calibrate_lc`` (1.0 fitted).
    relgain_min_speed_mps:
        LC2013's RELGAIN_NORMALIZATION_MIN_SPEED (10 m/s).
    follower_reaction_time_s:
        Reaction time (SUMO tau) [s] of a target-lane follower in the secure-gap test
        (the human drivers' vType tau: 1.0 s in the default scenario).
    cav_reaction_time_s:
        The CAV's reaction time [s] (its SUMO vType tau: 1.0 s) when the CAV is the
        target-lane follower of a predicted change.
    assertive:
        LC2013's lcAssertive: the secure gaps are divided by it (SUMO default 1.0, which
        our vehicles use) for the predicted steps after the first (``assertive_first_step``
        is the first's); 3.0 fitted on seeds 101-130: the gaps the model predicts open
        later than SUMO's do (SUMO itself accepted its true changes at >= 0.95 follower and
        >= 1.24 leader secure gaps with lcAssertive 1, ``python -m ecolc_eval.studies.lc_diagnose``
        truth check on seeds 101-109).
    blocked_holdoff_s:
        "lc2013" only: a vehicle predicted to change "now" (first step) that the next
        call still finds in its old lane was blocked by something the model did not see;
        it keeps its memory (as SUMO does) but no change is predicted for it within this
        many seconds of that first prediction (no repeated "change now" while SUMO keeps
        it blocked).
    probability_near, probability_far:
        ``LaneChangeEvent.probability`` of a predicted change, linear in its lead time
        from ``probability_near`` (now) to ``probability_far`` (at ``horizon_s``), for the
        "lc2013" variant: the calibration's measured precision of in-front predictions
        with lead < 3 s and >= 3 s (``results/lc_calibration.json``). The "paper" variant
        always gives 1.0 (the paper treats every predicted change as certain: a
        documented heuristic).
    particle_motion:
        "lc2013" only (the paper variant always uses "cell"). How the located vehicles
        move over the LC horizon. "cell" (the original): with
        the predicted cell speed at their position. "krauss": each keeps its own speed
        (measured for CVs and the leaders they report, the cell speed for located ones),
        accelerates by at most ``accel_mps2`` up to v_max and never exceeds its safe
        speed (eq. eqsafespeed) behind the next vehicle of its lane - the car following
        of SUMO's drivers, so that a vehicle stuck behind a slow one keeps that speed
        and the gaps a change needs open and close as in SUMO.
    accel_mps2:
        Maximum acceleration [m/s^2] of "krauss" particles (the vehicle tables: 2.6).
    assertive_first_step:
        "lc2013" only: lcAssertive of the gap test at the prediction's first step. At that
        step the gaps are the estimate's (the CAV's sensor, V2V), so SUMO's own value (1.0,
        the default) applies; ``assertive`` of the later, predicted steps compensates the
        model's errors in the predicted gaps (set both equal for one value throughout).
    probability_located_factor:
        ``event_probability`` of a change of a vehicle located from cell occupancy (no
        V2V id) relative to a CV's (fitted by the calibration).
    min_probability:
        Decision threshold: a predicted change whose ``event_probability`` is below it is
        not predicted (0 = every change the model finds).
    probability_gating:
        True (default): a predicted change enters eq. (rhoLCestimation) with its
        ``probability`` as weight (rho_LC times p, the expected lane-change density), so
        the lane-change terms of the predicted densities and speeds (eqs. eqmodifyrho,
        eqmodifyv) shrink with the prediction's probability. False: every event counts
        fully (the paper). No effect on events with probability 1.0 (the "paper"
        variant, given/true lane changes).
    mandatory_strategic, lookahead_left:
        Where a lane ends (``ecolc_model.road_layout``; no effect without one): LC2013's
        lcStrategic (the scale of the strategic lookahead distance, SUMO default 1; -1 in
        SUMO switches strategic changes off, here any value > 0) and lcLookaheadLeft (2.0,
        the lookahead of a change to the left relative to one to the right), see
        :mod:`ecolc_model.lane_change_mandatory`.
    mandatory_min_lookahead_speed_mps:
        The strategic lookahead's speed is at least this [m/s]: SUMO remembers a vehicle's
        lookahead speed (it decays by 10 % per second), so a vehicle that slowed down or
        stopped in a queue before its lane's end stays urgent; the particles carry only
        their current speed (0 = SUMO's LOOK_AHEAD_MIN_SPEED).
    mandatory_gap_relief:
        "lc2013" only: the secure gaps of a mandatory change are divided by ``assertive (1 +
        mandatory_gap_relief u)`` at urgency u (the target lane's followers make room for a
        merger at the end of its lane); 0 = the speed-gain changes' gaps.
    closed_lane_lookahead_m:
        No change into a lane that ends less than this far ahead (nor less than half the
        strategic lookahead); LC2013's TURN_LANE_DIST, 200 m.
    mandatory_probability, mandatory_probability_located:
        "lc2013" only: ``LaneChangeEvent.probability`` of a predicted mandatory change of a
        CV and of a vehicle located from cell occupancy (the paper variant: 1.0).
    """

    threshold: float = 2.5
    reaction_time_s: float = 0.9
    decel_mps2: float = 4.5
    vehicle_length_m: float = 5.0
    min_gap_m: float = 2.5
    horizon_s: float = 6.0
    v_max_mps: Optional[float] = None
    leader_range_m: float = 100.0
    match_radius_m: float = 3.5
    transfer: Literal["paper", "one_vehicle"] = "paper"
    reset_carried_memory_on_change: bool = False
    gap_check: Literal["paper", "safe_speed"] = "paper"
    # default variant and the lc2013 values: fitted by `python -m ecolc_eval.studies.calibrate_lc`
    # on seeds 101-130 (model, event probabilities), variant and min_probability chosen on
    # the held-out 131-140 (results/lc_calibration.json); the evaluation seeds 1-20 were
    # never used
    variant: Literal["paper", "lc2013"] = "lc2013"
    speed_gain: float = 1.0
    speed_gain_right: float = 0.1
    relgain_min_speed_mps: float = 10.0
    follower_reaction_time_s: float = 1.0
    cav_reaction_time_s: float = 1.0
    assertive: float = 3.0
    blocked_holdoff_s: float = 2.0
    probability_near: float = 0.458
    probability_far: float = 0.385
    probability_gating: bool = True
    particle_motion: Literal["cell", "krauss"] = "krauss"
    assertive_first_step: float = 1.0
    probability_located_factor: float = 0.521
    min_probability: float = 0.3
    accel_mps2: float = 2.6
    mandatory_strategic: float = 1.0
    lookahead_left: float = 2.0
    # the mandatory model's values: fitted by `python -m ecolc_eval.studies.calibrate_mandatory` on
    # lane_drop.yaml, seeds 601-630 (held out 631-640; results/mandatory_calibration.json),
    # the one shipped world with a lane that ends on the vehicle side's cells
    mandatory_gap_relief: float = 2.0
    mandatory_min_lookahead_speed_mps: float = 0.0
    closed_lane_lookahead_m: float = 200.0
    mandatory_probability: float = 0.13
    mandatory_probability_located: float = 0.346

    def __post_init__(self) -> None:
        if self.variant not in ("paper", "lc2013"):
            raise ValueError("LaneChangeParams.variant must be 'paper' or 'lc2013'")
        for name in ("speed_gain", "speed_gain_right", "relgain_min_speed_mps",
                     "follower_reaction_time_s", "cav_reaction_time_s", "assertive"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"LaneChangeParams.{name} must be > 0")
        if self.blocked_holdoff_s < 0.0:
            raise ValueError("LaneChangeParams.blocked_holdoff_s must be >= 0")
        for name in ("probability_near", "probability_far"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"LaneChangeParams.{name} must be in [0, 1]")
        for name in ("reaction_time_s", "decel_mps2", "vehicle_length_m", "leader_range_m",
                     "match_radius_m"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"LaneChangeParams.{name} must be > 0")
        if self.min_gap_m < 0.0 or self.horizon_s < 0.0 or self.threshold < 0.0:
            raise ValueError("LaneChangeParams: min_gap_m, horizon_s, threshold must be >= 0")
        if not self.assertive_first_step > 0.0:
            raise ValueError("LaneChangeParams.assertive_first_step must be > 0")
        if not (self.probability_located_factor >= 0.0 and 0.0 <= self.min_probability <= 1.0):
            raise ValueError("LaneChangeParams: probability_located_factor >= 0, min_probability in [0, 1]")
        if self.particle_motion not in ("cell", "krauss"):
            raise ValueError("LaneChangeParams.particle_motion must be 'cell' or 'krauss'")
        if not self.accel_mps2 >= 0.0:
            raise ValueError("LaneChangeParams.accel_mps2 must be >= 0")
        if self.transfer not in ("paper", "one_vehicle"):
            raise ValueError("LaneChangeParams.transfer must be 'paper' or 'one_vehicle'")
        if self.gap_check not in ("paper", "safe_speed"):
            raise ValueError("LaneChangeParams.gap_check must be 'paper' or 'safe_speed'")
        if not (self.mandatory_strategic > 0.0 and self.lookahead_left > 0.0):
            raise ValueError("LaneChangeParams: mandatory_strategic and lookahead_left must be > 0")
        if min(self.mandatory_gap_relief, self.closed_lane_lookahead_m, self.mandatory_min_lookahead_speed_mps) < 0.0:
            raise ValueError("LaneChangeParams: mandatory_gap_relief, closed_lane_lookahead_m and "
                             "mandatory_min_lookahead_speed_mps must be >= 0")
        for name in ("mandatory_probability", "mandatory_probability_located"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"LaneChangeParams.{name} must be in [0, 1]")

    @property
    def left_threshold_s(self) -> float:
        """LC2013 left speed-gain threshold [s of relative gain]: 0.2 / lcSpeedGain."""
        return 0.2 / self.speed_gain

    @property
    def right_threshold_s(self) -> float:
        """LC2013 right speed-gain threshold [s]: 0.2 / (lcSpeedGain lcSpeedGainRight)."""
        return 0.2 / (self.speed_gain * self.speed_gain_right)

    def event_probability(self, lead_s: float, measured: bool = True) -> float:
        """Probability of a predicted change ``lead_s`` ahead (linear, see the class) of a
        CV (``measured``) or a located vehicle (times ``probability_located_factor``);
        1.0 for the "paper" variant."""
        if self.variant == "paper":
            return 1.0
        f = min(max(lead_s / self.horizon_s, 0.0), 1.0) if self.horizon_s > 0 else 0.0
        p = self.probability_near + f * (self.probability_far - self.probability_near)
        return p if measured else min(1.0, p * self.probability_located_factor)

    def mandatory_event_probability(self, measured: bool = True) -> float:
        """Probability of a predicted mandatory change of a CV (``measured``) or a located
        vehicle; 1.0 for the "paper" variant."""
        if self.variant == "paper":
            return 1.0
        return self.mandatory_probability if measured else self.mandatory_probability_located

    @property
    def required_space_m(self) -> float:
        """Free space a lane change needs in the target lane: length + 2 min gaps [m]."""
        return self.vehicle_length_m + 2.0 * self.min_gap_m
