"""Unit tests of src/ecolc_controller/ecolc_controller/signal_plan.py (no rclpy).

Which green the MPC aims for and the signal constraints of one solve (paper "Optimal
control", eqspdspat and eqdsig, plus our arrival target), at points small enough to
compute by hand (arithmetic in the comments).  test_mpc_problem.py checks v_optimal for
one state (0 m, 10 m/s, t0 = 0) and the rows these values enter; this module covers the
rest of plan_signal and its helpers.

Defaults used throughout: dt 0.5 s, N 20, a_max 2.6, a_min -4.5, v0 = v_max 15 m/s,
ramp-up rate 15 / 10 = 1.5 m/s^2, stop-line margin 0.5 m, green-end margin 0.5 s,
gap floor 2.5 m, arrival buffer 1 s.
"""
import dataclasses
import math

import numpy as np
import pytest

from ecolc_controller.mpc_params import MpcParams
from ecolc_model.preceding import PrecedingTrajectory
from ecolc_model.signal import GREEN, RED, YELLOW, PhaseInterval, SpatInfo
from ecolc_controller.signal_plan import extreme_positions, free_flow_arrival_s, green_windows, plan_signal

P = MpcParams()
N = P.horizon_steps
T_K = P.dt_s * np.arange(1, N + 1)

#: stop line at 200 m: red until 10 s, green 10-40 s, yellow 40-43 s, red 43-80 s
SPAT = SpatInfo(200.0, (PhaseInterval(RED, -10.0, 10.0), PhaseInterval(GREEN, 10.0, 40.0),
                        PhaseInterval(YELLOW, 40.0, 43.0), PhaseInterval(RED, 43.0, 80.0)))


def _const_leader(t0, x0, v, sigma=0.0, present=None):
    """Rear bumper at x0 + v (t - t0), sampled like the predictor (21 samples of 0.5 s)."""
    ts = t0 + 0.5 * np.arange(21)
    return PrecedingTrajectory(ts, x0 + v * (ts - t0), np.full(21, float(v)), np.full(21, float(sigma)),
                               present=present)


# ---------------------------------------------------------------- green_windows
def test_green_windows_merge_sort_and_drop_empty_intervals():
    spat = SpatInfo(100.0, (
        PhaseInterval(GREEN, 55.0, 70.0),    # overlaps the next one: merged into 50-70
        PhaseInterval(GREEN, 0.0, 10.0),     # given out of order: sorted by start
        PhaseInterval(GREEN, 10.0, 20.0),    # touches 0-10: merged into 0-20
        PhaseInterval(GREEN, 12.0, 15.0),    # inside 0-20: nothing changes
        PhaseInterval(YELLOW, 20.0, 23.0),
        PhaseInterval(RED, 23.0, 50.0),
        PhaseInterval(GREEN, 50.0, 60.0),
        PhaseInterval(GREEN, 80.0, 80.0),    # empty: dropped
        PhaseInterval(GREEN, 90.0, 85.0),    # reversed: dropped
    ))
    assert green_windows(spat, -5.0) == [(0.0, 20.0), (50.0, 70.0)]
    assert green_windows(spat, 19.9) == [(0.0, 20.0), (50.0, 70.0)]
    # a window counts only if it ends after `after_s` (the one ending at 20 is gone at 20)
    assert green_windows(spat, 20.0) == [(50.0, 70.0)]
    assert green_windows(spat, 70.0) == []


def test_green_windows_keep_a_gap_between_greens_and_ignore_non_green():
    spat = SpatInfo(100.0, (PhaseInterval(GREEN, 0.0, 10.0), PhaseInterval(GREEN, 10.001, 20.0),
                            PhaseInterval(RED, 20.0, 30.0), PhaseInterval(YELLOW, 30.0, 40.0)))
    # 1 ms apart: two windows (only gaps below 1e-9 s merge)
    assert green_windows(spat, 0.0) == [(0.0, 10.0), (10.001, 20.0)]
    assert green_windows(SpatInfo(100.0, (PhaseInterval(RED, 0.0, 99.0),)), 0.0) == []
    assert green_windows(SpatInfo(100.0), 0.0) == []


