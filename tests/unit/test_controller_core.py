"""Unit tests of src/ecolc_controller/ecolc_controller/controller_core.py (no rclpy).

One control step: when the MPC is solved (and with what input: the cut-in handling of
``MpcParams.cut_in_mode``), that the supervisor decides every step, and the state the
core carries between steps (last applied acceleration, solve times, warm start).  The
MPC itself is spied on (the real solve still runs where the decision needs a plan).
"""
import dataclasses
import math

import numpy as np
import pytest

from ecolc_controller.controller_core import ControllerCore, ControlStep
from ecolc_controller.mpc_types import MpcInput, compose_cut_in
from ecolc_model.preceding import PrecedingTrajectory
from ecolc_controller.supervisor import FALLBACK, OPTIMAL, ControlDecision
from ecolc_model.ego import EgoState
from helpers.control_cases import FRESH, PT, SUP


def _ego(t=0.0, x=0.0, v=10.0):
    return EgoState(time_s=t, position_m=x, speed_mps=v, accel_mps2=0.0)


def _leader(t0=0.0, rear=60.0, v=10.0):
    ts = t0 + 0.5 * np.arange(21)
    return PrecedingTrajectory(ts, rear + v * (ts - t0), np.full(21, v), np.full(21, 0.5))


def _cut_in(t0=0.0, entry=6, rear=30.0, v=8.0):
    """An entrant present from sample ``entry`` on, on the leader's time samples."""
    ts = t0 + 0.5 * np.arange(21)
    present = np.arange(21) >= entry
    return PrecedingTrajectory(ts, np.where(present, rear + v * (ts - t0), np.nan),
                               np.where(present, v, np.nan), np.where(present, 1.0, np.nan),
                               present=present)


def _core(**mpc):
    return ControllerCore(dataclasses.replace(PT, **mpc), SUP)


def _spy_solve(monkeypatch, core):
    """Record every MpcInput given to core.mpc.solve; the real solve still runs."""
    seen = []
    real = core.mpc.solve

    def solve(inp, *args, **kw):
        seen.append(inp)
        return real(inp, *args, **kw)

    monkeypatch.setattr(core.mpc, "solve", solve)
    return seen


def _no_solve(monkeypatch, core):
    def solve(*args, **kw):
        raise AssertionError("the MPC must not be solved")

    monkeypatch.setattr(core.mpc, "solve", solve)


# ---------------------------------------------------------------- when the MPC runs
def test_without_replan_there_is_no_result_and_the_supervisor_still_decides(monkeypatch):
    core = _core()
    _no_solve(monkeypatch, core)
    step = core.step(0.0, _ego(), FRESH, replan=False, leader=_leader())
    assert isinstance(step, ControlStep) and step.result is None
    # nothing accepted yet to hold: the CAV keeps its speed through the safety filter
    # (free road: nothing to lower), never a reflex brake
    assert step.decision.mode == "hold" and "keeping the speed" in step.decision.reason
    assert step.decision.accel_mps2 == 0.0
    assert core.solve_times_s == [] and core.supervisor.n_fallback == 0


def test_a_non_finite_ego_state_is_not_solved(monkeypatch):
    core = _core()
    _no_solve(monkeypatch, core)
    step = core.step(0.0, EgoState(time_s=0.0, position_m=math.nan, speed_mps=10.0), FRESH, replan=True)
    assert step.result is None and core.solve_times_s == []
    # minimal-risk braking at the comfortable deceleration, which becomes the last applied value
    a = -SUP.safe_law.comfort_decel_mps2
    assert step.decision.mode == FALLBACK and step.decision.accel_mps2 == pytest.approx(a)
    assert core.last_applied_mps2 == pytest.approx(a)


def test_a_replan_solves_once_and_records_the_solve_time(monkeypatch):
    core = _core()
    seen = _spy_solve(monkeypatch, core)
    first = core.step(0.0, _ego(), FRESH, replan=True, leader=_leader())
    assert len(seen) == 1 and first.result is not None
    assert core.solve_times_s == [first.result.solve_time_s] and first.result.solve_time_s > 0.0
    # no replan: nothing added
    core.step(0.5, _ego(0.5, 5.0), FRESH, replan=False, leader=_leader(0.5, 65.0))
    assert len(seen) == 1 and len(core.solve_times_s) == 1
    second = core.step(1.0, _ego(1.0, 10.0), FRESH, replan=True, leader=_leader(1.0, 70.0))
    assert len(seen) == 2
    assert core.solve_times_s == [first.result.solve_time_s, second.result.solve_time_s]


