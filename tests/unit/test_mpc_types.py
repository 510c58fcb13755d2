"""Unit tests of src/ecolc_controller/ecolc_controller/mpc_types.py (no rclpy).

``compose_cut_in`` (the paper's replacement of the measured leader by a predicted
entrant), ``MpcInput.is_finite`` and ``MpcResult.feasible``.  The basic replacement
(leader before the entry, entrant after) is in test_mpc_problem_objective.py; here the
presence masks, the cases that return an input unchanged and the finiteness checks.
"""
import math

import numpy as np
import pytest

from ecolc_controller.mpc_types import MpcInput, MpcResult, compose_cut_in
from ecolc_model.preceding import PrecedingTrajectory
from ecolc_model.signal import GREEN, RED, PhaseInterval, SpatInfo

T = np.array([0.0, 0.5, 1.0, 1.5])


def _leader(present=None, length=0.0, t=T):
    return PrecedingTrajectory(t, np.array([50.0, 55.0, 60.0, 65.0])[:t.size], np.full(t.size, 10.0),
                               np.array([0.1, 0.2, 0.3, 0.4])[:t.size], present=present, length_m=length)


def _entrant(present=(False, False, True, True), length=0.0, t=T):
    # NaN where it is not there yet: must never leak into the composition
    pos = np.array([np.nan, np.nan, 30.0, 33.0])
    spd = np.array([np.nan, np.nan, 6.0, 6.0])
    sig = np.array([np.nan, np.nan, 1.0, 1.5])
    return PrecedingTrajectory(t, pos[:t.size], spd[:t.size], sig[:t.size],
                               present=None if present is None else np.array(present)[:t.size],
                               length_m=length)


# ---------------------------------------------------------------- compose_cut_in
def test_compose_takes_the_entrant_where_present_and_the_leader_elsewhere():
    c = compose_cut_in(_leader(), _entrant())
    np.testing.assert_array_equal(c.t_s, T)
    np.testing.assert_array_equal(c.position_m, [50.0, 55.0, 30.0, 33.0])
    np.testing.assert_array_equal(c.speed_mps, [10.0, 10.0, 6.0, 6.0])
    np.testing.assert_array_equal(c.sigma_m, [0.1, 0.2, 1.0, 1.5])
    assert c.present.tolist() == [True] * 4 and c.is_finite()


def test_compose_present_is_the_union_of_both_presences():
    # leader lost after 0.5 s, entrant only at 1.5 s: vehicle present at 0, 0.5 and 1.5 s
    c = compose_cut_in(_leader(present=[True, True, False, False]), _entrant(present=[False, False, False, True]))
    assert c.present.tolist() == [True, True, False, True]
    # the 1.0 s sample comes from the leader (entrant absent there), the 1.5 s one from the entrant
    np.testing.assert_array_equal(c.position_m, [50.0, 55.0, 60.0, 33.0])


def test_compose_with_an_entrant_without_presence_mask_replaces_every_sample():
    entrant = PrecedingTrajectory(T, [20.0, 21.0, 22.0, 23.0], np.full(4, 2.0), np.full(4, 0.5))
    c = compose_cut_in(_leader(), entrant)
    np.testing.assert_array_equal(c.position_m, entrant.position_m)
    np.testing.assert_array_equal(c.sigma_m, entrant.sigma_m)
    assert c.present.all()


def test_compose_keeps_the_leaders_length():
    c = compose_cut_in(_leader(length=4.5), _entrant(length=4.5))
    assert c.length_m == 4.5


def test_compose_missing_inputs():
    leader, entrant = _leader(), _entrant()
    assert compose_cut_in(None, None) is None
    assert compose_cut_in(leader, None) is leader
    assert compose_cut_in(None, entrant) is entrant


@pytest.mark.parametrize("entrant", [
    _entrant(t=T + 0.25),                                    # same length, other times
    _entrant(t=np.array([0.0, 0.5, 1.0]), present=(False, False, True)),   # fewer samples
    _entrant(length=5.0),                                    # other position convention
], ids=["shifted-times", "fewer-samples", "other-length_m"])
def test_compose_mismatched_trajectories_return_the_leader_unchanged(entrant):
    leader = _leader()
    assert compose_cut_in(leader, entrant) is leader


