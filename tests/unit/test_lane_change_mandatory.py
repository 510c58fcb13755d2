"""Lanes that end: the road layout, the closed cells of the cell model, the mandatory-change
urgency (hand-computed from LC2013's strategic lookahead) and the rollout on a tiny grid."""
import math

import numpy as np
import pytest

from ecolc_model import cell_model as cm
from ecolc_model.lane_change import LaneChangePredictor, predict_with_lane_changes
from ecolc_model.lane_change_mandatory import lookahead_distance_m, mandatory_state, urgency
from ecolc_model.lane_change_vehicles import KEY_STRIDE_M, Vehicles, advance, follow_speeds
from ecolc_model.params import CellModelParams, LaneChangeParams
from ecolc_model.road_layout import LaneEnd, RoadLayout

P = CellModelParams()
LC = LaneChangeParams()


# ---------------------------------------------------------------- urgency
def test_strategic_lookahead_distance_by_hand():
    # left: v T_la s lookahead_left + 2 (L + g_min) = 13 * 10 * 1 * 2 + 2 * 7.5 = 275 m
    assert lookahead_distance_m(13.0, True, LC) == pytest.approx(275.0)
    # right: 10 * 10 * 1 * 1 + 15 = 115 m; a stopped vehicle: 15 m
    assert lookahead_distance_m(10.0, False, LC) == pytest.approx(115.0)
    assert lookahead_distance_m(0.0, True, LC) == pytest.approx(15.0)
    lc = LaneChangeParams(mandatory_strategic=0.5)
    assert lookahead_distance_m(13.0, True, lc) == pytest.approx(145.0)


def test_urgency_rises_as_the_end_comes_closer():
    # u = 1 - (d_end - occupation) / d_la with d_la = 275 m
    assert urgency(300.0, 0.0, 275.0) == 0.0                                  # beyond the lookahead
    assert urgency(275.0, 0.0, 275.0) == 0.0                                  # exactly at it
    assert urgency(100.0, 15.0, 275.0) == pytest.approx(1.0 - 85.0 / 275.0)   # 0.690909...
    assert urgency(100.0, 15.0, 275.0) == pytest.approx(0.6909090909)
    assert urgency(50.0, 0.0, 275.0) == pytest.approx(0.8181818182)
    assert urgency(0.0, 0.0, 275.0) == 1.0 and urgency(-5.0, 0.0, 275.0) == 1.0


def _vehicles(rows):
    lane = np.array([r[0] for r in rows], np.int64)
    pos = np.array([r[1] for r in rows], float)
    spd = np.array([r[2] for r in rows], float)
    ids = np.array([r[3] if len(r) > 3 else "" for r in rows], object)
    return Vehicles(lane, pos, spd, ids, ids != "", np.zeros((len(rows), 2))).sorted()


def test_mandatory_state_by_hand():
    road = RoadLayout((LaneEnd(0, 350.0),))
    veh = _vehicles([(0, 250.0, 10.0), (0, 100.0, 10.0), (1, 280.0, 10.0), (1, 300.0, 10.0),
                     (1, 200.0, 10.0), (1, 100.0, 10.0)])
    st = mandatory_state(veh.lane, veh.position_m, veh.speed_mps, veh.keys(), 2, road, KEY_STRIDE_M, LC)
    i250 = int(np.nonzero((veh.lane == 0) & (veh.position_m == 250.0))[0][0])
    i100 = int(np.nonzero((veh.lane == 0) & (veh.position_m == 100.0))[0][0])
    # lane 0 at 250 m, 10 m/s, left: d_la = 215 m; two lane-1 vehicles between 250 and 350
    # (280, 300): occupation 15 m; u = 1 - (100 - 15) / 215
    assert st.target[i250] == 1 and st.urgency[i250] == pytest.approx(1.0 - 85.0 / 215.0)
    # at 100 m: four lane-1 vehicles in [100, 350] (30 m), 250 - 30 = 220 > 215: no urgency yet
    assert st.target[i100] == 1 and st.urgency[i100] == 0.0
    assert list(st.wanted) == [False, True, False, False, False, False]
    # lane 1: lane 0 (to the right) ends 150 m ahead of the vehicle at 200 m (< 200 m): closed;
    # 250 m ahead of the one at 100 m: open (2 * 250 > 215 m, the lookahead back)
    j200 = int(np.nonzero((veh.lane == 1) & (veh.position_m == 200.0))[0][0])
    j100 = int(np.nonzero((veh.lane == 1) & (veh.position_m == 100.0))[0][0])
    assert st.closed[j200, 0] and not st.closed[j100, 0]
    assert not st.closed[:, 1].any()             # nobody's left neighbour ends
    assert not st.closed[i250].any()             # the way out of an ending lane is never closed