def test_the_mpc_input_carries_the_step_and_the_last_applied_acceleration(monkeypatch):
    core = _core()
    seen = _spy_solve(monkeypatch, core)
    leader, spat = _leader(), None
    first = core.step(0.0, _ego(0.0, 3.0, 11.0), FRESH, replan=True, leader=leader, spat=spat)
    inp = seen[0]
    assert (inp.time_s, inp.ego_position_m, inp.ego_speed_mps, inp.last_accel_mps2) == (0.0, 3.0, 11.0, 0.0)
    assert inp.leader is leader and inp.spat is None and inp.cut_in is None
    core.step(1.0, _ego(1.0, 14.0, 11.0), FRESH, replan=True, leader=_leader(1.0, 70.0))
    # Delta a(0) is taken from what was applied in the previous step
    assert seen[1].last_accel_mps2 == pytest.approx(first.decision.accel_mps2)


# ---------------------------------------------------------------- cut-in modes
def test_replace_mode_composes_the_cut_in_into_the_leader_before_solving(monkeypatch):
    core = _core(cut_in_mode="replace")
    seen = _spy_solve(monkeypatch, core)
    leader, entrant = _leader(), _cut_in()
    core.step(0.0, _ego(), FRESH, replan=True, leader=leader, cut_in=entrant, cut_in_probability=0.3)
    (inp,) = seen
    assert isinstance(inp, MpcInput) and inp.cut_in is None
    expected = compose_cut_in(leader, entrant)
    # leader before sample 6, entrant from it on: rear 60 + 10 t, then 30 + 8 t
    np.testing.assert_allclose(inp.leader.position_m, expected.position_m)
    np.testing.assert_allclose(inp.leader.position_m[:6], 60.0 + 10.0 * 0.5 * np.arange(6))
    np.testing.assert_allclose(inp.leader.position_m[6:], 30.0 + 8.0 * 0.5 * np.arange(6, 21))
    np.testing.assert_allclose(inp.leader.sigma_m[6:], 1.0)
    assert inp.leader.is_finite() and inp.leader.present.all()


def test_probabilistic_mode_keeps_the_cut_in_apart_with_its_probability(monkeypatch):
    core = _core(cut_in_mode="probabilistic")
    seen = _spy_solve(monkeypatch, core)
    leader, entrant = _leader(), _cut_in()
    core.step(0.0, _ego(), FRESH, replan=True, leader=leader, cut_in=entrant, cut_in_probability=0.3)
    (inp,) = seen
    assert inp.leader is leader and inp.cut_in is entrant
    assert inp.cut_in_probability == pytest.approx(0.3) and isinstance(inp.cut_in_probability, float)


def test_replace_mode_without_a_leader_follows_the_entrant(monkeypatch):
    core = _core(cut_in_mode="replace")
    seen = _spy_solve(monkeypatch, core)
    entrant = _cut_in()
    core.step(0.0, _ego(), FRESH, replan=True, leader=None, cut_in=entrant)
    assert seen[0].leader is entrant and seen[0].cut_in is None


# ---------------------------------------------------------------- state between steps
def test_last_applied_follows_the_decision():
    core = _core()
    step = core.step(0.0, _ego(), FRESH, replan=True, leader=_leader())
    assert step.decision.mode == OPTIMAL
    assert core.last_applied_mps2 == step.decision.accel_mps2
    assert core.last_applied_mps2 == pytest.approx(float(step.result.accels_mps2[0]))


def test_a_non_finite_decision_leaves_the_last_applied_value(monkeypatch):
    core = _core()
    core.last_applied_mps2 = 0.7
    monkeypatch.setattr(core.supervisor, "decide",
                        lambda *a, **k: ControlDecision(FALLBACK, math.nan, np.zeros(PT.horizon_steps), "test"))
    core.step(0.0, _ego(), FRESH, replan=False)
    assert core.last_applied_mps2 == 0.7


