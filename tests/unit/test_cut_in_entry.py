"""The entrant of a predicted cut-in (ecolc_controller.cut_in_entry) at hand-computed values:
the ramped headway, the entrant's own kinematics, its rows in the MPC, and the leader
change on the MPC's own steps."""
import dataclasses

import numpy as np
import pytest

from ecolc_controller.cut_in_entry import compose_replace, entrant_position_m, ramped_headway_s
from ecolc_controller.mpc_params import MpcParams
from ecolc_controller.mpc_problem import build_problem
from ecolc_controller.mpc_types import MpcInput, compose_cut_in
from ecolc_model.preceding import SOURCE_NONE, SOURCE_PREDICTED_CUT_IN, PrecedingTrajectory

SHIPPED = MpcParams()
RAMPED = dataclasses.replace(SHIPPED, entrant_model="ramped", entrant_headway_ramp_s=4.0, entrant_accel_mps2=1.0)


def test_ramped_headway_rises_from_zero_at_entry_to_the_full_headway():
    # h(t) = 1.5 min(1, (t - 2) / 4): 0 before and at the entry, 0.375 s a second later, ...
    t = np.array([1.0, 2.0, 3.0, 4.0, 6.0, 9.0])
    np.testing.assert_allclose(ramped_headway_s(t, 2.0, 1.5, 4.0), [0.0, 0.0, 0.375, 0.75, 1.5, 1.5])
    # no ramp: the paper's whole headway from the entry on
    np.testing.assert_allclose(ramped_headway_s(t, 2.0, 1.5, 0.0), [0.0, 1.5, 1.5, 1.5, 1.5, 1.5])


def test_entrant_accelerates_from_its_entry_speed_up_to_the_speed_limit():
    # 8 m/s + 1 m/s^2 up to 10 m/s (reached 2 s after entry): 8.5, 18, then 10 m/s
    t = np.array([0.0, 1.0, 2.0, 3.0])
    np.testing.assert_allclose(entrant_position_m(t, 0.0, 100.0, 8.0, 1.0, 10.0), [100.0, 108.5, 118.0, 128.0])
    # braking at -2 m/s^2 from 4 m/s stops after 2 s, 4 m on
    np.testing.assert_allclose(entrant_position_m(t, 0.0, 0.0, 4.0, -2.0, 15.0), [0.0, 3.0, 4.0, 4.0])


def _entrant(t_entry, x_rear, v):
    """A told entrant on the predictor's 1 s grid plus its own entry sample, empty before."""
    grid = np.arange(0.0, 10.5, 1.0)
    ts = np.sort(np.unique(np.concatenate((grid, [t_entry - 0.5, t_entry]))))
    src = np.where(ts < t_entry - 1e-9, SOURCE_NONE, SOURCE_PREDICTED_CUT_IN)
    pos = np.where(src == SOURCE_PREDICTED_CUT_IN, x_rear + v * (ts - t_entry), np.nan)
    return PrecedingTrajectory.from_sources(ts, pos, np.full(ts.size, v), np.full(ts.size, 0.5), src)


def _leader(x_rear, v=0.0):
    t = np.arange(0.0, 10.5, 1.0)
    return PrecedingTrajectory(t, x_rear + v * t, np.full(t.size, v), np.full(t.size, 0.5))


def _cut_in_rows(p, cut):
    inp = MpcInput(time_s=0.0, ego_position_m=0.0, ego_speed_mps=8.0, leader=_leader(200.0, 10.0),
                   cut_in=cut, cut_in_probability=1.0)
    prob = build_problem(inp, p)
    r = prob.rows.stacked()
    b = prob.block("gap_min_cut_in")
    return r["kx"][b], r["cv"][b], r["c0"][b]


def test_ramped_entrant_rows_hand_computed():
    """Entry at t = 2.5 s at 30 m (rear) and 8 m/s: rows from step k = 5 on.
    x_e(t_k) = 30 + 8 tau + 0.5 tau^2 (tau = t_k - 2.5) until the 15 m/s cap at tau = 7,
    then 15 m/s (the last step: 30 + 56 + 24.5 + 7.5 = 118); c0 = x_e - beta sigma - d_min
    = x_e - 0.5 - 2.5; cv = -h(t_k) = -1.5 min(1, tau / 4)."""
    kx, cv, c0 = _cut_in_rows(RAMPED, _entrant(2.5, 30.0, 8.0))
    assert kx[0] == 5 and kx[-1] == 20
    tau = 0.5 * kx - 2.5
    np.testing.assert_allclose(c0[:-1], (30.0 + 8.0 * tau + 0.5 * tau ** 2 - 3.0)[:-1])
    assert c0[-1] == pytest.approx(118.0 - 3.0)
    np.testing.assert_allclose(cv[:4], [-0.0, -0.1875, -0.375, -0.5625])
    assert np.all(cv[8:] == -1.5)


def test_paper_entrant_rows_ask_the_whole_headway_at_entry():
    kx, cv, c0 = _cut_in_rows(SHIPPED, _entrant(2.5, 30.0, 8.0))
    assert kx[0] == 5 and np.all(cv == -1.5)
    np.testing.assert_allclose(c0, 30.0 + 8.0 * (0.5 * kx - 2.5) - 3.0)


def test_replacement_on_the_mpc_steps_keeps_the_old_leader_until_the_entry():
    """Leader at 265 m, entrant at 143 m from t = 3 s: the predictor-grid composition
    interpolates 204 m at 2.5 s; with the entrant's own samples the step before the entry is
    the leader's alone."""
    leader = _leader(265.0)
    on_grid = PrecedingTrajectory.from_sources(leader.t_s, np.where(leader.t_s >= 3.0, 143.0, np.nan),
                                               np.zeros(11), np.full(11, 0.5),
                                               np.where(leader.t_s >= 3.0, SOURCE_PREDICTED_CUT_IN, SOURCE_NONE))
    x_old, _, _, _ = compose_cut_in(leader, on_grid).sample(np.array([2.5]))
    assert x_old[0] == pytest.approx(204.0)      # the paper's default, unchanged
    told = _entrant(3.0, 143.0, 0.0)
    composed = compose_replace(leader, told, 0.0, SHIPPED)
    x, _, _, present = composed.sample(0.5 * np.arange(1, 21))
    assert np.all(present)
    np.testing.assert_allclose(x[:5], 265.0)     # t = 0.5 ... 2.5 s
    np.testing.assert_allclose(x[5:], 143.0)     # t = 3.0 s on
    assert compose_replace(leader, on_grid, 0.0, SHIPPED).position_m.tolist() == \
        compose_cut_in(leader, on_grid).position_m.tolist()


def test_entrant_model_is_checked():
    with pytest.raises(ValueError, match="entrant_model"):
        MpcParams(entrant_model="lc2013")
    with pytest.raises(ValueError, match="entrant_headway_ramp_s"):
        MpcParams(entrant_headway_ramp_s=-1.0)
