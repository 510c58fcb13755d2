"""Unit tests of the optional precision changes of the lane-change model
(LaneChangeParams.reset_carried_memory_on_change, LaneChangeParams.gap_check)."""

from dataclasses import replace

import numpy as np
import pytest

from ecolc_model import lane_change as lcm
from ecolc_model import lane_change_equations as lce
from ecolc_model import lane_change_vehicles as lcv
from functools import partial

from ecolc_model import params as _params
from ecolc_model.params import CellModelParams

# these tests are about the paper's LC model (the default variant is "lc2013")
LaneChangeParams = partial(_params.LaneChangeParams, variant="paper")
from ecolc_model.reports import VehicleReport

P = CellModelParams()
# the paper's worked example: v_max 20 m/s, tau 0.9 s, b 4.5 m/s^2 -> 0.23245 per step
EX = LaneChangeParams(threshold=2.0, v_max_mps=20.0, reaction_time_s=0.9, decel_mps2=4.5)
STEP_BENEFIT = (20.0 - (-4.05 + np.sqrt(4.05 ** 2 + 15.0 ** 2 + 2 * 4.5 * 15.0))) / 20.0   # 0.23245


def _veh(lanes, positions, speeds, memory):
    n = len(lanes)
    return lcv.Vehicles(np.asarray(lanes, np.int64), np.asarray(positions, float),
                        np.asarray(speeds, float), np.asarray([""] * n, dtype=object),
                        np.zeros(n, bool), np.asarray(memory, float)).sorted()


def _index(veh, lane, pos):
    return int(np.nonzero((veh.lane == lane) & (veh.position_m == pos))[0][0])


# ----------------------------------------------------------------------------- carried memory

def _empty_state():
    return np.zeros((2, 57)), np.full((2, 57), 15.0)


def test_memory_handed_to_next_call_is_reset_after_a_change_now():
    # A (lane 0, x=100, memory 1.9 towards lane 1) behind B (gap 15 m, 15 m/s), lane 1
    # empty: step 0 gives 1.9 + 0.23245 = 2.13245 > 2 -> change now (k = 0)
    rho, v = _empty_state()
    veh = _veh([0, 0], [100.0, 120.0], [15.0, 15.0], [[0.0, 1.9], [0.0, 0.0]])
    old = lcm.predict_with_lane_changes(rho, v, P, EX, vehicles=veh)
    assert [(e.time_s, e.position_m, e.to_lane) for e in old.events] == [(0.0, 100.0, 1)]
    # the vehicles handed to the next call are those at t0: A still in lane 0
    assert list(old.vehicles_t0.lane) == [0, 0] and list(veh.lane) == [0, 0]
    a = _index(old.vehicles_t0, 0, 100.0)
    assert old.vehicles_t0.memory[a, 1] == pytest.approx(1.9 + STEP_BENEFIT)      # 2.13245
    new = lcm.predict_with_lane_changes(rho, v, P, replace(EX, reset_carried_memory_on_change=True),
                                        vehicles=veh)
    assert [(e.time_s, e.to_lane) for e in new.events] == [(0.0, 1)]             # same prediction
    a = _index(new.vehicles_t0, 0, 100.0)
    assert new.vehicles_t0.memory[a, 1] == 0.0


def test_predictor_does_not_repeat_an_unobserved_change_every_call():
    # CV "a" (lane 0, x=100, 15 m/s) reports a leader 15 m ahead at 15 m/s; lane 1 empty;
    # threshold 0.3: one step (0.232) is below, two (0.465) above.
    # call t=0: memory 0.232 at k=0, 0.465 at k=1 -> change at t=1 (k=1), nothing reset
    # call t=1: carried 0.232 -> 0.465 at k=0 -> change now (t=1); carried: 0.465 / 0
    # call t=2: old: 0.697 at k=0 -> change at t=2 again (the vehicle is still in lane 0)
    #           new: 0.232 at k=0, 0.465 at k=1 -> change at t=3
    rho, v = _empty_state()
    rep = [VehicleReport("a", 0, 100.0, 15.0, True, 15.0, 15.0)]
    first = {}
    for reset in (False, True):
        lc = replace(EX, threshold=0.3, reset_carried_memory_on_change=reset)
        pred = lcm.LaneChangePredictor(P, lc)
        times = []
        for t in (0.0, 1.0, 2.0):
            out = pred.predict(rho, v, t, reports=rep)
            times.append([e.time_s for e in out.events if e.vehicle_id == "a"])
        assert times[0] == [1.0] and times[1] == [1.0]
        first[reset] = times[2]
    assert first[False] == [2.0]
    assert first[True] == [3.0]