# ---------------------------------------------------------------- particles
def test_particles_stop_at_the_end_of_their_lane():
    lane_end = np.array([75.0, np.inf])
    veh = _vehicles([(0, 70.0, 10.0), (0, 60.0, 10.0), (1, 70.0, 10.0)])
    moved = advance(veh, 1.0, LC, 120.0, lane_end_m=lane_end)
    assert moved.position_m.tolist() == [70.0, 75.0, 80.0]     # 60 -> 70 (spacing >= L), 70 -> 75, lane 1 free
    v_next = follow_speeds(veh, 1.0, LC, 15.0, lane_end_m=lane_end)
    # the one 5 m before the end may drive its safe speed behind a stopped "leader" at the end
    tb = LC.reaction_time_s * LC.decel_mps2
    assert v_next[1] == pytest.approx(-tb + math.sqrt(tb * tb + 2 * LC.decel_mps2 * 5.0))
    assert v_next[2] == pytest.approx(12.6)                     # lane 1: 10 + 2.6 m/s^2 * 1 s


# ---------------------------------------------------------------- cell model
def test_nothing_flows_into_the_cells_past_a_lane_end_and_no_vehicle_is_lost():
    rho = np.zeros((2, 8))
    rho[0, :5] = 0.04
    rho[1, :5] = 0.04
    v = np.full((2, 8), 12.0)
    lane_end = cm.LaneEndCells.of(RoadLayout((LaneEnd(0, 75.0),)), 2, 8, 0.0, P)
    n0 = cm.vehicle_count(rho, P)[0]
    r, u = rho, v
    for _ in range(10):
        r, u = cm.step(r, u, 1.0, P, inflow_rho=0.0, inflow_v=0.0, lane_end=lane_end)
        assert (r[0, 5:] == 0.0).all()
    assert cm.vehicle_count(r, P)[0] == pytest.approx(n0)      # lane 0 keeps its vehicles before the end
    assert r[0, 4] > 0.04                                      # queued in the last open cell
    assert u[0, 4] < 1.0                                       # and (nearly) stopped there
    assert cm.vehicle_count(r, P)[1] < cm.vehicle_count(rho, P)[1]   # lane 1 flows on and out
    # without the layout the same state flows past 75 m
    r2, _ = cm.step(rho, v, 1.0, P, inflow_rho=0.0, inflow_v=0.0)
    assert r2[0, 5] > 0.0


def test_no_lane_ends_is_the_paper_model_bit_for_bit():
    rng = np.random.default_rng(4)
    rho = rng.uniform(0.0, 0.1, (2, 30))
    v = rng.uniform(0.0, 15.0, (2, 30))
    assert cm.LaneEndCells.of(RoadLayout(), 2, 30, 0.0, P) is None
    a = predict_with_lane_changes(rho, v, P, LC)
    b = predict_with_lane_changes(rho, v, P, LC, road=RoadLayout())
    assert np.array_equal(a.rho, b.rho) and np.array_equal(a.v, b.v) and a.events == b.events
    # a lane end beyond the grid closes no cell either
    c = cm.rollout(rho, v, P, lane_end=cm.LaneEndCells.of(RoadLayout((LaneEnd(0, 1e4),)), 2, 30, 0.0, P))
    assert np.array_equal(c.rho, cm.rollout(rho, v, P).rho)


# ---------------------------------------------------------------- rollout
def _tiny_state():
    """2 lanes x 8 cells of 15 m; lane 0 (ends at 75 m) holds vehicles in cells 0-4, lane 1
    a few: lane 1 is not faster, so no speed-gain change is wanted."""
    rho = np.zeros((2, 8))
    rho[0, :5] = 0.035
    rho[1, :8] = 0.02
    v = np.full((2, 8), 10.0)
    return rho, v


