"""Predictor core: baseline equals standard PW, leader trajectory, cut-in replacement."""
import math

import numpy as np
import pytest

from ecolc_model import cell_model as cm
from functools import partial

from ecolc_model import params as _params
from ecolc_model.params import CellModelParams

# these tests are about the paper's LC model (the default variant is "lc2013")
LaneChangeParams = partial(_params.LaneChangeParams, variant="paper")
from ecolc_model.reports import VehicleReport
from ecolc_model.ego import EgoState
from ecolc_model.preceding import SOURCE_MEASURED_LEADER, SOURCE_NONE, SOURCE_PREDICTED_CUT_IN
from ecolc_predictor.predictor_core import PredictorSettings, TrafficPredictorCore

CELL = CellModelParams()
N_CELLS = 57


def uniform(rho_veh_per_m, v_mps, n_lanes=2):
    return (np.full((n_lanes, N_CELLS), rho_veh_per_m), np.full((n_lanes, N_CELLS), v_mps))


def test_baseline_is_exactly_the_standard_pw_rollout():
    rho, v = uniform(0.03, 12.0)
    rho[0, 20:30] = 0.08
    core = TrafficPredictorCore(settings=PredictorSettings(lane_change_model=False))
    pred = core.predict(5.0, rho, v, np.full_like(v, 1.0))
    ref = cm.rollout(rho, v, CELL, horizon_s=10.0, dt_s=1.0, t0_s=5.0)
    np.testing.assert_array_equal(pred.rho, ref.rho)
    np.testing.assert_array_equal(pred.v, ref.v)
    assert pred.events == [] and pred.preceding is None
    np.testing.assert_allclose(pred.times_s, 5.0 + np.arange(1, 11))


def test_every_rollout_closes_the_cells_past_a_lane_end():
    from ecolc_model.lane_change import LaneChangeEvent
    from ecolc_model.road_layout import LaneEnd, RoadLayout

    rho, v = uniform(0.03, 12.0)
    road = RoadLayout((LaneEnd(0, 350.0),))
    ego = EgoState(position_m=100.0, speed_mps=12.0, lane=1, has_leader=True, gap_m=30.0,
                   leader_speed_mps=12.0, vehicle_id="cav", time_s=5.0)
    told = [LaneChangeEvent(7.0, 200.0, 1, 0, 10.0)]
    past_end = slice(24, None)          # cells starting at 360 m and beyond
    for settings, override in ((PredictorSettings(lane_change_model=False), None), (PredictorSettings(), None),
                               (PredictorSettings(), told), (PredictorSettings(oracle_mode="cut_ins"), told)):
        core = TrafficPredictorCore(settings=settings, road=road)
        pred = core.predict(5.0, rho, v, np.full_like(v, 1.0), ego=ego, lane_change_override=override)
        assert (pred.rho[:, 0, past_end] == 0.0).all(), settings
        if override is None:          # told lane changes are what happened; predicted ones avoid lane 0
            assert not [ev for ev in pred.events if ev.to_lane == 0 and ev.position_m >= 350.0 - 200.0]
    # the paper's road: the same core without a road is the standard PW rollout, bit for bit
    plain = TrafficPredictorCore(settings=PredictorSettings(lane_change_model=False), road=RoadLayout())
    ref = cm.rollout(rho, v, CELL, horizon_s=10.0, dt_s=1.0, t0_s=5.0)
    np.testing.assert_array_equal(plain.predict(5.0, rho, v, np.full_like(v, 1.0)).rho, ref.rho)


def test_measured_leader_moves_with_cell_speeds_and_sigma_grows():
    rho, v = uniform(0.01, 10.0)          # free flow below critical density: stays at 10 m/s?
    v[:] = 10.0
    ego = EgoState(position_m=200.0, speed_mps=10.0, lane=1, has_leader=True, gap_m=30.0, leader_speed_mps=10.0, vehicle_id="cav")
    core = TrafficPredictorCore(settings=PredictorSettings(lane_change_model=False))
    var = np.full_like(v, 0.25)           # sigma_v = 0.5 m/s
    pred = core.predict(0.0, rho, v, var, ego=ego)
    p = pred.preceding
    assert p.position_m[0] == pytest.approx(230.0)
    assert np.all(p.source == SOURCE_MEASURED_LEADER)
    # speeds relax towards v0 = 15 m/s, so the leader goes at least 10 m/s, at most 15
    steps = np.diff(p.position_m)
    assert np.all(steps >= 10.0 - 1e-6) and np.all(steps <= 15.0 + 1e-6)
    assert np.all(np.diff(p.sigma_m) > 0)
    # fully correlated growth: sigma(10 s) ~ sqrt(0.5^2 + (10 * 0.5)^2)
    assert p.sigma_m[-1] == pytest.approx(math.sqrt(0.25 + 25.0), rel=1e-6)


