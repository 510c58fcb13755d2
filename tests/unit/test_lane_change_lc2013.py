"""Unit tests of the "lc2013" variant of the lane-change model (hand-computed values).

The reference is SUMO's LC2013 speed-gain logic (``MSLCM_LC2013::_wantsChange``): a
signed memory accrues dt * relative gain, decays per second, thresholds in seconds.
"""

import numpy as np
import pytest

from ecolc_model import lane_change as lcm
from ecolc_model import lane_change_lc2013 as lc13
from ecolc_model import lane_change_vehicles as lcv
from helpers.lc_vehicles import vehicles as _veh
from ecolc_model.params import CellModelParams, LaneChangeParams

P = CellModelParams()
LC = LaneChangeParams(variant="lc2013", reaction_time_s=0.9, decel_mps2=4.5, assertive=1.0)   # SUMO default




def _update(p, own, right, left, has_right, has_left, dt):
    out, _, _ = lc13.lc2013_memory_update(np.array([p]), np.array([own]), np.array([right]),
                                         np.array([left]), np.array([has_right]),
                                         np.array([has_left]), dt, LC)
    return float(out[0])


def test_memory_accrues_gain_times_dt():
    # own 10, left 15: rel = 5 / max(15, 10) = 1/3 per second
    assert _update(0.0, 10.0, 0.0, 15.0, False, True, 1.0) == pytest.approx(1.0 / 3.0)
    assert _update(0.0, 10.0, 0.0, 15.0, False, True, 0.5) == pytest.approx(1.0 / 6.0)
    # normalisation at least 10 m/s: own 2, left 6 -> rel = 4 / 10
    assert _update(0.0, 2.0, 0.0, 6.0, False, True, 1.0) == pytest.approx(0.4)


def test_memory_decays_per_second():
    # own lane better: 0.5^dt; equal: 0.8^dt (only a positive memory decays on the left)
    assert _update(0.4, 15.0, 0.0, 10.0, False, True, 1.0) == pytest.approx(0.2)
    half = _update(_update(0.4, 15.0, 0.0, 10.0, False, True, 0.5), 15.0, 0.0, 10.0, False, True, 0.5)
    assert half == pytest.approx(0.2)
    assert _update(0.4, 15.0, 0.0, 15.0, False, True, 1.0) == pytest.approx(0.32)
    assert _update(0.4, 15.0, 0.0, 15.0, False, True, 0.25) == pytest.approx(0.4 * 0.8 ** 0.25)


def test_right_side_memory_and_threshold():
    # a lane-1 vehicle with a faster right lane: memory goes negative by dt * rel_right
    assert _update(0.0, 10.0, 15.0, 0.0, True, False, 1.0) == pytest.approx(-1.0 / 3.0)
    # own lane more than 5 km/h faster than the right one: a negative memory halves
    assert _update(-1.0, 15.0, 10.0, 0.0, True, False, 1.0) == pytest.approx(-0.5)
    # thresholds: left 0.2 / lcSpeedGain, right 0.2 / (lcSpeedGain * lcSpeedGainRight)
    assert LC.left_threshold_s == pytest.approx(0.2)
    assert LC.right_threshold_s == pytest.approx(2.0)
    lc = LaneChangeParams(variant="lc2013", speed_gain=0.5)
    assert lc.left_threshold_s == pytest.approx(0.4)


def test_secure_gap_hand_computed():
    # follower 15 m/s, leader 8 m/s, tau 1 s, b 4.5: 15 + (225 - 64) / 9 = 32.889 m
    assert float(lc13.secure_gap_m(15.0, 8.0, 1.0, 4.5)) == pytest.approx(15.0 + 161.0 / 9.0)
    # assertive 2 halves it; a faster leader never gives a negative gap
    assert float(lc13.secure_gap_m(15.0, 8.0, 1.0, 4.5, 2.0)) == pytest.approx((15.0 + 161.0 / 9.0) / 2)
    assert float(lc13.secure_gap_m(0.0, 15.0, 1.0, 4.5)) == 0.0


