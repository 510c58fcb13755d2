"""Fallback safe law, plan post-check and the optimal/fallback/hold supervisor."""
import dataclasses
import math

import numpy as np
import pytest

from ecolc_controller import mpc as mpc_module
from ecolc_controller.mpc import (GREEN, RED, YELLOW, EcoMpc, MpcInput, PhaseInterval,
                                  PrecedingTrajectory, SpatInfo)
from ecolc_controller.mpc_params import MpcParams
from ecolc_controller.plan_check import EgoMeasurement, PlanCheckParams, check_plan
from ecolc_controller.safe_law import (SafeLawParams, brake_safe_speed, can_stop_before,
                                       safe_acceleration, safe_law_plan)
from ecolc_controller.supervisor import (FALLBACK, HOLD, OPTIMAL, ControlSupervisor,
                                         InputAges, SupervisorParams)

S = SafeLawParams()
DT = S.dt_s
PT = MpcParams(timeout_s=5.0)
SUP = SupervisorParams(check=PlanCheckParams(solve_timeout_s=5.0))
FRESH = InputAges(prediction_s=0.1, ego_s=0.0, spat_s=0.1)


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


def test_brake_safe_speed_condition():
    # after the step the CAV can stop behind a worst-case-braking leader, keeping d_min
    for gap, vl, v in ((30.0, 15.0, 15.0), (10.0, 5.0, 12.0), (6.0, 0.0, 2.0)):
        v1 = brake_safe_speed(gap, vl, v, S)
        adv = max(v1, v) * DT
        assert gap + vl ** 2 / (2 * S.leader_decel_mps2) - adv - v1 ** 2 / (
            2 * S.ego_decel_mps2) >= S.gap_min_m - 1e-9
    assert brake_safe_speed(1.0, 0.0, 5.0, S) == 0.0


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


# --------------------------------------------------------------------------- helpers
def _ego(t, x=0.0, v=15.0, gap=None, vl=None):
    if gap is None:
        return EgoMeasurement(t, x, v, 0.0)
    return EgoMeasurement(t, x, v, 0.0, True, gap, vl)


def _leader_traj(t, gap, vl, length=5.0, x=0.0):
    ts = t + 0.5 * np.arange(21)
    return PrecedingTrajectory(ts, x + gap + length + vl * (ts - t), np.full(21, vl),
                               np.zeros(21), length_m=length)


def _solve(mpc, t, gap=40.0, vl=15.0, v=15.0, spat=None):
    return mpc.solve(MpcInput(t, 0.0, v, 0.0, leader=_leader_traj(t, gap, vl), spat=spat))


# --------------------------------------------------------------------------- post-check
def test_check_rejects_plan_closing_on_measured_leader():
    res = EcoMpc(PT).solve(MpcInput(0.0, 0.0, 15.0, 0.0))  # plan made without the leader
    assert res.success
    ok = check_plan(res, _ego(0.0), None, SUP.check)
    assert ok.ok
    bad = check_plan(res, _ego(0.0, gap=8.0, vl=0.0), None, SUP.check)
    assert not bad.ok and "gap" in bad.reason


def test_check_rejects_crossing_on_red():
    res = EcoMpc(PT).solve(MpcInput(0.0, 0.0, 15.0, 0.0))  # cruises through x = 50 m
    red = SpatInfo(50.0, (PhaseInterval(RED, -10.0, 30.0),))
    chk = check_plan(res, _ego(0.0), red, SUP.check)
    assert not chk.ok and "stop line" in chk.reason
    green = SpatInfo(50.0, (PhaseInterval(GREEN, -10.0, 30.0),))
    assert check_plan(res, _ego(0.0), green, SUP.check).ok


def test_check_rejects_nan_and_slow_plans():
    res = EcoMpc(PT).solve(MpcInput(0.0, 0.0, 15.0, 0.0))
    slow = dataclasses.replace(res, solve_time_s=10.0)
    assert not check_plan(slow, _ego(0.0), None, SUP.check).ok
    broken = dataclasses.replace(res, accels_mps2=np.full(20, np.nan))
    assert not check_plan(broken, _ego(0.0), None, SUP.check).ok
    assert not check_plan(None, _ego(0.0), None, SUP.check).ok


# --------------------------------------------------------------------------- supervisor
def test_solver_failure_falls_back_then_recovers(monkeypatch):
    mpc, sup = EcoMpc(PT), ControlSupervisor(SUP)
    d = sup.decide(0.0, _ego(0.0, gap=40.0, vl=15.0), FRESH, _solve(mpc, 0.0))
    assert d.mode == OPTIMAL and d.reason == ""

    real = mpc_module.minimize

    def failing(*args, **kwargs):
        out = real(*args, **kwargs)
        out.success, out.status, out.message = False, 4, "Inequality constraints incompatible"
        return out
    monkeypatch.setattr(mpc_module, "minimize", failing)
    d = sup.decide(1.0, _ego(1.0, gap=40.0, vl=15.0), FRESH, _solve(mpc, 1.0))
    assert d.mode == FALLBACK and "solver failed" in d.reason
    assert math.isfinite(d.accel_mps2) and d.planned_accels_mps2.size == 20
    # no new plan on the intermediate step: nothing to hold while in fallback
    d = sup.decide(1.5, _ego(1.5, gap=40.0, vl=15.0), FRESH, None)
    assert d.mode == FALLBACK

    monkeypatch.setattr(mpc_module, "minimize", real)
    d = sup.decide(2.0, _ego(2.0, gap=40.0, vl=15.0), FRESH, _solve(mpc, 2.0))
    assert d.mode == OPTIMAL
    d = sup.decide(2.5, _ego(2.5, gap=40.0, vl=15.0), FRESH, None)
    assert d.mode == HOLD and d.accel_mps2 == pytest.approx(sup._plan[1])
    assert sup.n_fallback == 2