# ---------------------------------------------------------------- extreme_positions
def test_extreme_positions_by_hand():
    x_hi, v_hi, x_lo, v_lo = extreme_positions(100.0, 10.0, P)
    assert x_hi.shape == v_hi.shape == x_lo.shape == v_lo.shape == (N + 1,)
    # full throttle: v = min(10 + 2.6 * 0.5 k, 15) = 10, 11.3, 12.6, 13.9, 15, 15, ...
    np.testing.assert_allclose(v_hi[:6], [10.0, 11.3, 12.6, 13.9, 15.0, 15.0], atol=1e-12)
    # x(k+1) = x(k) + 0.5 v(k): 100, 105, 110.65, 116.95, 123.9, 131.4, then +7.5 per step
    np.testing.assert_allclose(x_hi[:6], [100.0, 105.0, 110.65, 116.95, 123.9, 131.4], atol=1e-12)
    assert x_hi[-1] == pytest.approx(131.4 + 15 * 7.5)        # k = 20: 243.9
    # full braking: v = max(10 - 4.5 * 0.5 k, 0) = 10, 7.75, 5.5, 3.25, 1, 0, ...
    np.testing.assert_allclose(v_lo[:6], [10.0, 7.75, 5.5, 3.25, 1.0, 0.0], atol=1e-12)
    # x: 100, 105, 108.875, 111.625, 113.25, 113.75 and standing from there
    np.testing.assert_allclose(x_lo[:6], [100.0, 105.0, 108.875, 111.625, 113.25, 113.75], atol=1e-12)
    np.testing.assert_allclose(x_lo[6:], 113.75, atol=1e-12)


def test_extreme_positions_above_the_speed_limit_do_not_force_braking():
    # v0 20 > v_max 15: the "full throttle" speed stays at v0 (the cap is max(v_max, v0))
    x_hi, v_hi, _, _ = extreme_positions(0.0, 20.0, P)
    np.testing.assert_allclose(v_hi, 20.0)
    assert x_hi[-1] == pytest.approx(20 * 0.5 * 20.0)          # 200 m in 10 s


# ---------------------------------------------------------------- free_flow_arrival_s
def test_free_flow_arrival_target_behind_or_at_the_vehicle():
    assert free_flow_arrival_s(7.0, 100.0, 10.0, 100.0, P) == 7.0
    assert free_flow_arrival_s(7.0, 100.0, 10.0, 90.0, P) == 7.0


def test_free_flow_arrival_at_or_above_the_free_flow_speed():
    # v >= v_max: cruise, t0 + dist / v: 30 / 15 = 2 s; at 20 m/s: 30 / 20 = 1.5 s
    assert free_flow_arrival_s(5.0, 0.0, 15.0, 30.0, P) == pytest.approx(7.0)
    assert free_flow_arrival_s(5.0, 0.0, 20.0, 30.0, P) == pytest.approx(6.5)


def test_free_flow_arrival_during_the_ramp_up():
    # from standstill at r = 1.5: t_ramp = 15 / 1.5 = 10 s, d_ramp = 0.5 * 1.5 * 100 = 75 m
    # 27 m: 0.75 t^2 = 27 -> t = 6 s
    assert free_flow_arrival_s(0.0, 0.0, 0.0, 27.0, P) == pytest.approx(6.0)
    assert free_flow_arrival_s(0.0, 0.0, 0.0, 75.0, P) == pytest.approx(10.0)   # end of the ramp
    # from 6 m/s: 6 t + 0.75 t^2 = 15 -> t = 2 s ((-6 + sqrt(36 + 45)) / 1.5 = 3 / 1.5)
    assert free_flow_arrival_s(3.0, 10.0, 6.0, 25.0, P) == pytest.approx(5.0)
    # a negative speed counts as standstill
    assert free_flow_arrival_s(0.0, 0.0, -2.0, 27.0, P) == pytest.approx(6.0)


