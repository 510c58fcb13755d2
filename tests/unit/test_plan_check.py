"""ecolc_controller.plan_check: the post-check of an MPC plan (moved from test_safe_law)."""
import dataclasses

import numpy as np

from ecolc_controller.mpc import EcoMpc
from ecolc_controller.mpc_types import MpcInput
from ecolc_model.signal import GREEN, RED, PhaseInterval, SpatInfo
from ecolc_controller.plan_check import check_plan
from helpers.control_cases import PT, SUP, _ego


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
