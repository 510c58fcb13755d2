"""ecolc_controller.safe_law: the documented fallback (the post-check and the supervisor are
tested in test_plan_check and test_supervisor)."""
import math

import numpy as np
import pytest

from ecolc_model.signal import GREEN, RED, YELLOW
from ecolc_controller.safe_law import can_stop_before, safe_acceleration, safe_law_plan
from ecolc_controller.safe_set import stopping_room_m
from helpers.control_cases import DT, S


def step(x, v, a):
    v_new = max(v + a * DT, 0.0)
    return x + v_new * DT, v_new


# --------------------------------------------------------------------------- safe law
def test_bounded_and_never_exceeds_v0():
    for v in np.linspace(0.0, 16.0, 33):
        for gap in (None, 0.0, 3.0, 30.0, 200.0):
            a = safe_acceleration(v, gap, 10.0).accel_mps2
            assert S.accel_min_mps2 - 1e-12 <= a <= S.accel_max_mps2 + 1e-12
            assert v + a * DT <= max(S.speed_max_mps, v) + 1e-9
            assert v + a * DT >= -1e-9


def test_free_road_speeds_up_to_v0_and_stays():
    acc, spd = safe_law_plan(5.0, 60)
    assert np.all(spd <= S.speed_max_mps + 1e-9)
    assert spd[-1] == pytest.approx(S.speed_max_mps, abs=0.3)
    assert np.all(np.diff(spd) >= -1e-9)


def test_after_one_step_the_cav_is_inside_the_safe_set():
    # the law's leader term keeps R >= 0 after the step (both discretisations)
    for gap, vl, v in ((30.0, 15.0, 15.0), (10.0, 5.0, 12.0), (6.0, 0.0, 2.0)):
        a = safe_acceleration(v, gap, vl).accel_mps2
        v1 = max(v + a * DT, 0.0)
        adv = max(v1, v) * DT
        if stopping_room_m(gap, v, vl, S.safe_set) >= 0.0:
            assert stopping_room_m(gap - adv, v1, vl, S.safe_set) >= -1e-9
    assert safe_acceleration(5.0, 1.0, 0.0).accel_mps2 == S.accel_min_mps2  # nothing is safe: brake


def test_never_accelerates_toward_a_red_line_or_a_standing_queue():
    # far from a red light a plain IDM would speed up (116 m, 8 m/s); the law holds
    assert safe_acceleration(8.0, line_distance_m=116.0, line_state=RED).accel_mps2 <= 0.0
    assert safe_acceleration(8.0, line_distance_m=116.0, line_state="unknown").accel_mps2 <= 0.0
    assert safe_acceleration(8.0, line_distance_m=116.0, line_state=GREEN).accel_mps2 > 0.0
    # a standing leader 100 m ahead: no acceleration; a moving one: IDM may accelerate
    assert safe_acceleration(8.0, 100.0, 0.5).accel_mps2 <= 0.0
    assert safe_acceleration(8.0, 100.0, 12.0).accel_mps2 > 0.0


@pytest.mark.parametrize("decel", [3.0, 4.5])
def test_safe_law_alone_keeps_min_gap_behind_hard_braking_leader(decel):
    x, v = 0.0, 15.0
    xl, vl = 25.0, 15.0  # rear bumper, equilibrium gap d_min + h_min v0
    for k in range(60):
        if k >= 2:
            vl = max(vl - decel * DT, 0.0)
        xl += vl * DT
        a = safe_acceleration(v, xl - x, vl).accel_mps2
        x, v = step(x, v, a)
        assert xl - x >= S.gap_min_m - 1e-9, (k, xl - x)
    assert v == pytest.approx(0.0, abs=1e-3)


def test_stops_before_the_line_on_red_when_stoppable():
    line, x, v = 80.0, 0.0, 15.0
    assert can_stop_before(v, line - x)
    for _ in range(80):
        a = safe_acceleration(v, line_distance_m=line - x, line_state=RED).accel_mps2
        x, v = step(x, v, a)
        assert x <= line
    assert v == pytest.approx(0.0, abs=1e-6)
    assert line - x <= S.stop_margin_m + 0.5


def test_yellow_dilemma_proceeds_and_green_ignores_the_line():
    out = safe_acceleration(15.0, line_distance_m=10.0, line_state=YELLOW)
    assert not can_stop_before(15.0, 10.0) and out.accel_mps2 >= 0.0
    assert safe_acceleration(15.0, line_distance_m=30.0, line_state=GREEN).accel_mps2 >= 0.0
    assert safe_acceleration(15.0, line_distance_m=30.0, line_state=RED).accel_mps2 < -2.0


def test_nan_inputs_do_not_raise():
    nan = float("nan")
    out = safe_acceleration(nan, nan, nan, nan, None)
    assert math.isfinite(out.accel_mps2)
    out = safe_acceleration(10.0, nan, 10.0)  # broken gap: treated as zero gap
    assert out.accel_mps2 == S.accel_min_mps2