def test_free_flow_arrival_after_the_ramp_up():
    # from standstill: ramp 10 s / 75 m, then 30 m at 15 m/s = 2 s -> 12 s
    assert free_flow_arrival_s(0.0, 0.0, 0.0, 105.0, P) == pytest.approx(12.0)
    # from 12 m/s: t_ramp = 3 / 1.5 = 2 s, d_ramp = 24 + 3 = 27 m; 100 m: 2 + 73 / 15 = 6.8667 s
    assert free_flow_arrival_s(1.0, 0.0, 12.0, 100.0, P) == pytest.approx(1.0 + 2.0 + 73.0 / 15.0)


# ---------------------------------------------------------------- plan_signal: target_green
def test_target_green_v_optimal_from_the_critical_time_later_start():
    # t0 = 5 s, CAV at 20 m, 8 m/s. Critical time = green end - margin = 39.5 s (reachable).
    # v_optimal = (200.5 - 20) / (39.5 - 5) = 180.5 / 34.5 = 5.231884 m/s (eqspdspat)
    plan = plan_signal(5.0, 20.0, 8.0, SPAT, None, P)
    assert plan.status == "target_green" and plan.reason == ""
    assert plan.v_optimal_mps == pytest.approx(180.5 / 34.5, abs=1e-12)
    assert plan.v_optimal_mps == pytest.approx(5.231884, abs=1e-6)
    # eqdsig: t_green = start of the green (10 s), t_red = the critical time
    assert plan.t_green_s == 10.0 and plan.t_red_s == 39.5
    # not green now: no ramp-up; cap min(15, 8 + 1.5 t) >= 8.75 never binds
    assert not plan.ramp_up
    np.testing.assert_allclose(plan.v_lower_mps, 180.5 / 34.5, atol=1e-12)
    # full braking from 8 m/s stops after 0.5 (8 + 5.75 + 3.5 + 1.25) = 9.25 m: 29.25 m,
    # far before the line: d(t_green) <= 200 - 0.5
    assert plan.stop_position_m == pytest.approx(199.5)


def test_target_green_arrival_target_without_leader():
    plan = plan_signal(5.0, 20.0, 8.0, SPAT, None, P)
    # free flow from 8 m/s: t_ramp = 7 / 1.5 = 14/3 s, d_ramp = 8 * 14/3 + 0.75 (14/3)^2 = 161/3 m;
    # then (180.5 - 161/3) / 15 = 380.5 / 45 s -> t_free = 5 + 14/3 + 380.5/45 = 18.12222 s
    # t_arr = min(max(10, 18.122) + 1, 39.5) = 19.12222 s, at d_pass = 200.5 m
    t_free = 5.0 + 14.0 / 3.0 + 380.5 / 45.0
    assert plan.arrival_time_s == pytest.approx(t_free + 1.0, abs=1e-9)
    assert plan.arrival_time_s == pytest.approx(19.12222, abs=1e-5)
    assert plan.arrival_position_m == pytest.approx(200.5)


def test_arrival_target_waits_for_the_start_of_the_green():
    # from 100 m at 15 m/s free flow reaches 200.5 m after 100.5 / 15 = 6.7 s, but the green
    # starts at 10 s: t_arr = max(10, 6.7) + 1 = 11 s
    plan = plan_signal(0.0, 100.0, 15.0, SPAT, None, P)
    assert plan.status == "target_green"
    assert plan.arrival_time_s == pytest.approx(11.0)


def test_arrival_target_off():
    plan = plan_signal(5.0, 20.0, 8.0, SPAT, None, dataclasses.replace(P, arrival_target=False))
    assert plan.status == "target_green" and plan.arrival_time_s is None
    assert math.isnan(plan.arrival_position_m)
    # the rest of the plan is the same as with the target
    assert plan.v_optimal_mps == pytest.approx(180.5 / 34.5, abs=1e-12)


