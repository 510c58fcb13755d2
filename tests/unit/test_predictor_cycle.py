"""PredictorCycle: the predictor node's glue (schedule, validation, freshness, oracle hook)."""
import math

import numpy as np

from ecolc_model.grid import CellGrid
from ecolc_model.lane_change import LaneChangeEvent
from ecolc_predictor.predictor_cycle import (STATUS_MALFORMED, STATUS_NEGATIVE_STAMP, STATUS_OK, STATUS_SKIPPED,
                                   EstimateInput, PredictorCycle)
from ecolc_model.ego import EgoState

N_CELLS = 20


def _est(t, rho=0.02, cell_length_m=15.0, **kw):
    n = 2 * N_CELLS
    d = dict(t_s=t, grid=CellGrid(2, N_CELLS, cell_length_m, 0.0),
             density_veh_per_m=[rho] * n, speed_mps=[10.0] * n, speed_var=[1.0] * n)
    d.update(kw)
    return EstimateInput(**d)


def _ego(stamp):
    return EgoState(position_m=50.0, speed_mps=10.0, lane=1, has_leader=True, gap_m=30.0, leader_speed_mps=10.0,
                    vehicle_id="cav", time_s=stamp)


def test_schedule_validation_and_clipping():
    c = PredictorCycle()
    assert c.run(_est(-1.0)).status == STATUS_NEGATIVE_STAMP
    assert c.run(_est(0.5, speed_mps=[math.nan] * 40)).status == STATUS_MALFORMED
    assert c.run(_est(0.5, cell_length_m=10.0)).status == STATUS_MALFORMED
    out = c.run(_est(0.5, rho=5.0))             # first estimate runs, density clipped to rho_jam
    assert out.status == STATUS_OK and np.all(out.prediction.rho <= 0.130 + 1e-12)
    assert c.run(_est(1.5)).status == STATUS_SKIPPED          # not on the 1 s grid
    assert c.run(_est(2.0)).status == STATUS_OK
    assert c.run(_est(2.5)).status == STATUS_SKIPPED
    assert c.n_cycles == 2


def test_ego_freshness_and_override():
    c = PredictorCycle()
    assert not c.run(_est(1.0), ego=_ego(-0.5)).ego_used     # 1.5 s old: stale
    assert c.run(_est(2.0), ego=_ego(1.5)).ego_used
    given = [LaneChangeEvent(4.0, 90.0, 0, 1, 10.0, "x"), LaneChangeEvent(20.0, 90.0, 0, 1, 10.0, "late")]
    out = c.run(_est(3.0), ego=_ego(3.0), lane_change_override=given)
    assert [e.vehicle_id for e in out.prediction.events] == ["x"]      # beyond the 6 s LC horizon: dropped
    assert out.prediction.in_front_of_ego == [True]                   # 90 m: between CAV (50) and leader (80+)


def test_a_due_estimate_waits_only_for_the_inputs_of_its_step_that_are_flowing():
    from ecolc_predictor.predictor_cycle import inputs_in_flight
    # the previous step's ego state and V2V array are in: both of 49.0 are on their way
    assert inputs_in_flight(49.0, 48.5, 48.5, 1.0) == ("ego", "v2v")
    assert inputs_in_flight(49.0, 49.0, 48.5, 1.0) == ("v2v",)
    assert inputs_in_flight(49.0, 49.0, 49.0, 1.0) == ()
    # no CAV yet (no ego state ever) or a stream silent for longer than the window: no wait
    assert inputs_in_flight(49.0, None, 49.0, 1.0) == ()
    assert inputs_in_flight(49.0, 47.5, 49.0, 1.0) == ()
    # an input newer than the estimate is not in flight either
    assert inputs_in_flight(49.0, 49.5, 49.0, 1.0) == ()