def test_predicted_cut_in_replaces_the_leader_from_its_time_on():
    """Lane 0 crawls behind a slow vehicle, lane 1 is free: a lane-0 vehicle beside the
    CAV's gap changes into lane 1, between the CAV and its far leader."""
    rho, v = uniform(0.0, 15.0)
    rho[0, 10:16] = 0.07
    v[0, 10:16] = 3.0
    v[0, 16:] = 15.0
    lc = LaneChangeParams(threshold=0.5)
    core = TrafficPredictorCore(lc_params=lc)
    reports = [VehicleReport("slow", 0, 240.0, 3.0), VehicleReport("cv0", 0, 228.0, 3.0, True, 7.0, 3.0)]
    ego = EgoState(position_m=150.0, speed_mps=12.0, lane=1, has_leader=True, gap_m=140.0, leader_speed_mps=15.0, vehicle_id="cav")
    pred = core.predict(0.0, rho, v, np.full_like(v, 0.5), ego=ego, reports=reports)
    assert pred.events, "a lane change towards the free lane is predicted"
    flagged = [e for e, f in zip(pred.events, pred.in_front_of_ego) if f]
    assert flagged and all(e.to_lane == 1 and e.from_lane == 0 for e in flagged)
    first = min(e.time_s for e in flagged)
    k = int(round(first))
    # the measured leader over the whole horizon, the entrant from its predicted time on
    assert np.all(pred.preceding.source == SOURCE_MEASURED_LEADER)
    p = pred.cut_in
    assert np.all(p.source[:k] == SOURCE_NONE) and np.all(np.isnan(p.position_m[:k]))
    assert np.all(p.source[k:] == SOURCE_PREDICTED_CUT_IN)
    assert pred.cut_in_probability == 1.0   # the paper's model gives no probability
    # the cut-in is closer than the measured leader would have been
    assert p.position_m[k] < 150.0 + 140.0 + 15.0 * k
    assert p.sigma_m[k] > CELL.cell_length_m / math.sqrt(12.0)


def test_a_lane_change_far_behind_the_ego_is_not_in_front():
    rho, v = uniform(0.0, 15.0)
    rho[0, 2:6] = 0.07
    v[0, 2:6] = 3.0
    core = TrafficPredictorCore(lc_params=LaneChangeParams(threshold=0.5))
    ego = EgoState(position_m=400.0, speed_mps=12.0, lane=1, has_leader=True, gap_m=40.0, leader_speed_mps=12.0, vehicle_id="cav")
    pred = core.predict(0.0, rho, v, np.full_like(v, 0.5), ego=ego)
    assert not any(pred.in_front_of_ego)
    assert np.all(pred.preceding.source == SOURCE_MEASURED_LEADER)


def _told_world():
    rho, v = uniform(0.03, 10.0)
    rho[0, 10:20] = 0.06                  # a denser slow lane, so a told change moves density
    ego = EgoState(position_m=100.0, speed_mps=10.0, lane=1, has_leader=True, gap_m=80.0,
                   leader_speed_mps=10.0, vehicle_id="cav")
    from ecolc_model.lane_change import LaneChangeEvent
    cut_in = LaneChangeEvent(3.0, 150.0, 0, 1, 9.0, "entrant")           # between CAV and leader
    elsewhere = LaneChangeEvent(2.0, 600.0, 0, 1, 9.0, "far_ahead")      # far past the leader
    return rho, v, np.full_like(v, 0.25), ego, cut_in, elsewhere


def test_clean_oracle_tells_only_the_cut_in_and_keeps_the_standard_pw_cells():
    rho, v, var, ego, cut_in, elsewhere = _told_world()
    full = TrafficPredictorCore(settings=PredictorSettings()).predict(
        0.0, rho, v, var, ego=ego, lane_change_override=[cut_in, elsewhere])
    clean = TrafficPredictorCore(settings=PredictorSettings(oracle_mode="cut_ins")).predict(
        0.0, rho, v, var, ego=ego, lane_change_override=[cut_in, elsewhere])
    nolc = TrafficPredictorCore(settings=PredictorSettings(lane_change_model=False)).predict(
        0.0, rho, v, var, ego=ego)
    # full: the told changes move density (rho_LC); clean: exactly eco-nolc's cells
    assert not np.array_equal(full.rho, nolc.rho)
    np.testing.assert_array_equal(clean.rho, nolc.rho)
    np.testing.assert_array_equal(clean.v, nolc.v)
    assert [e.vehicle_id for e in full.events] == ["far_ahead", "entrant"] and full.in_front_of_ego == [False, True]
    assert [e.vehicle_id for e in clean.events] == ["entrant"] and clean.in_front_of_ego == [True]
    # the entrant from t = 3 s, rear bumper at 145 m; sigma: measured 0.5 m, not sqrt(0.5^2 + 15^2/12) = 4.36 m
    k = int(np.flatnonzero(clean.cut_in.t_s == 3.0)[0])
    assert clean.cut_in.source[k] == SOURCE_PREDICTED_CUT_IN and clean.cut_in.position_m[k] == pytest.approx(145.0)
    assert clean.cut_in.sigma_m[k] == pytest.approx(0.5)
    assert full.cut_in.sigma_m[3] == pytest.approx(math.sqrt(0.25 + 225.0 / 12.0))
    np.testing.assert_array_equal(clean.preceding.position_m, nolc.preceding.position_m)