def test_arrival_target_behind_a_predicted_leader():
    # t0 = 0, CAV at 0 m, 10 m/s: t_ramp = 5 / 1.5 = 10/3 s, d_ramp = 100/3 + 0.75 (10/3)^2 = 125/3 m,
    # t_free = 10/3 + (200.5 - 125/3) / 15 = 626.5 / 45 = 13.92222 s, t_arr = 14.92222 s.
    # Leader (rear) at 60 + 10 t, sigma 1: at t_arr 209.2222 m; minimum spacing behind it:
    # 209.2222 - beta 1 * 1 - d_min 2.5 - h_min 1.5 * 10 = 190.7222 m < d_pass 200.5
    leader = _const_leader(0.0, 60.0, 10.0, sigma=1.0)
    plan = plan_signal(0.0, 0.0, 10.0, SPAT, leader, P)
    t_arr = 626.5 / 45.0 + 1.0
    assert plan.status == "target_green"
    assert plan.arrival_time_s == pytest.approx(t_arr, abs=1e-9)
    assert plan.arrival_position_m == pytest.approx(60.0 + 10.0 * t_arr - 18.5, abs=1e-9)
    assert plan.arrival_position_m == pytest.approx(190.7222, abs=1e-4)


def test_critical_time_falls_back_to_the_green_end_and_caps_the_arrival_target():
    # green now until 10 s, line 149 m (d_pass 149.5), CAV at 0 m cruising at v_max 15:
    # at 9.5 s it can be at 142.5 < 149.5 at best, at 10 s at 150 >= 149.5 -> t_late = 10 s
    spat = SpatInfo(149.0, (PhaseInterval(GREEN, -10.0, 10.0), PhaseInterval(RED, 10.0, 60.0)))
    plan = plan_signal(0.0, 0.0, 15.0, spat, None, P)
    assert plan.status == "target_green"
    assert plan.t_red_s == 10.0 and plan.t_green_s is None        # green now: no t_green row
    assert plan.v_optimal_mps == pytest.approx(149.5 / 10.0)       # 14.95
    assert not plan.ramp_up                                         # 149 m from the line
    # free flow gets there at 149.5 / 15 = 9.967 s, + 1 s buffer = 10.967 > t_late: capped at 10
    assert plan.arrival_time_s == pytest.approx(10.0)


def test_a_green_that_cannot_be_reached_is_skipped():
    # green now until 5 s: from 0 m at 10 m/s at most ~64 m by then, not 200.5; next green 30-60 s:
    # v_optimal = 200.5 / 59.5 = 3.369748
    spat = SpatInfo(200.0, (PhaseInterval(GREEN, -5.0, 5.0), PhaseInterval(RED, 5.0, 30.0),
                            PhaseInterval(GREEN, 30.0, 60.0)))
    plan = plan_signal(0.0, 0.0, 10.0, spat, None, P)
    assert plan.status == "target_green"
    assert plan.t_green_s == 30.0 and plan.t_red_s == 59.5
    assert plan.v_optimal_mps == pytest.approx(200.5 / 59.5, abs=1e-12)


def test_v_optimal_is_clipped_to_the_speed_limit():
    # green now until 4.5 s, line at 60 m (d_pass 60.5): from 0 m at 15 m/s the car is at 60 m
    # at 4 s and 67.5 m at 4.5 s, so t_late = 4.5 s (4.0 s: 60 < 60.5); 60.5 / 4.5 = 13.44 m/s
    spat = SpatInfo(60.0, (PhaseInterval(GREEN, -1.0, 4.5),))
    assert plan_signal(0.0, 0.0, 15.0, spat, None, P).v_optimal_mps == pytest.approx(60.5 / 4.5)
    # line at 7 m, green until 0.5 s: at 0.5 s the car is at 7.5 >= 7.5 -> t_late 0.5 s (0.0 s is
    # not after t0), v_optimal = 7.5 / 0.5 = 15, the limit itself
    spat = SpatInfo(7.0, (PhaseInterval(GREEN, -1.0, 0.5),))
    assert plan_signal(0.0, 0.0, 15.0, spat, None, P).v_optimal_mps == pytest.approx(15.0)
    # at 20 m/s (above the limit) a line 9 m ahead: 9.5 / 0.5 = 19 m/s, clipped to v_max = 15
    spat = SpatInfo(9.0, (PhaseInterval(GREEN, -1.0, 0.5),))
    assert plan_signal(0.0, 0.0, 20.0, spat, None, P).v_optimal_mps == pytest.approx(15.0)


