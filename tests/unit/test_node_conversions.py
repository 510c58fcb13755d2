"""The estimator's, predictor's and controller's ``convert`` modules: messages <-> core
types (the one place per node package that touches ``ecolc_msgs``)."""
from __future__ import annotations

import math
from collections import Counter

import numpy as np

from ecolc_common.timeconv import to_time_msg
from ecolc_controller import convert as ctrl
from ecolc_controller.controller_cycle import Command
from ecolc_controller.controller_core import ControlStep
from ecolc_controller.supervisor import HOLD, ControlDecision
from ecolc_estimator import convert as est
from ecolc_estimator.estimator_core import Estimate
from ecolc_model.grid import CellGrid
from ecolc_model import ego as ego_type
from ecolc_model.reports import V2VReport
from ecolc_msgs.msg import (AccelCommand, EgoState, LaneChangeEvent, MovementState, PhaseInterval,
                            PrecedingTrajectory, SPaT, TrafficPrediction, V2VArray)
from ecolc_msgs.msg import V2VReport as V2VReportMsg
from ecolc_predictor import convert as pred


def ego_msg(t_s):
    msg = EgoState(vehicle_id="cav", lane=1, position_m=250.0, speed_mps=10.0, accel_mps2=0.5,
                   has_leader=True, gap_m=30.0, leader_speed_mps=9.0)
    msg.header.stamp = to_time_msg(t_s)
    return msg


def spat_msg(t_s, line=400.0, upcoming=((MovementState.STOP_AND_REMAIN, 0.0, 20.0),)):
    mv = MovementState(event_state=upcoming[0][0] if upcoming else MovementState.STOP_AND_REMAIN,
                       likely_end_time_s=20.0,
                       upcoming=[PhaseInterval(event_state=s, start_time_s=a, end_time_s=b) for s, a, b in upcoming])
    msg = SPaT(stop_line_position_m=line, movements=[mv])
    msg.header.stamp = to_time_msg(t_s)
    return msg


def test_v2v_and_ego_become_reports_with_their_own_stamps():
    arr = V2VArray(reports=[V2VReportMsg(vehicle_id="a", lane=0, position_m=100.0, speed_mps=10.0,
                                         accel_mps2=0.0, stamp=to_time_msg(4.5), has_leader=False,
                                         gap_m=math.nan, leader_speed_mps=math.nan)])
    arr.header.stamp = to_time_msg(5.0)
    (r,) = est.reports_from_msg(arr)
    assert isinstance(r, V2VReport) and r.stamp_s == 4.5 and r.vehicle_id == "a"
    assert pred.v2v_from_msg(arr).stamp_s == 5.0 and pred.v2v_from_msg(arr).reports == (r,)
    ego = est.ego_report_from_msg(ego_msg(5.0))
    assert ego == V2VReport("cav", 1, 250.0, 10.0, 0.5, 5.0, True, 30.0, 9.0)
    e = pred.ego_from_msg(ego_msg(5.0))
    assert e.time_s == 5.0 and e.accel_mps2 == 0.5 and e.report() == ego
    m = ctrl.ego_from_msg(ego_msg(5.0))
    assert (m.time_s, m.position_m, m.gap_m, m.leader_speed_mps) == (5.0, 250.0, 30.0, 9.0)
    # one ego type: predictor and controller hold the same value
    assert m == e and type(m) is type(e) is ego_type.EgoState


def test_traffic_state_of_an_estimate():
    rho = np.array([[0.01, 0.02], [0.03, 0.04]])
    e = Estimate(5.0, rho, rho * 100, rho / 10, rho, n_measurements=3, rejected=Counter(stale=2, nonfinite=1),
                 predict_only=False, reset=False)
    msg = est.traffic_state_msg(e, CellGrid(2, 2, 15.0, 10.0))
    assert (msg.n_lanes, msg.n_cells, msg.origin_m, msg.cell_length_m) == (2, 2, 10.0, 15.0)
    assert list(msg.density_veh_per_m) == [0.01, 0.02, 0.03, 0.04] and msg.n_reports_rejected == 3
    back = pred.estimate_from_msg(msg)
    assert back.t_s == 5.0 and list(back.speed_var) == [0.01, 0.02, 0.03, 0.04]


def test_spat_malformed_gives_none_with_the_stop_line_for_the_controller():
    good, line, stamp = ctrl.spat_from_msg(spat_msg(3.0))
    assert good.stop_line_m == 400.0 and [(p.state, p.start_s, p.end_s) for p in good.phases] == [("red", 0.0, 20.0)]
    assert est.spat_from_msg(spat_msg(3.0)).red_intervals() == ((0.0, 20.0),)
    bad = spat_msg(3.0, line=410.0, upcoming=((MovementState.STOP_AND_REMAIN, 10.0, 5.0),))   # ends before it starts
    assert ctrl.spat_from_msg(bad) == (None, 410.0, 3.0)
    assert est.spat_from_msg(bad) is None and pred.spat_from_msg(bad) is None


def test_preceding_trajectory_only_with_a_vehicle_and_consistent_sizes():
    src = bytes([PrecedingTrajectory.SOURCE_NONE, PrecedingTrajectory.SOURCE_MEASURED_LEADER])
    p = PrecedingTrajectory(time_s=[1.0, 2.0], position_m=[math.nan, 30.0], speed_mps=[0.0, 9.0],
                            sigma_m=[0.0, 1.0], source=src)
    tr = ctrl.leader_from_msg(p)
    assert tr.present.tolist() == [False, True] and tr.length_m == 0.0
    assert ctrl.leader_from_msg(PrecedingTrajectory()) is None
    assert ctrl.leader_from_msg(PrecedingTrajectory(time_s=[1.0], position_m=[1.0], speed_mps=[1.0],
                                                    sigma_m=[1.0], source=bytes([0]))) is None
    msg = TrafficPrediction(preceding=p, cut_in_probability=0.4)
    msg.header.stamp = to_time_msg(2.0)
    inp = ctrl.prediction_from_msg(msg)
    assert inp.stamp_s == 2.0 and inp.cut_in is None and inp.cut_in_probability == 0.4 and inp.leader is not None


def test_oracle_lane_changes_and_the_command():
    msg = TrafficPrediction(lane_changes=[LaneChangeEvent(time_s=3.0, position_m=200.0, from_lane=0, to_lane=1,
                                                          speed_mps=8.0, vehicle_id="v", probability=1.0)])
    (ev,) = pred.lane_changes_from_msg(msg)
    assert (ev.time_s, ev.from_lane, ev.to_lane, ev.vehicle_id) == (3.0, 0, 1, "v")
    step = ControlStep(ControlDecision(HOLD, -1.0, np.zeros(2)), None)
    header = ego_msg(4.0).header
    out = ctrl.command_msg(Command(-1.0, [0.0, 0.5], HOLD, "held", 0.0, step), header, 0.5)
    assert out.mode == AccelCommand.MODE_HOLD and out.header == header and list(out.planned_accel_mps2) == [0.0, 0.5]
    # the oracle's predictor reads the CAV's plan back from the command (stamp, step, accelerations)
    plan = pred.plan_from_msg(out)
    assert (plan.t_s, plan.dt_s, plan.accels_mps2) == (4.0, 0.5, (0.0, 0.5))
    assert pred.plan_from_msg(AccelCommand()) is None      # no plan (plan_dt_s 0, no accelerations)
