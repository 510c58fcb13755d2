"""Compile the numba kernels once and write them to numba's on-disk cache, so that the
vehicle-side processes load machine code and never compile while they run
(``tools/setup.sh`` runs this after the build, so also after an edit of a kernel's file,
which invalidates its cache). A compile inside a run would delay that node's answer by
about a second: ``tests/unit/test_warm_kernels.py`` checks that a run needs no signature
this script does not compile. It exercises the argument types the
cores pass: the predictor's lane-change prediction, the estimator's unclipped sigma
points, boundary values, and the interpolation of the measurement model."""
from __future__ import annotations

import numpy as np

from ecolc_model import cell_model as cm
from ecolc_model import grid
from ecolc_model.ego import EgoState
from ecolc_model.lane_change import predict_with_lane_changes
from ecolc_model.params import CellModelParams, LaneChangeParams
from ecolc_predictor.predictor_core import TrafficPredictorCore


def main() -> None:
    p = CellModelParams()
    rng = np.random.default_rng(0)
    rho = rng.uniform(0.0, 0.1, (2, 20))
    v = rng.uniform(0.0, 15.0, (2, 20))
    sig = cm.SignalTiming(15, ((0.0, 5.0),))
    cm.step(rho, v, 1.0, p, signal=sig)
    cm.step(np.stack([rho, rho]), np.stack([v, v]), 0.5, p, clip=False, signal=sig,
            inflow_rho=0.02, inflow_v=np.array([10.0, 11.0]), outflow_rho=0.05)
    rho_lc = np.zeros_like(rho)
    rho_lc[0, 3], rho_lc[1, 3] = 0.05, -0.05
    cm.step(rho, v, 1.0, p, rho_lc=rho_lc, v_lc=np.full_like(rho, 8.0))
    cm.equilibrium_speed_mps(rho, p)
    grid.interp_weights(np.array([3.0, 40.0]), 0.0, 15.0, 20)
    grid.interp_field(v, np.array([0, 1]), np.array([3.0, 40.0]), 0.0, 15.0)
    predict_with_lane_changes(rho, v, p, LaneChangeParams(), signal=sig)
    ego = EgoState(position_m=40.0, speed_mps=10.0, lane=0, has_leader=True, gap_m=20.0,
                   leader_speed_mps=9.0, vehicle_id="cav", time_s=0.0)
    TrafficPredictorCore(p).predict(0.0, rho, v, np.zeros_like(v), ego=ego, signal=sig)


if __name__ == "__main__":
    main()