# ---------------------------------------------------------------- ramp-up in the last cell
GREEN_NOW = SpatInfo(200.0, (PhaseInterval(GREEN, -5.0, 30.0), PhaseInterval(RED, 30.0, 70.0)))


def test_ramp_up_in_the_last_cell_while_green():
    # CAV 10 m before the line (inside the 15 m last cell), 5 m/s, green until 30 s:
    # v_optimal = (200.5 - 190) / 29.5 = 0.355932 m/s, rising by 1.5 m/s^2:
    # v_lower(k) = min(0.3559 + 1.5 t_k, 5 + 1.5 t_k, 15): k = 1: 1.105932, k = 19 (9.5 s): 14.605932,
    # k = 20 (10 s): 15.355932 -> capped at 15
    plan = plan_signal(0.0, 190.0, 5.0, GREEN_NOW, None, P)
    v_opt = 10.5 / 29.5
    assert plan.status == "target_green" and plan.ramp_up
    assert plan.v_optimal_mps == pytest.approx(v_opt, abs=1e-12)
    assert plan.t_green_s is None and plan.t_red_s == 29.5
    assert plan.v_lower_mps[0] == pytest.approx(1.105932, abs=1e-6)
    assert plan.v_lower_mps[18] == pytest.approx(14.605932, abs=1e-6)
    assert plan.v_lower_mps[19] == pytest.approx(15.0)
    np.testing.assert_allclose(plan.v_lower_mps, np.minimum(v_opt + 1.5 * T_K, 15.0), atol=1e-12)


def test_ramp_up_capped_by_what_the_car_can_reach():
    # CAV at the last-cell boundary (15 m before: "<=" counts), 0.2 m/s: v_optimal 15.5 / 29.5
    # = 0.525424 > v0, so the cap min(15, 0.2 + 1.5 t_k) binds: k = 1: min(1.2754, 0.95) = 0.95
    plan = plan_signal(0.0, 185.0, 0.2, GREEN_NOW, None, P)
    assert plan.ramp_up
    np.testing.assert_allclose(plan.v_lower_mps, np.minimum(0.2 + 1.5 * T_K, 15.0), atol=1e-12)
    assert plan.v_lower_mps[0] == pytest.approx(0.95)


def test_no_ramp_up_before_the_last_cell_or_before_the_green():
    # 20 m before the line: no ramp-up, v_lower = v_optimal = 20.5 / 29.5 throughout
    plan = plan_signal(0.0, 180.0, 5.0, GREEN_NOW, None, P)
    assert not plan.ramp_up
    np.testing.assert_allclose(plan.v_lower_mps, 20.5 / 29.5, atol=1e-12)
    # inside the last cell but the green has not started: no ramp-up either
    plan = plan_signal(0.0, 190.0, 5.0, SPAT, None, P)
    assert plan.status == "target_green" and not plan.ramp_up and plan.t_green_s == 10.0


def test_forced_ramp_up_flag():
    # True: ramp up 20 m before the line too (only while green) ...
    assert plan_signal(0.0, 180.0, 5.0, GREEN_NOW, None, P, ramp_up=True).ramp_up
    assert not plan_signal(0.0, 190.0, 5.0, SPAT, None, P, ramp_up=True).ramp_up
    # ... False: none even in the last cell
    plan = plan_signal(0.0, 190.0, 5.0, GREEN_NOW, None, P, ramp_up=False)
    assert not plan.ramp_up
    np.testing.assert_allclose(plan.v_lower_mps, 10.5 / 29.5, atol=1e-12)


