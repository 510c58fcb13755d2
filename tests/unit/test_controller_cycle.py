"""ecolc_controller.controller_cycle: the controller node's schedule and safety rules
(no rclpy; a recording stand-in for ControllerCore)."""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from ecolc_controller.controller_core import ControllerCore, ControlStep
from ecolc_controller.controller_cycle import REPLAN, STEP, WAIT, WAIT_STEP, ControllerCycle, PredictionInput
from ecolc_model.preceding import PrecedingTrajectory
from ecolc_model.signal import RED, PhaseInterval, SpatInfo
from ecolc_controller.supervisor import FALLBACK, ControlDecision
from ecolc_model.ego import EgoState

COMFORT = 2.0


class RecordingCore:
    """Answers every step with ``accel``; records what it was given."""

    def __init__(self, accel=0.5, planned=(0.5, 0.5)):
        self.calls = []
        self.accel, self.planned = accel, np.asarray(planned, float)
        self.supervisor = SimpleNamespace(params=SimpleNamespace(safe_law=SimpleNamespace(comfort_decel_mps2=COMFORT)))

    def step(self, now_s, ego, ages, **kw):
        self.calls.append(dict(now_s=now_s, ages=ages, **kw))
        return ControlStep(ControlDecision(FALLBACK, self.accel, self.planned, "test"), None)


def ego(t_s, x=100.0, v=10.0):
    return EgoState(time_s=t_s, position_m=x, speed_mps=v)


def trajectory(t0):
    return PrecedingTrajectory(np.arange(3.0) + t0, [150.0, 160.0, 170.0], [10.0] * 3, [1.0] * 3)


def test_replans_on_the_grid_once_per_period_waiting_for_the_prediction_of_the_step():
    cyc = ControllerCycle(RecordingCore(), replan_period_s=1.0)
    assert cyc.ego_action(10.5) == STEP                 # off the grid: hold / safe law
    assert cyc.ego_action(11.0) == WAIT                 # no prediction of 11.0 yet
    cyc.on_prediction(PredictionInput(10.0))
    assert cyc.ego_action(11.0) == WAIT and not cyc.prediction_answers(11.0)
    cyc.on_prediction(PredictionInput(11.0))
    assert cyc.prediction_answers(11.0) and cyc.ego_action(11.0) == REPLAN
    cyc.answer(ego(11.0), replan=True)
    assert cyc.last_replan_s == 11.0 and cyc.ego_action(11.0) == STEP   # that period is planned
    assert cyc.ego_action(12.0) == WAIT


def test_between_re_plans_an_ego_state_waits_for_its_periods_prediction_when_it_is_in_flight():
    # The CAV's first ego state at 48.5 s may reach the controller before the prediction of
    # 48.0 s (two writers: DDS does not order them); answering with the one of 47.0 s would
    # make the command depend on which came first.
    cyc = ControllerCycle(RecordingCore(), replan_period_s=1.0)
    cyc.on_prediction(PredictionInput(47.0))
    assert cyc.period_stamp_s(48.5) == 48.0 and not cyc.prediction_answers(48.5)
    assert cyc.ego_action(48.5) == WAIT_STEP            # the predictor is alive: 48.0 is coming
    cyc.on_prediction(PredictionInput(48.0))
    assert cyc.prediction_answers(48.5) and cyc.ego_action(48.5) == STEP
    # a predictor that fell silent is not waited for between re-plans (the age rules answer)
    assert cyc.ego_action(50.5) == STEP
    # and a prediction newer than the step's period (a restarted clock) is not either
    cyc.on_prediction(PredictionInput(60.0))
    assert cyc.ego_action(50.5) == STEP


def test_input_ages_are_taken_at_the_ego_stamp():
    core = RecordingCore()
    cyc = ControllerCycle(core)
    cyc.answer(ego(5.0), replan=False)
    assert core.calls[-1]["ages"].prediction_s is None and core.calls[-1]["ages"].spat_s is None
    cyc.on_prediction(PredictionInput(4.0, leader=trajectory(4.0)))
    assert cyc.on_spat(SpatInfo(300.0, (PhaseInterval(RED, 0.0, 30.0),)), 300.0, 3.5)
    cyc.answer(ego(5.0), replan=False)
    call = core.calls[-1]
    assert call["ages"].prediction_s == 1.0 and call["ages"].spat_s == 1.5 and call["ages"].ego_s == 0.0
    assert call["leader"] is cyc.prediction.leader and call["cut_in"] is None and call["cut_in_probability"] == 0.0


