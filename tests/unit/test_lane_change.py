"""Unit tests of the lane-change model (ecolc_model.lane_change)."""

import numpy as np
import pytest

from ecolc_model import cell_model as cm
from ecolc_model import lane_change as lcm
from ecolc_model import lane_change_equations as lce
from ecolc_model import lane_change_vehicles as lcv
from helpers.lc_vehicles import vehicles as _veh
from functools import partial

from ecolc_model import params as _params
from ecolc_model.params import CellModelParams

# these tests are about the paper's LC model (the default variant is "lc2013")
LaneChangeParams = partial(_params.LaneChangeParams, variant="paper")
from ecolc_model.reports import VehicleReport

P = CellModelParams()
# the paper's worked example: free-flow speed 20 m/s, threshold 2
EX = LaneChangeParams(threshold=2.0, v_max_mps=20.0, reaction_time_s=0.9, decel_mps2=4.5)


def _index(veh, lane, pos):
    return int(np.nonzero((veh.lane == lane) & (veh.position_m == pos))[0][0])


def test_threshold_crossing_after_nine_steps_of_the_worked_example():
    # A (lane 0, x=100) behind B (gap 15 m, 15 m/s); lane 1 empty
    veh = _veh([0, 0], [100.0, 120.0], [15.0, 15.0])
    a = _index(veh, 0, 100.0)
    for step in range(1, 12):
        dec = lcm.lane_change_step(veh, 2, P, EX)
        if step < 9:                       # 8 * 0.2324 = 1.86 < 2
            assert dec.changer.size == 0
            assert veh.memory[a, 1] == pytest.approx(0.23245 * step, abs=1e-4)
        else:                              # 9 * 0.2324 = 2.09 > 2
            assert list(dec.changer) == [a] and list(dec.to_lane) == [1]
            break
    assert step == 9
    assert veh.memory[:, 0].max() == 0.0   # lane 0 has no right-hand lane
    b = _index(veh, 0, 120.0)
    assert veh.memory[b, 1] == 0.0         # the free leader has nothing to gain


def test_memory_is_halved_when_the_target_lane_is_slower():
    veh = _veh([0, 0], [100.0, 120.0], [15.0, 15.0])
    for _ in range(5):
        lcm.lane_change_step(veh, 2, P, EX)
    a = _index(veh, 0, 100.0)
    m5 = veh.memory[a, 1]
    assert m5 == pytest.approx(5 * 0.23245, abs=1e-3)
    # a slow vehicle appears in lane 1 just ahead of A: v_safe(target) < v_safe(current)
    mem = veh.memory.copy()
    veh2 = lcv.Vehicles.concat([veh, _veh([1], [110.0], [5.0])])
    veh2.memory[:len(veh)] = mem
    veh2 = veh2.sorted()
    a2 = _index(veh2, 0, 100.0)
    lcm.lane_change_step(veh2, 2, P, EX)
    assert veh2.memory[a2, 1] == pytest.approx(m5 / 2)
    lcm.lane_change_step(veh2, 2, P, EX)
    assert veh2.memory[a2, 1] == pytest.approx(m5 / 4)


def test_gap_check_postpones_until_space_is_free():
    # D (lane 1, front at 98 m) overlaps A's footprint [100-5-2.5, 100+2.5]
    veh = _veh([0, 0, 1], [100.0, 120.0, 98.0], [15.0, 15.0, 15.0])
    a = _index(veh, 0, 100.0)
    for _ in range(10):
        assert lcm.lane_change_step(veh, 2, P, EX).changer.size == 0
    assert veh.memory[a, 1] > EX.threshold          # wants to change, has to wait
    # D drops back to 90 m: 100 - 5 - 90 = 5 >= 2.5 -> the change happens at the next step
    mem = veh.memory.copy()
    moved = lcv.Vehicles(veh.lane, np.where(veh.lane == 1, 90.0, veh.position_m), veh.speed_mps,
                         veh.vehicle_id, veh.measured, mem).sorted()
    dec = lcm.lane_change_step(moved, 2, P, EX)
    assert [moved.position_m[i] for i in dec.changer] == [100.0] and list(dec.to_lane) == [1]