def test_solver_exception_falls_back(monkeypatch):
    def boom(*args, **kwargs):
        raise ValueError("synthetic SLSQP crash")
    monkeypatch.setattr(mpc_module, "minimize", boom)
    sup = ControlSupervisor(SUP)
    d = sup.decide(0.0, _ego(0.0), FRESH, EcoMpc(PT).solve(MpcInput(0.0, 0.0, 15.0)))
    assert d.mode == FALLBACK and "synthetic" in d.reason


def test_stale_prediction_falls_back_and_recovers():
    mpc, sup = EcoMpc(PT), ControlSupervisor(SUP)
    res = _solve(mpc, 0.0)
    d = sup.decide(0.0, _ego(0.0, gap=40.0, vl=15.0), InputAges(5.0, 0.0, None), res)
    assert d.mode == FALLBACK and "prediction stale" in d.reason
    d = sup.decide(0.5, _ego(0.5, gap=40.0, vl=15.0), InputAges(None, 0.0, None), None)
    assert d.mode == FALLBACK and "prediction" in d.reason
    d = sup.decide(1.0, _ego(1.0, gap=40.0, vl=15.0), FRESH, _solve(mpc, 1.0))
    assert d.mode == OPTIMAL


def test_stale_spat_near_the_line_falls_back_and_stops():
    spat = SpatInfo(60.0, (PhaseInterval(RED, -5.0, 20.0), PhaseInterval(GREEN, 20.0, 40.0)))
    mpc, sup = EcoMpc(PT), ControlSupervisor(SUP)
    res = mpc.solve(MpcInput(0.0, 0.0, 12.0, 0.0, spat=spat))
    d = sup.decide(0.0, _ego(0.0, v=12.0), InputAges(0.1, 0.0, 9.0), res, spat)
    assert d.mode == FALLBACK and "SPaT" in d.reason
    assert d.accel_mps2 < 0.0  # unknown signal state: stop before the line
    d = sup.decide(1.0, _ego(1.0, v=12.0), FRESH,
                   mpc.solve(MpcInput(1.0, 0.0, 12.0, 0.0, spat=spat)), spat)
    assert d.mode == OPTIMAL


def test_stale_ego_holds_the_last_plan_then_brakes():
    mpc, sup = EcoMpc(PT), ControlSupervisor(SUP)
    d = sup.decide(0.0, _ego(0.0), FRESH, mpc.solve(MpcInput(0.0, 0.0, 15.0)))
    assert d.mode == OPTIMAL
    stale = InputAges(0.1, 3.0, 0.1)
    d = sup.decide(0.5, _ego(0.5), stale, None)
    assert d.mode == HOLD and "ego" in d.reason
    d = sup.decide(5.0, _ego(5.0), stale, None)  # the plan is too old to hold
    assert d.mode == FALLBACK and d.accel_mps2 < 0.0


def test_unsafe_plan_is_replaced_by_the_safe_law():
    # the prediction says the leader keeps 15 m/s, the sensor sees it standing 12 m ahead
    mpc, sup = EcoMpc(PT), ControlSupervisor(SUP)
    res = _solve(mpc, 0.0, gap=40.0, vl=15.0)
    d = sup.decide(0.0, _ego(0.0, gap=12.0, vl=0.0), FRESH, res)
    assert d.mode == FALLBACK and "leader" in d.reason
    assert d.accel_mps2 == pytest.approx(S.accel_min_mps2)


@pytest.mark.parametrize("field,value", [("speed_mps", float("nan")),
                                         ("position_m", float("inf")),
                                         ("gap_m", float("nan")),
                                         ("leader_speed_mps", float("nan"))])
def test_nan_measurements_never_raise(field, value):
    mpc, sup = EcoMpc(PT), ControlSupervisor(SUP)
    res = _solve(mpc, 0.0)
    ego = dataclasses.replace(_ego(0.0, gap=40.0, vl=15.0), **{field: value})
    d = sup.decide(0.0, ego, FRESH, res)
    assert d.mode in (FALLBACK, HOLD) and math.isfinite(d.accel_mps2)
    assert S.accel_min_mps2 <= d.accel_mps2 <= S.accel_max_mps2


def test_nan_ages_spat_and_result_never_raise():
    sup = ControlSupervisor(SUP)
    nan = float("nan")
    bad_spat = SpatInfo(nan, (PhaseInterval(RED, 0.0, 10.0),))
    res = EcoMpc(PT).solve(MpcInput(0.0, 0.0, 15.0))
    res_nan = dataclasses.replace(res, accels_mps2=np.full(20, nan), max_violation=nan)
    for ages in (InputAges(nan, nan, nan), InputAges(0.1, 0.0, nan)):
        for r in (res, res_nan, None):
            d = sup.decide(0.0, _ego(0.0), ages, r, bad_spat)
            assert math.isfinite(d.accel_mps2)
    d = sup.decide(nan, _ego(nan), FRESH, res)
    assert math.isfinite(d.accel_mps2) and d.mode == FALLBACK
