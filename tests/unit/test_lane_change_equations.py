"""Unit tests of the lane-change model's equations (ecolc_model.lane_change_equations):
eqsafespeed and eqbenefit on the paper's worked example, the benefit memory, and the
lane-change density of rhoLCestimation."""
import numpy as np
import pytest
from functools import partial

from ecolc_model import lane_change as lcm
from ecolc_model import lane_change_equations as lce
from ecolc_model import params as _params
from ecolc_model.params import CellModelParams

# the paper's LC model (the default variant is "lc2013")
LaneChangeParams = partial(_params.LaneChangeParams, variant="paper")

P = CellModelParams()
# the paper's worked example: free-flow speed 20 m/s, threshold 2
EX = LaneChangeParams(threshold=2.0, v_max_mps=20.0, reaction_time_s=0.9, decel_mps2=4.5)


def test_worked_example_safe_speed_and_benefit():
    v_safe = float(lce.safe_speed_mps(15.0, 15.0, EX, v_max_mps=20.0))
    assert v_safe == pytest.approx(15.35, abs=0.005)
    assert v_safe == pytest.approx(-4.05 + np.sqrt(4.05 ** 2 + 15 ** 2 + 2 * 4.5 * 15), abs=1e-12)
    benefit = float(lce.lane_change_benefit(20.0, v_safe, 20.0))
    assert benefit == pytest.approx(0.233, abs=0.001)
    # capped by v_max for a large gap, and zero gap gives the leader speed minus a margin
    assert float(lce.safe_speed_mps(15.0, 500.0, EX, v_max_mps=20.0)) == 20.0
    # zero gap: -4.05 + sqrt(4.05^2 + 15^2 + 0) = -4.05 + sqrt(241.4025) = -4.05 + 15.5371 = 11.487
    v_zero_gap = float(lce.safe_speed_mps(15.0, 0.0, EX, v_max_mps=20.0))
    assert v_zero_gap == pytest.approx(11.487, abs=5e-4)
    assert v_zero_gap == pytest.approx(-4.05 + np.sqrt(241.4025), abs=1e-12)
    # a negative gap counts as zero
    assert float(lce.safe_speed_mps(15.0, -3.0, EX, v_max_mps=20.0)) == v_zero_gap


def test_memory_adds_positive_benefit_and_halves_otherwise():
    np.testing.assert_allclose(lce.update_benefit_memory([1.0, 1.0, 1.0, 0.4], [0.3, 0.0, -0.2, 0.1]),
                               [1.3, 0.5, 0.5, 0.5])


def test_events_to_density_alpha_and_transfer_modes():
    ev = lcm.LaneChangeEvent(2.3, 100.0, 0, 1, 12.0)
    r, vl = lce.events_to_lane_change_density([ev], 2, 10, 5, 1.0)
    assert r[2, 1, 6] == pytest.approx(1 / 15) and r[2, 0, 6] == pytest.approx(-1 / 15)
    assert vl[2, 1, 6] == 12.0 and np.count_nonzero(r) == 2
    r2, _ = lce.events_to_lane_change_density([ev], 2, 10, 10, 0.5)
    # alpha = 0.5 / 1.0 over the two half-second steps of the 1 s manoeuvre
    assert r2[4, 1, 6] == pytest.approx(0.5 / 15) and r2[5, 1, 6] == pytest.approx(0.5 / 15)
    assert np.count_nonzero(r2) == 4
    one = LaneChangeParams(transfer="one_vehicle")
    r3, v3 = lce.events_to_lane_change_density([ev], 2, 10, 10, 0.5, lc_params=one)
    moved = (0.5 * r3[:, 1] * v3[:, 1]).sum()                 # dt * sum(rho_LC V_LC)
    assert moved == pytest.approx(1.0)
    paper_moved = (0.5 * r2[:, 1] * 12.0).sum()
    assert paper_moved == pytest.approx(0.5 * 12.0 / 15.0)    # alpha V_LC dt / dx
    assert lce.lane_change_alpha(0.5, 1.0) == 0.5