# ----------------------------------------------------------------------------- gap check

LC_GAP = LaneChangeParams(threshold=2.5, v_max_mps=15.0)


def _changes(veh, lc):
    dec = lcm.lane_change_step(veh, 2, P, lc)
    return [(int(veh.lane[i]), float(veh.position_m[i]), int(t)) for i, t in zip(dec.changer, dec.to_lane)]


def test_safe_speed_gap_check_blocks_a_fast_follower():
    # A: lane 0, x=100, 10 m/s, memory 3 > 2.5 towards lane 1; own leader at x=112
    # (gap 7 m, 5 m/s): v_safe = -4.05 + sqrt(16.4025 + 25 + 63) = 6.168 < 15 -> benefit > 0.
    # Lane 1: follower F at x=90 -> gap 100 - 5 - 90 = 5 m >= 2.5 (paper check passes).
    # F behind A: v_safe = -4.05 + sqrt(16.4025 + 10^2 + 2*4.5*5) = -4.05 + 12.704 = 8.654 m/s.
    v_safe_f = float(lce.safe_speed_mps(10.0, 5.0, LC_GAP, np.inf))
    assert v_safe_f == pytest.approx(8.654, abs=1e-3)
    for v_f, allowed in ((15.0, False), (8.0, True)):      # 15 > 8.654 unsafe; 8 <= 8.654 safe
        mem = [[0.0, 3.0], [0.0, 0.0], [0.0, 0.0]]
        veh = _veh([0, 0, 1], [100.0, 112.0, 90.0], [10.0, 5.0, v_f], mem)
        assert _changes(veh, LC_GAP) == [(0, 100.0, 1)]                          # paper: change
        veh = _veh([0, 0, 1], [100.0, 112.0, 90.0], [10.0, 5.0, v_f], mem)
        got = _changes(veh, replace(LC_GAP, gap_check="safe_speed"))
        assert got == ([(0, 100.0, 1)] if allowed else [])
        a = _index(veh, 0, 100.0)
        assert veh.memory[a, 1] > 3.0                  # postponed, the memory still grows


def test_safe_speed_gap_check_blocks_a_slow_target_leader_too_close():
    # A as above; lane 1 leader at x=115 (gap 10 m) at 2 m/s:
    # v_safe(lane 1) = -4.05 + sqrt(16.4025 + 4 + 90) = 6.457 > 6.168 (own lane) -> small
    # benefit, memory 3.019 > 2.5; gap 10 >= 2.5 passes the paper's check, but A cannot
    # keep 10 m/s behind that leader (6.457 < 10): blocked with "safe_speed".
    assert float(lce.safe_speed_mps(2.0, 10.0, LC_GAP, np.inf)) == pytest.approx(6.457, abs=1e-3)
    mem = [[0.0, 3.0], [0.0, 0.0], [0.0, 0.0]]
    veh = _veh([0, 0, 1], [100.0, 112.0, 115.0], [10.0, 5.0, 2.0], mem)
    assert _changes(veh, LC_GAP) == [(0, 100.0, 1)]
    veh = _veh([0, 0, 1], [100.0, 112.0, 115.0], [10.0, 5.0, 2.0], mem)
    assert _changes(veh, replace(LC_GAP, gap_check="safe_speed")) == []
    assert veh.memory[_index(veh, 0, 100.0), 1] == pytest.approx(3.0 + (6.457 - 6.168) / 15.0, abs=1e-3)


def test_gap_check_parameter_is_validated():
    with pytest.raises(ValueError):
        LaneChangeParams(gap_check="loose")