def _behind_bus(follower=None, follower_id="", memory=0.0):
    """Car at x=100 (10 m/s) behind a bus at x=115 (8 m/s) in lane 0; lane 1 free or with
    one follower (position, speed)."""
    lanes, pos, spd, ids = [0, 0], [100.0, 115.0], [10.0, 8.0], ["car", "bus"]
    if follower is not None:
        lanes.append(1)
        pos.append(follower[0])
        spd.append(follower[1])
        ids.append(follower_id)
    mem = np.zeros((len(lanes), 2))
    mem[0, 1] = memory
    return _veh(lanes, pos, spd, ids, mem)


def test_car_behind_slow_vehicle_changes_after_one_second():
    veh = _behind_bus()
    car = int(np.nonzero(veh.vehicle_id == "car")[0][0])
    # v_safe own = -4.05 + sqrt(4.05^2 + 8^2 + 2*4.5*10) = 9.004; rel = (15 - 9.004) / 15
    v_own = -4.05 + np.sqrt(4.05 ** 2 + 64 + 90)
    dec = lcm.lane_change_step(veh, 2, P, LC, dt_s=1.0)
    assert veh.memory[car, 1] == pytest.approx((15.0 - v_own) / 15.0)
    assert list(dec.changer) == [car] and list(dec.to_lane) == [1]


def test_secure_gap_to_new_follower_blocks_and_uses_its_reaction_time():
    # follower at x=70, 15 m/s: gap 100 - 5 - 70 - 2.5 = 22.5 m < 15 + (225 - 100)/9 = 28.9
    veh = _behind_bus((70.0, 15.0), "hv", memory=1.0)
    assert lcm.lane_change_step(veh, 2, P, LC, dt_s=1.0).changer.size == 0
    # at x=60 the gap is 32.5 m >= 28.9: the change goes ahead
    veh = _behind_bus((60.0, 15.0), "hv", memory=1.0)
    assert lcm.lane_change_step(veh, 2, P, LC, dt_s=1.0).changer.size == 1
    # the CAV as follower with its own reaction time 0.5 s needs 7.5 + 13.9 = 21.4 m <= 22.5
    lc = LaneChangeParams(variant="lc2013", cav_reaction_time_s=0.5, assertive=1.0)
    veh = _behind_bus((70.0, 15.0), "cav", memory=1.0)
    frozen = veh.vehicle_id == "cav"
    assert lcm.lane_change_step(veh, 2, P, lc, frozen=frozen, dt_s=1.0).changer.size == 1
    assert lcm.lane_change_step(veh, 2, P, LC, frozen=frozen, dt_s=1.0).changer.size == 0


def test_decision_time_does_not_depend_on_the_step():
    # lcSpeedGain 0.5 -> threshold 0.4 s; rel = 0.4 (bus case, v_safe own 9.0): crossing
    # after 1.0 s of accrual. With 1 s and 0.5 s steps it is decided at the same time
    # (the paper's per-step memory would decide twice as early with 0.5 s steps).
    lc = LaneChangeParams(variant="lc2013", speed_gain=0.45)
    times = {}
    for dt in (1.0, 0.5, 0.25):
        veh = _behind_bus()
        t = 0.0
        while True:
            dec = lcm.lane_change_step(veh, 2, P, lc, dt_s=dt, t_s=t)
            t += dt          # the memory covers [t, t + dt)
            if dec.changer.size:
                break
        times[dt] = t
    rel = (15.0 - (-4.05 + np.sqrt(4.05 ** 2 + 64 + 90))) / 15.0
    t_true = lc.left_threshold_s / rel                        # 0.4444 / 0.3997 = 1.11 s
    for dt, t in times.items():
        assert t_true <= t < t_true + dt + 1e-9


def test_event_probability_linear_in_lead_time():
    lc = LaneChangeParams(variant="lc2013", probability_near=0.8, probability_far=0.2, horizon_s=6.0)
    assert lc.event_probability(0.0) == pytest.approx(0.8)
    assert lc.event_probability(3.0) == pytest.approx(0.5)
    assert lc.event_probability(9.0) == pytest.approx(0.2)
    assert LaneChangeParams(variant="paper", probability_near=0.3).event_probability(4.0) == 1.0   # certain


