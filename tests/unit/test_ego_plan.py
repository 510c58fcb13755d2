"""ecolc_predictor.ego_plan: the CAV's future position along its last plan, at
hand-computed values (the MPC's Euler steps: x += v dt, then v += a dt)."""
import pytest

from ecolc_predictor.ego_plan import EgoPlan, ego_position_at


def test_a_braking_plan_against_constant_speed():
    # the command of the step before (stamp -0.5 s): -2 m/s^2 from t = 0 on, steps of 0.5 s:
    # 100 + 5 + 4.5 + 4 + 3.5 + 3 + 2.5 = 122.5 m at t = 3 s; at constant speed 130 m
    plan = EgoPlan.from_command(-0.5, 0.5, [-2.0] * 20)
    assert ego_position_at(100.0, 10.0, 0.0, 3.0, plan) == pytest.approx(122.5)
    assert ego_position_at(100.0, 10.0, 0.0, 3.0, None) == pytest.approx(130.0)
    # between steps: 1.25 s = 5 + 4.5 + 0.25 * 8 (the speed from t = 1 s)
    assert ego_position_at(100.0, 10.0, 0.0, 1.25, plan) == pytest.approx(111.5)


def test_a_plan_that_stops_the_cav_stays_stopped():
    plan = EgoPlan.from_command(0.0, 0.5, [-4.0] * 20)      # 2 m/s -> 0 in the first step
    assert ego_position_at(0.0, 2.0, 0.0, 5.0, plan) == pytest.approx(1.0)


def test_a_plan_from_after_the_measurement_is_not_used():
    plan = EgoPlan.from_command(1.0, 0.5, [-2.0] * 20)
    assert ego_position_at(0.0, 10.0, 0.0, 2.0, plan) == pytest.approx(20.0)


def test_a_plan_that_ends_holds_its_last_speed():
    plan = EgoPlan.from_command(0.0, 0.5, [1.0, 1.0])      # +1 m/s over the first second
    # x: 0 -> 5 (v 10) -> 10.25 (v 10.5) -> then 11 m/s: 10.25 + 11 * 1.0 at t = 2 s
    assert ego_position_at(0.0, 10.0, 0.0, 2.0, plan) == pytest.approx(21.25)
    assert EgoPlan.from_command(0.0, 0.5, []) is None
    assert EgoPlan.from_command(0.0, 0.5, [float("nan")]) is None