def test_a_rejected_plan_warm_starts_the_next_solve_from_what_is_applied(monkeypatch):
    core = _core()
    applied = np.linspace(-1.0, 0.9, PT.horizon_steps)
    monkeypatch.setattr(core.supervisor, "decide",
                        lambda *a, **k: ControlDecision(FALLBACK, -1.0, applied.copy(), "test"))
    step = core.step(2.0, _ego(2.0), FRESH, replan=True, leader=_leader(2.0))
    assert step.result is not None and core.last_applied_mps2 == -1.0
    assert not np.allclose(step.result.accels_mps2, applied)      # the solver planned otherwise
    # the warm start one step (0.5 s) later is the applied plan shifted by one, padded with its last value
    np.testing.assert_allclose(core.mpc.warm_start(2.5), np.append(applied[1:], applied[-1]))


def test_an_accepted_plan_stays_the_warm_start():
    core = _core()
    step = core.step(0.0, _ego(), FRESH, replan=True, leader=_leader())
    assert step.decision.mode == OPTIMAL
    a = step.result.accels_mps2
    np.testing.assert_allclose(core.mpc.warm_start(0.5), np.append(a[1:], a[-1]))


# ------------------------------------------------------------- the safe set, closed loop
def _follow(seconds, v0, gap0, vl):
    """Closed loop behind a leader at constant speed ``vl``: the core re-plans every 1 s
    (prediction: the measured leader at constant speed), holds in between; the road is
    SUMO's Euler update.  Returns (modes, worst stopping room R [m], min gap [m])."""
    from ecolc_controller.safe_set import stopping_room_m
    core = ControllerCore(dataclasses.replace(PT, timeout_s=5.0))
    ss = core.mpc.params.safe_set
    x, v, xl = 0.0, v0, gap0
    modes, rooms, gaps, accels = [], [], [], []
    for k in range(int(seconds / 0.5)):
        t = 0.5 * k
        ego = EgoState(time_s=t, position_m=x, speed_mps=v, accel_mps2=0.0, has_leader=True,
                       gap_m=xl - x, leader_speed_mps=vl)
        replan = k % 2 == 0
        step = core.step(t, ego, FRESH if replan else dataclasses.replace(FRESH, prediction_s=0.5),
                         replan=replan, leader=_leader(t, xl, vl) if replan else None)
        modes.append(step.decision.mode)
        accels.append(step.decision.accel_mps2)
        v = max(v + 0.5 * step.decision.accel_mps2, 0.0)
        x += 0.5 * v
        xl += 0.5 * vl
        rooms.append(float(stopping_room_m(xl - x, v, vl, ss)))
        gaps.append(xl - x)
    _follow.last_accels = accels
    return modes, min(rooms), min(gaps)


def test_steady_following_from_the_limit_cycle_scene_never_falls_back():
    """The scene where the limit cycle started: 10.9 m/s closing on a 10.36 m/s leader
    14.2 m ahead.  Coasting for the 1 s of applied steps would end 3.2 m outside the safe
    set; the MPC plans back inside it (about -1.2 m/s^2, not the -3.3 m/s^2 reflex of the
    safe law).  For 60 s every command is an optimal plan or its held step."""
    from ecolc_controller.safe_set import SafeSetParams, plan_in_safe_set
    _, room = plan_in_safe_set(14.2, 10.36, np.array([0.5, 1.0]), np.array([5.45, 10.9]),
                               np.array([10.9, 10.9]), SafeSetParams())
    assert -3.5 < room < -3.0
    modes, room, gap = _follow(60.0, 10.9, 14.2, 10.36)
    assert set(modes) <= {OPTIMAL, "hold"}, sorted(set(modes))
    assert room >= -1e-3 and gap >= 2.5


def test_a_hard_cut_in_gets_the_safe_law_only_while_nothing_milder_is_safe():
    """6 m behind an 8 m/s leader at 12 m/s (a hard cut-in, R < 0): the safe law brakes
    while the safe set cannot be restored, then plans take over at once."""
    modes, room, gap = _follow(30.0, 12.0, 6.0, 8.0)
    first_plan = modes.index(OPTIMAL)
    assert 0 < first_plan <= 4 and set(modes[:first_plan]) == {FALLBACK}
    assert set(modes[first_plan:]) <= {OPTIMAL, "hold"}
    assert gap >= 2.5


def test_a_close_engagement_is_planned_not_braked_by_reflex():
    """9 m behind a 10 m/s leader at 11 m/s: inside the set only with hard braking, which
    the MPC plans itself (no fallback at all)."""
    modes, room, gap = _follow(30.0, 11.0, 9.0, 10.0)
    assert set(modes) <= {OPTIMAL, "hold"} and room >= -1e-3 and gap >= 2.5
