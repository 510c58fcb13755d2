"""ecolc_controller.supervisor: optimal / hold / fallback decisions (moved from test_safe_law)."""
import dataclasses
import math

import numpy as np
import pytest

from ecolc_controller import mpc as mpc_module
from ecolc_controller.mpc import EcoMpc
from ecolc_controller.mpc_types import MpcInput
from ecolc_model.signal import GREEN, RED, PhaseInterval, SpatInfo
from ecolc_controller.supervisor import FALLBACK, FILTERED, HOLD, OPTIMAL, ControlSupervisor, InputAges
from helpers.control_cases import FRESH, PT, SOLVER_ENTRY, SUP, S, _ego, _solve, patch_solver


@pytest.mark.parametrize("solver", ["slsqp", "sqp"])
def test_solver_failure_falls_back_then_recovers(monkeypatch, solver):
    mpc, sup = EcoMpc(dataclasses.replace(PT, solver=solver)), ControlSupervisor(SUP)
    d = sup.decide(0.0, _ego(0.0, gap=40.0, vl=15.0), FRESH, _solve(mpc, 0.0))
    assert d.mode == OPTIMAL and d.reason == ""

    def make_failing(real):
        def failing(*args, **kwargs):
            out = real(*args, **kwargs)
            out.success, out.status, out.message = False, 4, "Inequality constraints incompatible"
            return out
        return failing
    real = patch_solver(monkeypatch, solver, make_failing)
    held = sup._plan[2]     # the accepted plan's step at t = 1 s
    res = _solve(mpc, 1.0)
    d = sup.decide(1.0, _ego(1.0, gap=40.0, vl=15.0), FRESH, res)
    # a minimal intervention, not a reflex brake: a failed solve's output is no plan, so
    # the accepted plan's step of now is held through the filter (the state is safe)
    assert d.mode == FILTERED and "solver failed" in d.reason and d.cause == "solver"
    assert d.accel_mps2 == pytest.approx(held)
    assert math.isfinite(d.accel_mps2) and d.planned_accels_mps2.size == 20
    # the filtered plan is held on the intermediate step, through the filter again
    d = sup.decide(1.5, _ego(1.5, gap=40.0, vl=15.0), FRESH, None)
    assert d.mode == HOLD and d.accel_mps2 == pytest.approx(sup._plan[1])

    monkeypatch.setattr(mpc_module, SOLVER_ENTRY[solver], real)
    d = sup.decide(2.0, _ego(2.0, gap=40.0, vl=15.0), FRESH, _solve(mpc, 2.0))
    assert d.mode == OPTIMAL
    d = sup.decide(2.5, _ego(2.5, gap=40.0, vl=15.0), FRESH, None)
    assert d.mode == HOLD and d.accel_mps2 == pytest.approx(sup._plan[1])
    assert sup.n_fallback == 0 and sup.n_filtered == 1


@pytest.mark.parametrize("solver", ["slsqp", "sqp"])
def test_solver_exception_falls_back(monkeypatch, solver):
    def make_boom(real):
        def boom(*args, **kwargs):
            raise ValueError("synthetic solver crash")
        return boom
    patch_solver(monkeypatch, solver, make_boom)
    sup = ControlSupervisor(SUP)
    mpc = EcoMpc(dataclasses.replace(PT, solver=solver))
    d = sup.decide(0.0, _ego(0.0), FRESH, mpc.solve(MpcInput(0.0, 0.0, 15.0)))
    assert d.mode == FILTERED and "synthetic" in d.reason and d.cause == "solver"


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


def test_a_spat_newer_than_the_ego_state_is_fresh():
    """A late-answered ego state (its prediction waited for) meets the next step's SPaT:
    judged on its own stamp that SPaT is fresh, not stale."""
    spat = SpatInfo(200.0, (PhaseInterval(GREEN, -5.0, 60.0),))
    mpc, sup = EcoMpc(PT), ControlSupervisor(SUP)
    res = mpc.solve(MpcInput(0.0, 0.0, 12.0, 0.0, spat=spat))
    d = sup.decide(0.0, _ego(0.0, v=12.0), InputAges(0.1, 0.0, -0.5), res, spat)
    assert d.mode == OPTIMAL and "SPaT" not in d.reason
