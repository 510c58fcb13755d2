"""Unit tests of the lane-change model's vehicle particles (ecolc_model.lane_change_vehicles):
vehicles located from cell occupancy and refined by V2V reports."""
import numpy as np
from functools import partial

from ecolc_model import lane_change_vehicles as lcv
from ecolc_model import params as _params
from ecolc_model.reports import VehicleReport
from ecolc_model.params import CellModelParams

# the paper's LC model (the default variant is "lc2013")
LaneChangeParams = partial(_params.LaneChangeParams, variant="paper")

P = CellModelParams()


def test_locate_vehicles_from_occupancy_and_reports():
    rho = np.zeros((2, 20))
    rho[0, 3] = 2.0 / 15.0          # two vehicles in cell 3 of lane 0
    rho[1, 5] = 1.0 / 15.0          # one in cell 5 of lane 1
    v = np.full((2, 20), 8.0)
    veh = lcv.locate_vehicles(rho, v, P, LaneChangeParams())
    assert list(veh.lane) == [0, 0, 1]
    assert np.all((veh.position_m[:2] > 45.0) & (veh.position_m[:2] < 60.0))
    assert 75.0 < veh.position_m[2] < 90.0
    np.testing.assert_allclose(veh.speed_mps, 8.0)
    # a CV and its leader inside the occupied cell: both located vehicles are replaced
    near = lcv.locate_vehicles(rho, v, P, LaneChangeParams(),
                               reports=[VehicleReport("cv", 0, 50.0, 7.0, True, 2.0, 9.0)])
    lane0 = near.take(np.nonzero(near.lane == 0)[0])
    np.testing.assert_allclose(lane0.position_m, [50.0, 57.0])
    np.testing.assert_allclose(lane0.speed_mps, [7.0, 9.0])
    assert lane0.measured.all() and list(lane0.vehicle_id) == ["cv", ""]
    # a leader far from any located vehicle is added
    far = lcv.locate_vehicles(rho, v, P, LaneChangeParams(),
                              reports=[VehicleReport("cv", 0, 50.0, 7.0, True, 60.0, 9.0)])
    lane0 = far.take(np.nonzero(far.lane == 0)[0])
    assert len(lane0) == 3 and 115.0 in lane0.position_m