def test_postponed_change_is_dropped_if_memory_falls_below_threshold():
    veh = _veh([0, 0, 1], [100.0, 120.0, 98.0], [15.0, 15.0, 15.0])
    for _ in range(9):
        lcm.lane_change_step(veh, 2, P, EX)
    # B accelerates away: no more benefit, memory halves below the threshold
    veh.position_m[veh.position_m == 120.0] = 400.0
    veh = veh.sorted()
    lcm.lane_change_step(veh, 2, P, EX)
    veh.position_m[veh.lane == 1] = 50.0             # gap is free now
    assert lcm.lane_change_step(veh, 2, P, EX).changer.size == 0


def test_three_lanes_middle_vehicle_picks_the_better_side():
    # A in lane 1 behind a slow leader; lane 0 has a leader at 17 m/s 20 m ahead, lane 2 is free
    veh = _veh([1, 1, 0, 2], [100.0, 120.0, 125.0, 300.0], [15.0, 15.0, 17.0, 20.0])
    a = _index(veh, 1, 100.0)
    changed = None
    for _ in range(15):
        dec = lcm.lane_change_step(veh, 3, P, EX)
        if dec.changer.size:
            changed = dict(zip(dec.changer.tolist(), dec.to_lane.tolist()))
            break
    assert changed == {a: 2}
    assert 0.0 < veh.memory[a, 0] < veh.memory[a, 1]  # both sides beneficial, left more
    top = _index(veh, 2, 300.0)
    assert veh.memory[top, 1] == 0.0                  # no lane 3


def _slow_lane_state(n_lanes=2):
    rho = np.full((n_lanes, 57), 0.02)
    v = np.full((n_lanes, 57), 15.0)
    rho[0, 15:30] = 0.07
    v[0, 15:31] = 6.0
    return rho, v