@pytest.mark.parametrize("variant", ["lc2013", "paper"])
def test_density_in_an_ending_lane_moves_into_the_open_lane_before_the_end(variant):
    rho, v = _tiny_state()
    lc = LaneChangeParams(variant=variant, min_probability=0.0, mandatory_gap_relief=2.0)
    road = RoadLayout((LaneEnd(0, 75.0),))
    closed_entry = {"inflow_rho": 0.0, "inflow_v": 0.0}      # nobody enters: lane 0's vehicles are counted
    out = predict_with_lane_changes(rho, v, P, lc, road=road, horizon_s=10.0, **closed_entry)
    assert out.events, "the vehicles of the ending lane are predicted to leave it"
    assert all(ev.from_lane == 0 and ev.to_lane == 1 and ev.mandatory for ev in out.events)
    assert all(ev.position_m <= 75.0 + 1e-9 for ev in out.events)
    # none flows past the end, at any step
    assert (out.rho[:, 0, 5:] == 0.0).all()
    # the density left lane 0 into lane 1 through rho_LC, before the end (cells 0-4)
    assert (out.rho_lc[:, 0, :] <= 0.0).all() and out.rho_lc[:, 0, :5].sum() < 0.0
    assert (out.rho_lc[:, 1, 5:] == 0.0).all()
    moved = -out.rho_lc[:, 0, :].sum()
    assert moved == pytest.approx(out.rho_lc[:, 1, :].sum())
    # lane 0 lost what the lane changes took (dt rho_LC V_LC per cell, eq. eqmodifyrho) and
    # nothing else: nothing flowed out of it past its end (to within the clip at rho = 0 of a
    # cell a change emptied, the one place the model creates vehicles)
    # (the paper's rho_LC = alpha / dx takes V_LC dt / dx vehicles per event, whatever the cell
    # holds, so its clips create more)
    taken = float((out.rho_lc[:, 0, :] * out.v_lc[:, 0, :]).sum()) * 1.0
    n0, n_end = cm.vehicle_count(rho, P)[0], cm.vehicle_count(out.rho[-1], P)[0]
    assert taken < -0.5 and n_end < n0
    if variant == "lc2013":
        assert n_end == pytest.approx(n0 + taken, abs=0.05)
    # without the layout: no change at all (lane 1 is not faster), and lane 0 flows past 75 m
    free = predict_with_lane_changes(rho, v, P, lc, horizon_s=10.0, **closed_entry)
    assert free.events == [] and free.rho[-1, 0, 5:].sum() > 0.0


def test_no_change_into_a_lane_that_ends_ahead():
    # lane 1 dense and slow, lane 0 empty: without a layout the model sends vehicles into
    # lane 0 (an empty lane looks fast); with lane 0 ending at 75 m, none
    rho = np.zeros((2, 8))
    rho[1, :] = 0.08
    v = np.full((2, 8), 3.0)
    v[0] = 15.0
    lc = LaneChangeParams(min_probability=0.0)
    free = predict_with_lane_changes(rho, v, P, lc, horizon_s=10.0)
    assert any(ev.to_lane == 0 for ev in free.events)
    road = RoadLayout((LaneEnd(0, 75.0),))
    for variant in ("lc2013", "paper"):
        out = predict_with_lane_changes(rho, v, P, LaneChangeParams(variant=variant, min_probability=0.0),
                                        horizon_s=10.0, road=road)
        assert not [ev for ev in out.events if ev.to_lane == 0], variant
    # a lane that ends far enough ahead (beyond 200 m and half the lookahead back) is still a target
    far = RoadLayout((LaneEnd(0, 2000.0),))
    out = predict_with_lane_changes(rho, v, P, lc, horizon_s=10.0, road=far)
    assert any(ev.to_lane == 0 for ev in out.events)


def test_the_stateful_predictor_locates_nobody_past_a_lane_end():
    rho, v = _tiny_state()
    rho[0, 6] = 0.05          # an estimate's residue past the end
    road = RoadLayout((LaneEnd(0, 75.0),))
    pred = LaneChangePredictor(P, LaneChangeParams(min_probability=0.0), 0.0, road)
    out = pred.predict(rho, v, 0.0)
    assert not ((out.vehicles_t0.lane == 0) & (out.vehicles_t0.position_m > 75.0)).any()
    assert (out.rho[:, 0, 5:] == 0.0).all()
