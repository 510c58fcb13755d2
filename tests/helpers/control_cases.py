"""Shared settings and builders of the controller's supervisor / plan-check / safe-law tests."""
from __future__ import annotations

import numpy as np

from ecolc_controller.mpc_types import MpcInput
from ecolc_model.preceding import PrecedingTrajectory
from ecolc_controller.mpc_params import MpcParams
from ecolc_controller.plan_check import PlanCheckParams
from ecolc_model.ego import EgoState
from ecolc_controller.safe_law import SafeLawParams
from ecolc_controller.supervisor import InputAges, SupervisorParams

S = SafeLawParams()
DT = S.dt_s
PT = MpcParams(timeout_s=5.0)
SUP = SupervisorParams(check=PlanCheckParams(solve_timeout_s=5.0))
FRESH = InputAges(prediction_s=0.1, ego_s=0.0, spat_s=0.1)
SOLVER_ENTRY = {"slsqp": "minimize", "sqp": "solve_sqp"}  # what EcoMpc calls, per solver


def patch_solver(monkeypatch, solver: str, make_fake):
    """Replace the solver call ``EcoMpc`` makes for ``solver`` by ``make_fake(real)``."""
    from ecolc_controller import mpc as mpc_module

    name = SOLVER_ENTRY[solver]
    real = getattr(mpc_module, name)
    monkeypatch.setattr(mpc_module, name, make_fake(real))
    return real


def _ego(t, x=0.0, v=15.0, gap=None, vl=None):
    if gap is None:
        return EgoState(time_s=t, position_m=x, speed_mps=v, accel_mps2=0.0)
    return EgoState(time_s=t, position_m=x, speed_mps=v, accel_mps2=0.0, has_leader=True, gap_m=gap,
                    leader_speed_mps=vl)


def _leader_traj(t, gap, vl, length=5.0, x=0.0):
    ts = t + 0.5 * np.arange(21)
    return PrecedingTrajectory(ts, x + gap + length + vl * (ts - t), np.full(21, vl),
                               np.zeros(21), length_m=length)


def _solve(mpc, t, gap=40.0, vl=15.0, v=15.0, spat=None):
    return mpc.solve(MpcInput(t, 0.0, v, 0.0, leader=_leader_traj(t, gap, vl), spat=spat))
