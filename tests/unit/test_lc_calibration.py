"""The LC calibration never sees the evaluation seeds; the per-event cut-in scores."""
import pytest

from ecolc_eval.studies import calibrate_lc as cal
from ecolc_eval.studies.lc_replay import in_front_scores


def test_calibration_and_evaluation_seeds_are_disjoint():
    assert set(cal.CALIBRATION_SEEDS).isdisjoint(cal.EVALUATION_SEEDS)
    assert set(cal.FIT_SEEDS) | set(cal.HELDOUT_SEEDS) <= set(cal.CALIBRATION_SEEDS)
    assert set(cal.FIT_SEEDS).isdisjoint(cal.HELDOUT_SEEDS)
    assert list(cal.EVALUATION_SEEDS) == list(range(1, 21))
    with pytest.raises(AssertionError):
        cal._specs([5, 101])
    # several volumes and MPRs among the calibration seeds
    conds = {cal.condition(s) for s in cal.CALIBRATION_SEEDS}
    assert len({v for v, _ in conds}) == 3 and len({m for _, m in conds}) == 3


def test_in_front_scores_hand_made():
    # true cut-in at t = 50 s, rear bumper 100 m -> front 105 m (cell 7 of 15 m)
    cut_ins = [{"time_s": 50.0, "position_m": 100.0}]
    preds = [(46.0, 51.0, 110.0, 1.0),     # lead 4 s, within 2 s and 1 cell: anticipates, confirmed
             (49.0, 50.0, 104.0, 1.0),     # lead 1 s: confirmed, but too late to anticipate
             (40.0, 60.0, 105.0, 1.0)]     # 10 s off: a false in-front prediction
    c = in_front_scores(preds, cut_ins, 15.0)
    d = c.as_dict()
    assert (c.true, c.anticipated, c.predicted, c.confirmed) == (1, 1, 3, 2)
    assert d["in_front_recall"] == 1.0
    assert d["in_front_precision"] == pytest.approx(2 / 3)
    assert d["in_front_f1"] == pytest.approx(0.8)
    assert d["median_lead_s"] == 4.0 and d["false_in_front_per_run"] == 1.0
    # two cells away is not the same cut-in
    assert in_front_scores([(46.0, 50.0, 140.0)], cut_ins, 15.0).anticipated == 0