def test_a_malformed_spat_leaves_the_signal_with_unknown_phases_which_count_as_red():
    core = RecordingCore()
    cyc = ControllerCycle(core)
    assert not cyc.on_spat(None, math.nan, 3.0)          # no stop line either: nothing known
    assert cyc.spat is None
    good = SpatInfo(300.0, (PhaseInterval(RED, 0.0, 30.0),))
    cyc.on_spat(good, 300.0, 3.0)
    assert not cyc.on_spat(None, 310.0, 4.0)
    assert cyc.spat == SpatInfo(310.0, ()) and cyc.spat_stamp_s == 4.0
    cyc.answer(ego(4.5), replan=False)
    assert core.calls[-1]["spat"] == SpatInfo(310.0, ())


def test_the_map_stop_line_stands_in_for_a_spat_that_never_came():
    core = RecordingCore()
    ControllerCycle(core, map_stop_line_m=400.0).answer(ego(1.0), replan=False)
    assert core.calls[-1]["spat"] == SpatInfo(400.0, ())
    ControllerCycle(core).answer(ego(1.0), replan=False)
    assert core.calls[-1]["spat"] is None
    cyc = ControllerCycle(core, map_stop_line_m=400.0)   # a SPaT that came wins
    good = SpatInfo(420.0, (PhaseInterval(RED, 0.0, 30.0),))
    cyc.on_spat(good, 420.0, 0.5)
    cyc.answer(ego(1.0), replan=False)
    assert core.calls[-1]["spat"] is good


def test_an_invalid_cut_in_probability_is_a_certain_cut_in():
    core = RecordingCore()
    cyc = ControllerCycle(core)
    for p, used, invalid in ((0.3, 0.3, False), (math.nan, 1.0, True), (1.5, 1.0, True), (-0.1, 1.0, True)):
        cyc.on_prediction(PredictionInput(1.0, cut_in=trajectory(1.0), cut_in_probability=p))
        cmd = cyc.answer(ego(1.0), replan=False)
        assert core.calls[-1]["cut_in_probability"] == used and cmd.cut_in_probability_invalid is invalid
    cyc.on_prediction(PredictionInput(1.0, cut_in=None, cut_in_probability=math.nan))   # no cut-in: no matter
    cmd = cyc.answer(ego(1.0), replan=False)
    assert not cmd.cut_in_probability_invalid and math.isnan(core.calls[-1]["cut_in_probability"])


def test_a_non_finite_command_becomes_comfort_braking_and_the_plan_has_no_nan():
    cmd = ControllerCycle(RecordingCore(accel=math.nan, planned=(math.nan, 1.0))).answer(ego(1.0), replan=False)
    assert cmd.accel_mps2 == -COMFORT and cmd.planned_accels_mps2 == [0.0, 1.0]
    assert cmd.mode == FALLBACK and cmd.reason == "test" and cmd.solve_time_s == 0.0


def test_with_the_real_core_a_replan_solves_and_reports_its_time():
    cyc = ControllerCycle(ControllerCore())
    cyc.on_prediction(PredictionInput(0.0))
    cmd = cyc.answer(ego(0.0, x=0.0, v=10.0), replan=True)
    assert cmd.step.result is not None and cmd.solve_time_s == cmd.step.result.solve_time_s > 0.0
    assert math.isfinite(cmd.accel_mps2)


def test_a_prediction_of_another_horizon_is_refused():
    """Predictor and controller started with different horizon_s: the controller refuses
    the prediction (the node logs it once and counts it), so it never plans on it."""
    cyc = ControllerCycle(ControllerCore())          # 20 x 0.5 s = 10 s
    assert not cyc.on_prediction(PredictionInput(10.0, horizon_s=8.0))
    assert cyc.prediction is None
    assert cyc.on_prediction(PredictionInput(10.0, horizon_s=10.0)) and cyc.prediction is not None
    assert cyc.on_prediction(PredictionInput(11.0))  # no cells, no stated horizon: taken