def test_predicted_events_turn_into_lane_change_density():
    rho, v = _slow_lane_state()
    out = lcm.predict_with_lane_changes(rho, v, P, LaneChangeParams(), t0_s=100.0)
    assert out.rho.shape == (10, 2, 57) and out.rho_lc.shape == (10, 2, 57)
    assert out.events, "the slow lane must produce a lane change"
    for ev in out.events:
        assert (ev.from_lane, ev.to_lane) == (0, 1)
        assert 100.0 <= ev.time_s <= 106.0 + 1e-9        # LC horizon 6 s
        k = int(round(ev.time_s - 100.0))
        j = int(ev.position_m // 15.0)
        assert out.rho_lc[k, 1, j] == pytest.approx(1 / 15)   # alpha = dt / 1 s = 1
        assert out.rho_lc[k, 0, j] == pytest.approx(-1 / 15)
    np.testing.assert_allclose(out.rho_lc.sum(axis=1), 0.0, atol=1e-15)
    base = cm.rollout(rho, v, P, horizon_s=10.0, dt_s=1.0)
    k0 = int(round(out.events[0].time_s - 100.0))
    assert cm.vehicle_count(out.rho[k0], P)[1] > cm.vehicle_count(base.rho[k0], P)[1]


def test_no_lane_changes_on_homogeneous_road():
    rho = np.full((2, 57), 0.03)
    v = np.full((2, 57), 15.0)
    out = lcm.predict_with_lane_changes(rho, v, P, LaneChangeParams())
    assert out.events == [] and not out.rho_lc.any()
    base = cm.rollout(rho, v, P, horizon_s=10.0, dt_s=1.0)
    assert np.array_equal(out.rho, base.rho) and np.array_equal(out.v, base.v)


def test_v2v_reports_name_the_changing_vehicles_and_frozen_ids_never_change():
    rho, v = _slow_lane_state()
    plain = lcv.locate_vehicles(rho, v, P, LaneChangeParams())
    lane0 = np.nonzero(plain.lane == 0)[0]
    reps = [VehicleReport(f"cv{i}", 0, float(plain.position_m[i]), float(plain.speed_mps[i]))
            for i in lane0]
    located = lcv.locate_vehicles(rho, v, P, LaneChangeParams(), reports=reps)
    assert len(located) == len(plain)                       # replaced, not added
    assert located.measured.sum() == len(reps)
    named = lcm.predict_with_lane_changes(rho, v, P, LaneChangeParams(), reports=reps)
    assert named.events and all(e.vehicle_id.startswith("cv") for e in named.events)
    frozen = lcm.predict_with_lane_changes(rho, v, P, LaneChangeParams(), reports=reps,
                                           frozen_ids={r.vehicle_id for r in reps})
    assert frozen.events == []


def test_predictor_carries_benefit_memory_between_calls():
    rho, v = _slow_lane_state()
    rep = [VehicleReport("cv1", 0, 300.0, 6.0, True, 8.0, 6.0)]
    pred = lcm.LaneChangePredictor(P, LaneChangeParams(threshold=100.0))   # never crosses
    m = []
    for t in (0.0, 1.0, 2.0):
        out = pred.predict(rho, v, t, reports=rep)
        i = list(out.vehicles_t0.vehicle_id).index("cv1")
        m.append(out.vehicles_t0.memory[i, 1])
    assert 0.0 < m[0] < m[1] < m[2]
    assert m[1] == pytest.approx(2 * m[0]) and m[2] == pytest.approx(3 * m[0])
    pred.reset()
    out = pred.predict(rho, v, 3.0, reports=rep)
    i = list(out.vehicles_t0.vehicle_id).index("cv1")
    assert out.vehicles_t0.memory[i, 1] == pytest.approx(m[0])


def test_three_lane_prediction_runs_and_conserves_lane_change_flow():
    rho, v = _slow_lane_state(3)
    out = lcm.predict_with_lane_changes(rho, v, P, LaneChangeParams())
    assert out.rho.shape == (10, 3, 57)
    assert all(0 <= e.to_lane < 3 and abs(e.to_lane - e.from_lane) == 1 for e in out.events)
    np.testing.assert_allclose(out.rho_lc.sum(axis=1), 0.0, atol=1e-15)
    assert np.isfinite(out.rho).all() and out.rho.max() <= P.rho_jam_veh_per_m


def test_one_lane_is_rejected():
    with pytest.raises(ValueError):
        lcm.predict_with_lane_changes(np.zeros((1, 5)), np.zeros((1, 5)), P, LaneChangeParams())


def test_low_probability_event_changes_predicted_speeds_less():
    """probability_gating: rho_LC of an event is scaled by its probability (hand value
    p / dx), so a low-probability cut-in changes the predicted cell speeds less than a
    high-probability one; without gating both count fully."""
    n_lanes, n_cells, k_steps = 2, 10, 4
    rho = np.full((n_lanes, n_cells), 0.03)
    v = np.full((n_lanes, n_cells), 12.0)
    lc = _params.LaneChangeParams(variant="lc2013")
    assert lc.probability_gating

    def speeds(prob, params=lc):
        ev = lcm.LaneChangeEvent(0.0, 100.0, 0, 1, 6.0, probability=prob)   # a slow entrant
        r, vl = lce.events_to_lane_change_density([ev], n_lanes, n_cells, k_steps, 1.0, lc_params=params)
        out = cm.rollout(rho, v, P, horizon_s=float(k_steps), dt_s=1.0, rho_lc_steps=r, v_lc_steps=vl)
        return r, out.v

    base = cm.rollout(rho, v, P, horizon_s=float(k_steps), dt_s=1.0).v
    r_lo, v_lo = speeds(0.2)
    r_hi, v_hi = speeds(0.9)
    assert r_lo[0, 1, 6] == pytest.approx(0.2 / 15) and r_hi[0, 1, 6] == pytest.approx(0.9 / 15)
    d_lo = np.abs(v_lo - base).sum()
    d_hi = np.abs(v_hi - base).sum()
    assert 0.0 < d_lo < d_hi
    # the entrant's cell in the target lane, after the first step: monotone in p
    d1 = [abs(speeds(p)[1][0, 1, 6] - base[0, 1, 6]) for p in (0.0, 0.2, 0.5, 0.9)]
    assert d1[0] == 0.0 and d1[1] < d1[2] < d1[3]
    # without gating the probability does not matter
    ungated = _params.LaneChangeParams(variant="lc2013", probability_gating=False)
    np.testing.assert_allclose(speeds(0.2, ungated)[1], speeds(0.9, ungated)[1])
    np.testing.assert_allclose(speeds(1.0)[1], speeds(0.3, ungated)[1])


def test_paper_variant_ignores_the_lc2013_options():
    """particle_motion / min_probability / assertive_first_step are lc2013 options: the
    paper's model as printed is unchanged by them."""
    rho, v = _slow_lane_state()
    a = lcm.predict_with_lane_changes(rho, v, P, LaneChangeParams(particle_motion="cell"), t0_s=100.0)
    b = lcm.predict_with_lane_changes(rho, v, P, LaneChangeParams(particle_motion="krauss", min_probability=0.9,
                                                                  assertive_first_step=5.0), t0_s=100.0)
    assert a.events == b.events and len(a.events) > 0
    np.testing.assert_array_equal(a.v, b.v)