# ---------------------------------------------------------------- MpcInput.is_finite
SPAT = SpatInfo(200.0, (PhaseInterval(RED, 0.0, 10.0), PhaseInterval(GREEN, 10.0, 40.0)))


def _input(**kw):
    base = dict(time_s=1.0, ego_position_m=0.0, ego_speed_mps=10.0, last_accel_mps2=0.2,
                leader=_leader(), cut_in=_entrant(), cut_in_probability=0.4, spat=SPAT)
    base.update(kw)
    return MpcInput(**base)


def test_a_complete_input_is_finite():
    assert _input().is_finite()
    assert MpcInput(0.0, 0.0, 0.0).is_finite()          # no leader, no cut-in, no SPaT


@pytest.mark.parametrize("field", ["time_s", "ego_position_m", "ego_speed_mps", "last_accel_mps2"])
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_scalar_fields(field, value):
    assert not _input(**{field: value}).is_finite()


def test_non_finite_leader():
    bad = PrecedingTrajectory(T, [50.0, math.nan, 60.0, 65.0], np.full(4, 10.0), np.zeros(4))
    assert not _input(leader=bad).is_finite()
    # NaN only where the leader is not present does not count
    masked = PrecedingTrajectory(T, [50.0, math.nan, 60.0, 65.0], np.full(4, 10.0), np.zeros(4),
                                 present=[True, False, True, True])
    assert _input(leader=masked).is_finite()
    # the entrant of _entrant() carries NaN only where absent: finite
    assert _input().is_finite()


def test_non_finite_cut_in_and_its_probability():
    bad = _entrant(present=(True, True, True, True))   # now its NaN samples are "present"
    assert not _input(cut_in=bad).is_finite()
    assert not _input(cut_in_probability=math.nan).is_finite()
    assert not _input(cut_in_probability=math.inf).is_finite()
    # without a cut-in the probability is not looked at
    assert _input(cut_in=None, cut_in_probability=math.nan).is_finite()


@pytest.mark.parametrize("spat", [
    SpatInfo(math.nan, SPAT.phases),
    SpatInfo(200.0, (PhaseInterval(GREEN, 10.0, 5.0),)),          # ends before it starts
    SpatInfo(200.0, (PhaseInterval(GREEN, math.nan, 5.0),)),
    SpatInfo(200.0, (PhaseInterval(RED, 0.0, math.inf),)),
], ids=["nan-stop-line", "reversed-interval", "nan-start", "inf-end"])
def test_invalid_spat(spat):
    assert not _input(spat=spat).is_finite()


def test_spat_without_phases_is_valid():
    assert _input(spat=SpatInfo(200.0)).is_finite()


# ---------------------------------------------------------------- MpcResult.feasible
def _result(max_violation, **info):
    z = np.zeros(2)
    return MpcResult(accels_mps2=z, times_s=np.zeros(3), speeds_mps=np.zeros(3), positions_m=np.zeros(3),
                     slack_max_gap=z, slack_min_gap_m=z, success=True, status=0, message="",
                     solve_time_s=0.0, iterations=1, max_violation=max_violation, info=dict(info))


def test_feasible_with_the_default_tolerance():
    # no constraint_tol in info: 1e-4
    assert _result(0.0).feasible
    assert _result(1e-4).feasible                 # the bound itself is accepted
    assert not _result(1.01e-4).feasible
    assert not _result(math.nan).feasible
    assert not _result(math.inf).feasible


def test_feasible_with_the_tolerance_the_solve_reports():
    assert _result(5e-4, constraint_tol=1e-3).feasible
    assert not _result(5e-4, constraint_tol=1e-4).feasible
    assert not _result(1e-9, constraint_tol=0.0).feasible
    assert _result(0.0, constraint_tol=0.0).feasible
