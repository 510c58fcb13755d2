"""Hand-made checks of the accuracy helpers (ecolc_eval.studies.accuracy_metrics)."""
import math
from types import SimpleNamespace as V

import numpy as np
import pytest

from ecolc_eval.studies.accuracy_metrics import (LaneChangeDetector, MatchTolerance, PredictedLaneChange,
                                         SquaredError, improvement_pct, lane_change_cells,
                                         match_lane_changes, mean_population_std, signal_red_intervals,
                                         truth_on_cells)
from ecolc_model.lane_change_truth import TrueLaneChange


def test_truth_counts_front_bumpers_and_averages_speeds_per_cell():
    # lane 0: two vehicles in cell 0 (0 and 14.9 m), one in cell 2; lane 1: one on the
    # 15 m boundary (cell 1); one outside the grid and one in a lane that does not exist
    count, speed = truth_on_cells([0, 0, 0, 1, 0, 5], [0.0, 14.9, 31.0, 15.0, 60.0, 5.0],
                                  [10.0, 12.0, 3.0, 7.0, 9.0, 1.0], n_lanes=2, n_cells=3, cell_length_m=15.0)
    np.testing.assert_array_equal(count, [[2, 0, 1], [0, 1, 0]])
    np.testing.assert_allclose(speed[0, [0, 2]], [11.0, 3.0])
    assert speed[1, 1] == 7.0
    assert np.isnan(speed[0, 1]) and np.isnan(speed[1, 0])      # no vehicle: no truth speed


def test_squared_error_rmse_masks_and_skips_missing_truth():
    e = SquaredError()
    assert math.isnan(e.rmse)
    e.add([1.0, 2.0, 5.0], [0.0, 2.0, np.nan])                  # NaN truth (empty cell) left out
    assert e.n == 2 and e.rmse == pytest.approx(math.sqrt(0.5))
    e.add([3.0, 9.0], [0.0, 0.0], mask=[True, False])
    assert e.n == 3 and e.rmse == pytest.approx(math.sqrt(10.0 / 3.0))
    f = SquaredError()
    f.add([2.0], [0.0])
    e.merge(f)
    assert e.n == 4 and e.rmse == pytest.approx(math.sqrt(14.0 / 4.0))


def test_mean_std_and_improvement():
    st = mean_population_std([1.0, 3.0, float("nan")])
    assert st == {"mean": 2.0, "std": 1.0, "n": 2}
    assert improvement_pct(0.49, 0.465) == pytest.approx(5.1, abs=0.05)   # the paper's +5.1 %
    assert math.isnan(improvement_pct(0.0, 1.0))


def test_lane_changes_are_detected_between_steps():
    det = LaneChangeDetector(step_s=0.5)
    assert det.observe(10.0, [V(vehicle_id="a", lane=0, position_m=100.0, speed_mps=10.0)]) == []
    out = det.observe(10.5, [V(vehicle_id="a", lane=1, position_m=105.0, speed_mps=11.0),
                             V(vehicle_id="b", lane=0, position_m=0.0, speed_mps=15.0)])   # b is new
    assert out == [TrueLaneChange(10.25, 105.0, 0, 1, 11.0, "a")]
    assert det.observe(11.0, [V(vehicle_id="a", lane=1, position_m=110.0, speed_mps=11.0)]) == []


def test_lane_change_cells_from_the_step_of_the_change_on():
    ev = TrueLaneChange(102.25, 47.0, 0, 1, 12.0, "a")               # step 2, cell 3
    m = lane_change_cells([ev], 100.0, n_steps=5, dt_s=1.0, n_lanes=2, n_cells=6, cell_length_m=15.0)
    assert m.sum() == 2 * 3                                             # 2 lanes x steps 2, 3, 4
    assert m[2:, 0, 3].all() and m[2:, 1, 3].all() and not m[:2].any()
    nxt = lane_change_cells([ev], 100.0, 5, 1.0, 2, 6, 15.0, next_step_only=True)
    assert nxt.sum() == 2 and nxt[2, 0, 3] and nxt[2, 1, 3]
    late = TrueLaneChange(106.0, 47.0, 0, 1, 12.0, "b")                 # outside the horizon
    assert not lane_change_cells([late], 100.0, 5, 1.0, 2, 6, 15.0).any()


def test_matching_counts_precision_recall_and_timing():
    tol = MatchTolerance(cells=1, time_s=2.0, cell_length_m=15.0)
    true = [TrueLaneChange(50.0, 100.0, 0, 1, 10.0, "a"),      # cell 6
            TrueLaneChange(80.0, 300.0, 1, 0, 10.0, "b"),      # cell 20
            TrueLaneChange(120.0, 500.0, 0, 1, 10.0, "c")]     # never predicted
    pred = [PredictedLaneChange(46.0, 51.0, 110.0, 0, 1),      # cell 7 (+-1 cell), 1 s late: match a
            PredictedLaneChange(47.0, 49.5, 95.0, 0, 1),       # cell 6, 0.5 s early: match a
            PredictedLaneChange(47.0, 50.0, 140.0, 0, 1),      # cell 9: too far
            PredictedLaneChange(78.0, 80.0, 300.0, 0, 1),      # wrong direction
            PredictedLaneChange(81.0, 81.0, 301.0, 1, 0)]      # made after b happened: late
    res = match_lane_changes(pred, true, tol)
    s = res.summary()
    assert (s["n_predicted"], s["n_true"], s["n_matched_predicted"]) == (5, 3, 3)
    assert s["precision"] == pytest.approx(3 / 5)
    assert s["recall"] == pytest.approx(1 / 3)               # only a was predicted in advance
    assert s["recall_any"] == pytest.approx(2 / 3)
    assert sorted(res.timing_errors_s) == pytest.approx([-0.5, 1.0, 1.0])
    assert s["timing_error_s_mean_abs"] == pytest.approx(2.5 / 3)
    assert res.lead_times_s == [4.0]                          # earliest call for a: t = 46 s
    empty = match_lane_changes([], [], tol).summary()
    assert math.isnan(empty["precision"]) and math.isnan(empty["recall"])


def test_red_intervals_of_the_fixed_time_plan():
    # green 20, yellow 2, red 20 from t = 0 (the default scenario): red+yellow [20, 42) + k 42
    iv = signal_red_intervals(20.0, 2.0, 20.0, 0.0, 130.0)
    assert iv == ((20.0, 42.0), (62.0, 84.0), (104.0, 126.0))
