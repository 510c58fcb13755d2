"""tools/warm_kernels.py compiles every numba signature the cores use, so no node
compiles (about a second) inside a run: after it, the predictor with an ego and V2V
reports, the UKF's unclipped sigma points and the measurement interpolation add none."""
import importlib.util
from pathlib import Path

import numpy as np

from ecolc_estimator.ukf_core import TrafficUKF
from ecolc_model import cell_kernel, grid, lane_change_equations, lane_change_lc2013, lane_change_vehicles
from ecolc_model.ego import EgoState
from ecolc_model.params import CellModelParams
from ecolc_model.reports import VehicleReport
from ecolc_predictor import predictor_core

ROOT = Path(__file__).resolve().parents[2]
KERNELS = (cell_kernel.advance_rows, grid._weights, grid._values, lane_change_lc2013.lc2013_memory_kernel,
           lane_change_vehicles.neighbours, lane_change_equations.safe_speeds_kernel, predictor_core.move_along_speed_field)


def _signatures():
    return [tuple(k.signatures) for k in KERNELS]


def test_a_run_needs_no_signature_the_warm_up_does_not_compile():
    spec = importlib.util.spec_from_file_location("warm_kernels", ROOT / "tools" / "warm_kernels.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    mod.main()
    warmed = _signatures()
    assert all(warmed), "a kernel was not compiled by the warm-up"
    p = CellModelParams()
    rng = np.random.default_rng(2)
    rho = rng.uniform(0.0, 0.1, (2, 57))
    v = rng.uniform(0.0, 15.0, (2, 57))
    core = predictor_core.TrafficPredictorCore(p)
    ego = EgoState(position_m=100.0, speed_mps=12.0, lane=1, has_leader=True, gap_m=25.0,
                   leader_speed_mps=11.0, vehicle_id="cav", time_s=3.0)
    reports = [VehicleReport("cv1", 0, 300.0, 10.0, has_leader=True, gap_m=20.0, leader_speed_mps=9.0)]
    for t in (3.0, 4.0):
        core.predict(t, rho, v, np.full_like(v, 0.5), ego=ego, reports=reports)
    ukf = TrafficUKF(2, 57, p)
    ukf.predict(0.5)
    grid.interp_weights(np.array([10.0, 200.0]), 0.0, 15.0, 57)
    assert _signatures() == warmed