# ---------------------------------------------------------------- a leader in the way
def test_a_standing_leader_before_the_line_blocks_the_green():
    # leader standing with its rear at 195 m (extrapolated at 0 m/s): at 39.5 s it is before
    # the line, so the only green is skipped: no reachable green -> stop before the line
    # until the known phases end (80 s)
    plan = plan_signal(0.0, 0.0, 10.0, SPAT, _const_leader(0.0, 195.0, 0.0), P)
    assert plan.status == "no_green_known"
    assert plan.t_green_s == 80.0 and plan.t_red_s is None
    assert plan.v_optimal_mps == 0.0 and not plan.ramp_up
    np.testing.assert_array_equal(plan.v_lower_mps, np.zeros(N))
    assert plan.stop_position_m == pytest.approx(199.5)
    assert plan.arrival_time_s is None


@pytest.mark.parametrize("rear_m, status", [(203.0, "target_green"), (202.99, "no_green_known")])
def test_the_leader_must_be_the_gap_floor_past_the_line(rear_m, status):
    # it clears when rear - gap_floor 2.5 >= d_pass 200.5, i.e. rear >= 203 m
    assert plan_signal(0.0, 0.0, 10.0, SPAT, _const_leader(0.0, rear_m, 0.0), P).status == status


def test_a_moving_leader_or_an_absent_one_does_not_block():
    # rear at 100 + 10 t: 495 m at 39.5 s
    assert plan_signal(0.0, 0.0, 10.0, SPAT, _const_leader(0.0, 100.0, 10.0), P).status == "target_green"
    # a standing leader that is gone after 2 s: not present at 39.5 s
    gone = _const_leader(0.0, 195.0, 0.0, present=np.arange(21) < 4)
    plan = plan_signal(0.0, 0.0, 10.0, SPAT, gone, P)
    assert plan.status == "target_green" and plan.v_optimal_mps == pytest.approx(200.5 / 39.5)


def test_a_blocked_green_moves_the_target_to_the_next_one():
    # greens 10-40 and 90-120; the leader (sampled 0-100 s) stands at 195 m until 50 s and drives
    # at 10 m/s after: at 39.5 s it blocks the first green, at 119.5 s it is at
    # 195 + 500 + 10 * 19.5 = 890 m (extrapolated), so the second is the target:
    # v_optimal = 200.5 / 119.5 = 1.6778 m/s
    spat = SpatInfo(200.0, SPAT.phases + (PhaseInterval(GREEN, 90.0, 120.0),))
    ts = np.arange(0.0, 100.5, 0.5)
    pos = 195.0 + 10.0 * np.maximum(ts - 50.0, 0.0)
    leader = PrecedingTrajectory(ts, pos, np.where(ts >= 50.0, 10.0, 0.0), np.zeros(ts.size))
    plan = plan_signal(0.0, 0.0, 10.0, spat, leader, P)
    assert plan.status == "target_green"
    assert plan.t_green_s == 90.0 and plan.t_red_s == 119.5
    assert plan.v_optimal_mps == pytest.approx(200.5 / 119.5, abs=1e-12)


# ---------------------------------------------------------------- unavoidable / no green known
def test_unavoidable_when_the_car_cannot_stop_before_the_green_starts():
    # CAV 10 m before the line at 15 m/s, red until 10 s: full braking covers
    # 0.5 (15 + 12.75 + 10.5 + 8.25 + 6 + 3.75 + 1.5) = 28.875 m -> 218.875 m > 199.95
    plan = plan_signal(0.0, 190.0, 15.0, SPAT, None, P)
    assert plan.status == "unavoidable"
    assert plan.reason == "cannot stop before the line before the green starts"
    # t_green = the green start, t_red = the green end (not the critical time)
    assert plan.t_green_s == 10.0 and plan.t_red_s == 40.0
    assert plan.v_optimal_mps == 0.0 and not plan.ramp_up
    np.testing.assert_array_equal(plan.v_lower_mps, np.zeros(N))


