"""The mandatory-change calibration: its seeds, and before / after on hand-made recorded runs
(the open-loop replay of the predictor over a few estimates of a lane-drop road)."""
import numpy as np
import pytest

from ecolc_eval.studies import calibrate_mandatory as cal
from ecolc_eval.studies.lc_replay import CycleInputs, RecordedRun, in_front_scores
from ecolc_model.ego import EgoState
from ecolc_model.grid import CellGrid
from ecolc_model.reports import V2VReport
from ecolc_predictor.predictor_cycle import EstimateInput


def test_calibration_seeds_are_disjoint_from_evaluation_and_world_study():
    assert set(cal.CALIBRATION_SEEDS) == set(range(601, 641))
    assert set(cal.FIT_SEEDS) | set(cal.HELDOUT_SEEDS) == set(cal.CALIBRATION_SEEDS)
    assert set(cal.FIT_SEEDS).isdisjoint(cal.HELDOUT_SEEDS)
    for bad in ([5], [401], [500, 601]):
        with pytest.raises(ValueError, match="must not include"):
            cal._check_seeds(bad)
    cal._check_seeds(cal.CALIBRATION_SEEDS)
    assert cal._seed_range("601-603,631-632") == (601, 602, 603, 631, 632) and cal._seed_range("640") == (640,)


def test_mandatory_predictions_are_counted_by_kind():
    cut_ins = [{"time_s": 50.0, "position_m": 100.0}]
    preds = [(46.0, 51.0, 110.0, 1.0, True, True),     # a CV's mandatory change, confirmed
             (46.0, 58.0, 110.0, 1.0, False, True),    # a located vehicle's, not confirmed
             (46.0, 51.0, 110.0, 1.0, True, False)]    # a speed-gain change: not a mandatory one
    c = in_front_scores(preds, cut_ins, 15.0)
    assert c.mandatory_cv == [1, 1] and c.mandatory_located == [1, 0]


def _run(seed: int) -> RecordedRun:
    """Lane 0 (ends at 350 m) holds vehicles before its end; lane 1 is slow and dense from
    the CAV on, so the predictor without lane ends sends vehicles into the empty lane 0
    past 350 m. A few estimates, the CAV at 250 m in lane 1 behind a leader 80 m ahead."""
    grid = CellGrid(2, 57, 15.0, 0.0)
    rho = np.zeros((2, 57))
    v = np.full((2, 57), 12.0)
    rho[0, 12:23] = 0.03
    rho[1, :] = 0.05
    v[1, 16:] = 4.0
    cycles = []
    for t in range(0, 8):
        est = EstimateInput(float(t), grid, list(rho.ravel()), list(v.ravel()), [0.5] * rho.size)
        ego = EgoState(position_m=250.0 + 4.0 * t, speed_mps=4.0, lane=1, has_leader=True, gap_m=80.0,
                       leader_speed_mps=4.0, vehicle_id="cav", time_s=float(t))
        # connected vehicles in lane 1 past 350 m, each 15 m behind the next
        cvs = [V2VReport(f"cv{i}", 1, x + 4.0 * t, 4.0, 0.0, float(t), True, 15.0, 4.0)
               for i, x in enumerate(np.arange(360.0, 600.0, 20.0))]
        cycles.append(CycleInputs(est, cvs, float(t), ego, None))
    return RecordedRun(f"s{seed}", seed, cycles, [{"time_s": 4.0, "position_m": 300.0}])


def test_lane_drop_before_and_after_on_hand_made_runs():
    runs = [_run(601), _run(631)]
    doc = cal.calibrate_world("lane_drop", runs)
    assert doc["lane_ends"] == ["0:350.0"] and doc["fit_seeds"] == [601] and doc["heldout_seeds"] == [631]
    before, after = doc["before"]["fit"], doc["after"]["fit"]
    assert before["predicted_into_lane_past_end"] > 0          # the predictor that knew no lane end
    assert after["predicted_into_lane_past_end"] == 0
    assert len(doc["search_trace"]) == 12
    f = doc["fitted"]
    assert f["mandatory_strategic"] in cal.SEARCH["mandatory_strategic"]
    assert 0.0 <= f["mandatory_probability"] <= 1.0


def test_a_world_without_lane_ends_is_measured_unchanged():
    runs = [_run(601), _run(631)]
    doc = cal.calibrate_world("on_ramp", runs)
    assert doc["lane_ends"] == [] and doc["fitted"] is None
    assert doc["after"] == doc["before"]
