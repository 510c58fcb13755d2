"""ecolc_controller.safety_filter: the least change to a candidate that keeps the safe set."""
import math

import pytest

from ecolc_controller.safe_law import SafeLawParams, safe_acceleration
from ecolc_controller.safe_set import max_safe_speed_after_step
from ecolc_controller.safety_filter import filter_acceleration, line_stop_accel_mps2

S = SafeLawParams()


def test_a_safe_candidate_is_kept():
    out = filter_acceleration(0.4, 10.0, 40.0, 10.0, p=S)
    assert out.accel_mps2 == 0.4 and out.limiter == "" and out.restorable


def test_an_unsafe_candidate_is_lowered_to_the_boundary_only():
    # 11 m/s, 12 m behind a 10 m/s leader: the plan's +0.3 would leave the set; by hand
    # L = 12 + 100/9 - 2.5 = 20.611; MPC: v'^2/9 + 0.25 v' <= L - 5.5 - 0.1406 -> v' = 10.537
    # (SUMO: v'^2/9 + 0.75 v' <= L - 0.1406 -> 10.61), so a = (10.537 - 11) / 0.5 = -0.926
    v, gap, vl = 11.0, 12.0, 10.0
    out = filter_acceleration(0.3, v, gap, vl, p=S)
    v_max = max_safe_speed_after_step(gap, vl, v, S.safe_set)
    assert out.limiter == "leader" and out.accel_mps2 == pytest.approx((v_max - v) / S.dt_s)
    assert out.accel_mps2 == pytest.approx(-0.926, abs=2e-3)
    # far milder than the safe law's reflex there (its IDM term brakes at a_min)
    assert safe_acceleration(v, gap, vl, p=S).accel_mps2 == S.accel_min_mps2


def test_nothing_mild_is_safe_after_a_hard_cut_in():
    out = filter_acceleration(0.0, 12.0, 3.0, 6.0, p=S)
    assert not out.restorable and out.accel_mps2 == S.accel_min_mps2


def test_line_stop_is_the_least_constant_deceleration_by_hand():
    # 10 m/s, line 60 m ahead, margin 1 m: room 59 - 2.5 = 56.5 m -> a = -100 / 113
    assert line_stop_accel_mps2(10.0, 60.0, S) == pytest.approx(-100.0 / 113.0)
    out = filter_acceleration(0.5, 10.0, line_distance_m=60.0, p=S)
    assert out.limiter == "stop_line" and out.accel_mps2 == pytest.approx(-100.0 / 113.0)
    assert not filter_acceleration(0.0, 15.0, line_distance_m=10.0, p=S).restorable


def test_non_finite_inputs_never_raise():
    nan = float("nan")
    out = filter_acceleration(nan, nan, nan, nan, p=S)
    assert math.isfinite(out.accel_mps2) and not out.restorable
    assert filter_acceleration(nan, 10.0, p=S).accel_mps2 == 0.0


def test_round_off_at_the_boundary_is_not_an_intervention():
    # a candidate that ends 0.5 mm inside the plan check's tolerance of the boundary
    v, gap, vl = 11.0, 12.0, 10.0
    a_edge = (max_safe_speed_after_step(gap + 0.0005, vl, v, S.safe_set) - v) / S.dt_s
    assert filter_acceleration(a_edge, v, gap, vl, p=S).limited
    out = filter_acceleration(a_edge, v, gap, vl, p=S, tolerance_m=1e-3)
    assert not out.limited and out.accel_mps2 == a_edge