def test_unavoidable_when_there_is_no_green_and_no_stopping():
    spat = SpatInfo(200.0, (PhaseInterval(RED, 0.0, 60.0),))
    plan = plan_signal(0.0, 190.0, 15.0, spat, None, P)
    assert plan.status == "unavoidable"
    assert plan.reason == "no reachable green and cannot stop before the line"
    assert plan.t_green_s == 60.0 and plan.t_red_s is None       # hold until the known end


def test_stopping_inside_the_margin_moves_the_stop_position():
    # braking from 15 m/s covers 28.875 m: from 170.825 m it ends at 199.7 m, inside the
    # 0.5 m margin (199.5) but before the line (199.95): stop at 199.7 + 0.01 = 199.71
    plan = plan_signal(0.0, 170.825, 15.0, SPAT, None, P)
    assert plan.status == "target_green"
    assert plan.stop_position_m == pytest.approx(199.71, abs=1e-9)
    spat = SpatInfo(200.0, (PhaseInterval(RED, 0.0, 60.0),))
    held = plan_signal(0.0, 170.825, 15.0, spat, None, P)
    assert held.status == "no_green_known" and held.stop_position_m == pytest.approx(199.71, abs=1e-9)


def test_no_green_known_without_phases_holds_for_the_horizon():
    # no phase known: hold until t0 + horizon (10 s); braking from 10 m/s ends at 13.75 m
    plan = plan_signal(3.0, 0.0, 10.0, SpatInfo(200.0), None, P)
    assert plan.status == "no_green_known"
    assert plan.t_green_s == pytest.approx(13.0) and plan.t_red_s is None
    assert plan.stop_position_m == pytest.approx(199.5)
    assert plan.reason.startswith("no reachable green in the known phases")


def test_only_past_greens_count_as_no_green_known():
    # the green ended at 20 s, now is 25 s; the known plan ends at 50 s > 25 + 10
    spat = SpatInfo(200.0, (PhaseInterval(GREEN, 0.0, 20.0), PhaseInterval(RED, 20.0, 50.0)))
    plan = plan_signal(25.0, 0.0, 10.0, spat, None, P)
    assert plan.status == "no_green_known" and plan.t_green_s == 50.0


# ---------------------------------------------------------------- queue-aware arrival
def test_the_arrival_target_waits_for_the_queue_in_front():
    """At 0 m, 10 m/s, the line 200 m ahead, green from 10 s: with no queue the target is
    green onset or free flow (ramp 1.5 m/s^2: 3.333 s and 41.67 m to 15 m/s, then
    158.83 m / 15 = 10.589 s: 13.922 s, + 1 s buffer); behind 6 standing vehicles the
    queue clears at
    10 + 4.551 + 3.077 + 2.885 = 20.51 s, and the target is 21.51 s, with a glide speed
    of 200.5 m / 21.51 s."""
    free = plan_signal(0.0, 0.0, 10.0, SPAT, None, P)
    assert free.arrival_time_s == pytest.approx(14.922, abs=1e-3)
    assert free.queue_clear_s is None
    queued = plan_signal(0.0, 0.0, 10.0, SPAT, None, P, vehicles_ahead=6.0)
    assert queued.queue_clear_s == pytest.approx(20.513, abs=1e-3)
    assert queued.arrival_time_s == pytest.approx(21.513, abs=1e-3)
    assert queued.glide_speed_mps == pytest.approx(200.5 / 21.513, abs=1e-3)
    # the same constraints otherwise (eqspdspat, eqdsig come from SPaT alone)
    assert queued.t_green_s == free.t_green_s and queued.t_red_s == free.t_red_s
    assert np.array_equal(queued.v_lower_mps, free.v_lower_mps)
    off = plan_signal(0.0, 0.0, 10.0, SPAT, None, dataclasses.replace(P, queue_aware_arrival=False),
                      vehicles_ahead=6.0)
    assert off.arrival_time_s == free.arrival_time_s and off.glide_speed_mps is None
