"""ecolc_eval.studies.entrant_fit: the entries measured from ground truth and the ramp they ask for,
at hand-computed values."""
import math
from collections import defaultdict

import numpy as np
import pytest

from ecolc_model.lane_change_truth import TrueLaneChange
from ecolc_eval.studies.entrant_fit import REFUSED_SEEDS, entries_of_run, fit, fit_accel_mps2, main, ramp_needed_s


def test_constant_acceleration_from_displacements():
    # dx = 5 tau + tau^2 (a = 2): 6 m after 1 s, 14 m after 2 s
    assert fit_accel_mps2(np.array([1.0, 2.0]), np.array([6.0, 14.0]), 5.0) == pytest.approx(2.0)


def test_ramp_needed_by_a_follower_holding_its_speed():
    tau = np.array([0.0, 1.0, 2.0, 3.0])
    # 10 m/s: full requirement 2.5 + 1.5 * 10 = 17.5 m; short at tau = 0 (7.5 m) and 1 (12.5 m):
    # T >= 1.5 * 10 * 1 / (12.5 - 2.5) = 1.5 s
    assert ramp_needed_s(tau, np.array([7.5, 12.5, 17.5, 22.5]), 10.0) == pytest.approx(1.5)
    assert ramp_needed_s(tau, np.array([20.0, 20.0, 20.0, 20.0]), 10.0) == 0.0
    # a gap at d_min: no ramp spares the follower braking
    assert math.isinf(ramp_needed_s(tau, np.array([7.5, 2.5, 17.5, 22.5]), 10.0))


class FakeTruth:
    """Ground truth of two vehicles: ``e`` changes from lane 0 to lane 1 at t = 1 s, 10 m in
    front of ``f`` (lane 1); both at 10 m/s then, ``e`` accelerates at 1 m/s^2."""

    def __init__(self):
        self.times = list(np.arange(0.0, 11.01, 0.5))
        self.steps = []
        for t in self.times:
            tau = max(t - 1.0, 0.0)
            self.steps.append({"e": (0 if t < 1.0 else 1, 100.0 + 10.0 * (t - 1.0) + 0.5 * tau ** 2, 10.0 + tau),
                               "f": (1, 85.0 + 10.0 * (t - 1.0), 10.0)})
        # dated to the middle of its step, shown by the step stamped 1.0 s
        self.changes = defaultdict(list, {"e": [TrueLaneChange(0.75, 100.0, 0, 1, 10.0, "e")]})

    def shown_s(self, change):
        return change.time_s + 0.25

    def at(self, t):
        return self.steps[int(np.searchsorted(self.times, t - 1e-6))]


def test_an_entry_measured_from_ground_truth():
    """gap(tau) = 10 + 0.5 tau^2 is short of 17.5 m while tau < 3.87 s; on the 0.5 s steps
    the largest needed ramp is at tau = 3.5: 1.5 * 10 * 3.5 / (10 + 6.125 - 2.5) = 3.853 s."""
    (e,) = entries_of_run(FakeTruth())
    assert e["follower_id"] == "f" and e["to_lane"] == 1
    assert e["gap_m"] == pytest.approx(10.0) and e["entrant_speed_mps"] == pytest.approx(10.0)
    assert e["follower_speed_mps"] == pytest.approx(10.0)
    assert e["accel_mps2"] == pytest.approx(1.0)
    assert e["ramp_needed_s"] == pytest.approx(52.5 / 13.625)
    assert fit([e, dict(e, ramp_needed_s=0.0)]) == {"entrant_accel_mps2": pytest.approx(1.0),
                                                     "entrant_headway_ramp_s": pytest.approx(52.5 / 13.625)}


def test_an_entry_without_its_whole_window_is_left_out():
    assert entries_of_run(FakeTruth(), window_s=12.0) == []


def test_evaluation_and_world_study_seeds_are_refused():
    assert {1, 20, 401, 500} <= REFUSED_SEEDS and not {601, 640} & REFUSED_SEEDS
    with pytest.raises(SystemExit):
        main(["--seeds", "601", "5"])