def test_blocked_vehicle_not_predicted_now_again_and_memory_reset_after_change():
    from ecolc_model.reports import VehicleReport
    lc = LaneChangeParams(variant="lc2013", blocked_holdoff_s=2.0, horizon_s=0.0)
    pred = lcm.LaneChangePredictor(P, lc)
    rho = np.zeros((2, 20))
    v = np.full((2, 20), 15.0)
    v[0] = 8.0

    def reports(lane, x):
        return [VehicleReport("car", lane, x, 10.0, True, 10.0, 8.0)]

    out = pred.predict(rho, v, 0.0, reports=reports(0, 100.0), horizon_s=1.0)
    assert [e.vehicle_id for e in out.events if e.vehicle_id == "car"] == ["car"]
    assert out.events[0].probability == pytest.approx(lc.probability_near)
    # still in lane 0 one second later: SUMO kept it blocked; no repeated "change now"
    out = pred.predict(rho, v, 1.0, reports=reports(0, 110.0), horizon_s=1.0)
    assert not [e for e in out.events if e.vehicle_id == "car"]
    # after the hold-off it may be predicted again (its memory was kept)
    out = pred.predict(rho, v, 2.0, reports=reports(0, 120.0), horizon_s=1.0)
    assert [e.vehicle_id for e in out.events if e.vehicle_id == "car"] == ["car"]
    # it changed lanes: the memory starts from zero in the new lane
    out = pred.predict(rho, v, 3.0, reports=reports(1, 130.0), horizon_s=1.0)
    car = int(np.nonzero(out.vehicles_t0.vehicle_id == "car")[0][0])
    assert out.vehicles_t0.memory[car, 1] <= 0.0


def test_variant_validation():
    with pytest.raises(ValueError):
        LaneChangeParams(variant="bogus")
    with pytest.raises(ValueError):
        LaneChangeParams(probability_near=1.5)


def test_first_step_uses_its_own_assertiveness():
    # follower at x=70, 15 m/s: gap 22.5 m; secure gap 28.9 m with lcAssertive 1 (blocked),
    # 14.4 m with 2 (accepted). The measured first step uses assertive_first_step.
    lc = LaneChangeParams(variant="lc2013", assertive=2.0, assertive_first_step=1.0)
    veh = _behind_bus((70.0, 15.0), "hv", memory=1.0)
    assert lcm.lane_change_step(veh, 2, P, lc, dt_s=1.0, first_step=True).changer.size == 0
    veh = _behind_bus((70.0, 15.0), "hv", memory=1.0)
    assert lcm.lane_change_step(veh, 2, P, lc, dt_s=1.0, first_step=False).changer.size == 1


def test_krauss_particles_follow_their_leader_and_stop_at_red():
    lc = LaneChangeParams(variant="lc2013", reaction_time_s=0.9, decel_mps2=4.5, accel_mps2=2.6)
    veh = _veh([0, 0], [80.0, 100.0], [12.0, 8.0])
    # follower: gap 100 - 5 - 2.5 - 80 = 12.5 m; v_safe = -4.05 + sqrt(16.4025 + 64 + 112.5)
    v_safe = -4.05 + np.sqrt(192.9025)                          # 9.839 m/s < 12 + 2.6
    out = lcv.follow_speeds(veh, 1.0, lc, 15.0)
    assert out[0] == pytest.approx(v_safe, abs=1e-9) and out[1] == pytest.approx(10.6)
    # a red stop line at 120 m: the leader may not exceed -4.05 + sqrt(16.4025 + 180)
    out = lcv.follow_speeds(veh, 1.0, lc, 15.0, stop_m=120.0)
    assert out[1] == pytest.approx(-4.05 + np.sqrt(196.4025), abs=1e-9) and out[0] == pytest.approx(v_safe)


def test_located_vehicles_probability_factor_and_decision_threshold():
    lc = LaneChangeParams(variant="lc2013", probability_near=0.6, probability_far=0.3, horizon_s=6.0,
                          probability_located_factor=0.5)
    assert lc.event_probability(0.0, measured=True) == pytest.approx(0.6)
    assert lc.event_probability(0.0, measured=False) == pytest.approx(0.3)
    with pytest.raises(ValueError):
        LaneChangeParams(min_probability=1.5)