def test_clean_oracle_without_a_told_cut_in_predicts_as_eco_nolc():
    rho, v, var, ego, _, elsewhere = _told_world()
    clean = TrafficPredictorCore(settings=PredictorSettings(oracle_mode="cut_ins")).predict(
        0.0, rho, v, var, ego=ego, lane_change_override=[elsewhere])
    nolc = TrafficPredictorCore(settings=PredictorSettings(lane_change_model=False)).predict(
        0.0, rho, v, var, ego=ego)
    np.testing.assert_array_equal(clean.rho, nolc.rho)
    assert clean.events == [] and clean.cut_in is None
    for field in ("position_m", "speed_mps", "sigma_m", "source"):
        np.testing.assert_array_equal(getattr(clean.preceding, field), getattr(nolc.preceding, field))


def test_oracle_mode_is_checked():
    with pytest.raises(ValueError, match="oracle_mode must be one of full, cut_ins"):
        PredictorSettings(oracle_mode="clean")


def _entrant_world(time_s, position_m):
    from ecolc_model.lane_change import LaneChangeEvent
    rho, v = uniform(0.01, 10.0)
    ego = EgoState(position_m=100.0, speed_mps=10.0, lane=1, has_leader=True, gap_m=150.0,
                   leader_speed_mps=10.0, vehicle_id="cav", time_s=0.0)
    return rho, v, np.full_like(v, 0.25), ego, LaneChangeEvent(time_s, position_m, 0, 1, 6.0, "entrant")


def test_clean_oracle_finds_the_cut_in_against_the_cavs_plan_not_constant_speed():
    """The CAV brakes at -2 m/s^2 in its plan: at t = 3 s it is at 122.5 m (Euler steps of
    0.5 s: 100 + 5 + 4.5 + 4 + 3.5 + 3 + 2.5), not at 130 m. An entrant whose rear bumper is
    at 128 m (front 133 m) is in front of the braking CAV, behind a CAV at constant speed."""
    from ecolc_predictor.ego_plan import EgoPlan
    rho, v, var, ego, ev = _entrant_world(3.0, 133.0)
    plan = EgoPlan.from_command(-0.5, 0.5, [-2.0] * 20)     # the command of the step before
    core = TrafficPredictorCore(settings=PredictorSettings(oracle_mode="cut_ins"))
    with_plan = core.predict(0.0, rho, v, var, ego=ego, lane_change_override=[ev], ego_plan=plan)
    constant = core.predict(0.0, rho, v, var, ego=ego, lane_change_override=[ev])
    assert with_plan.in_front_of_ego == [True] and with_plan.cut_in is not None
    assert constant.events == [] and constant.cut_in is None
    # an entrant the braking CAV has already passed is not in front on either reading
    rho, v, var, ego, behind = _entrant_world(3.0, 125.0)
    assert core.predict(0.0, rho, v, var, ego=ego, lane_change_override=[behind], ego_plan=plan).cut_in is None


@pytest.mark.parametrize("t_entry, empty_before", [(2.5, 2.0), (3.0, 2.5)])
def test_a_told_entrant_enters_at_its_own_step_with_the_step_before_empty(t_entry, empty_before):
    """Entry times at the MPC's 0.5 s resolution: a sample at the exact entry time (rear
    bumper 5 m behind the told front, the told speed), absent a SUMO step before it."""
    rho, v, var, ego, ev = _entrant_world(t_entry, 180.0)
    cut = TrafficPredictorCore(settings=PredictorSettings(oracle_mode="cut_ins")).predict(
        0.0, rho, v, var, ego=ego, lane_change_override=[ev]).cut_in
    i = int(np.flatnonzero(np.isclose(cut.t_s, t_entry))[0])
    assert cut.source[i] == SOURCE_PREDICTED_CUT_IN and np.all(cut.source[:i] == SOURCE_NONE)
    assert cut.position_m[i] == pytest.approx(175.0) and cut.speed_mps[i] == pytest.approx(6.0)
    assert np.any(np.isclose(cut.t_s[:i], empty_before))
    # sampled on the MPC's 0.5 s steps: absent before the entry, present from it on
    t_k = np.arange(0.5, 10.01, 0.5)
    _, _, _, present = cut.sample(t_k)
    np.testing.assert_array_equal(present, t_k >= t_entry - 1e-9)
