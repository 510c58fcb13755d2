"""``ecolc_predictor`` node: 10 s traffic prediction with lane changes for the controller.

Subscribes ``/traffic/estimate``, ``/ego/state``, ``/spat``, ``/v2v`` (the eco-oracle also the
bridge's ``/eval/future_lane_changes`` and the CAV's last plan on ``/ego/accel_cmd``); every
period (1 s of ROS time) publishes ``/traffic/prediction``: predicted cell states, lane
changes, the preceding vehicle's trajectory with sigma and a predicted cut-in's.

A cycle runs on the estimate stamped ``n × period_s`` (the first too), so in lockstep the
controller knows which prediction to wait for; its stamp is the estimate's. A due estimate
waits at most ``input_wait_s`` of wall time for the ``/ego/state`` and ``/v2v`` of its
step while those are flowing but not in yet (``input_wait_timeouts`` counts the waits
that ran out), so the cycle never takes the previous step's inputs by accident of delivery. Parameter
``lane_change_model`` false gives the paper's baseline (standard PW, no lane changes);
``lane_change.variant`` selects the LC model (``LaneChangeParams``); ``road.lane_ends``: the
lanes that end (map data). Malformed estimates are dropped and counted on ``/diagnostics``;
V2V reports are validated as in the estimator.
Scheduling, validation, clipping, freshness and the report filter are :class:`PredictorCycle`
(shared with the evaluation), the V2V merge and the oracle's inputs
:mod:`ecolc_predictor.predictor_inputs`; this node only converts (:mod:`ecolc_predictor.convert`).

One source of V2V, as in the estimator (:class:`~ecolc_common.input_gate.InputGate`,
``v2v_source_node``, ``auth_key_file``); a second array of one step is merged by vehicle id.
"""
from __future__ import annotations

import sys

from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node

from ecolc_common import msg_auth
from ecolc_common.diagnostics import OK, WARN, DiagnosticsReporter
from ecolc_common.input_gate import InputGate
from ecolc_common.wall_wait import WallWait
from ecolc_common.node_util import declare_dataclass_params, declare_road_layout, spin_node
from ecolc_common.qos import DATA_QOS
from ecolc_common.timeconv import to_seconds, to_time_msg
from ecolc_model.params import CellModelParams, LaneChangeParams
from ecolc_msgs.msg import AccelCommand, EgoState, SPaT, TrafficPrediction, TrafficState, V2VArray
from ecolc_predictor import convert
from ecolc_predictor.predictor_cycle import (STATUS_MALFORMED, STATUS_NEGATIVE_STAMP, STATUS_OK, PredictorCycle,
                                             inputs_in_flight)
from ecolc_predictor.predictor_core import PredictorSettings
from ecolc_predictor.predictor_inputs import FutureLaneChanges, merge_v2v

CELL_PARAMS = ("cell_length_m", "v0_mps", "rho_jam_veh_per_m", "c_mps", "tau_s", "c0_sq_m2_per_s2",
               "epsilon_veh_per_m", "red_light_cells")
LC_PARAMS = ("variant", "threshold", "reaction_time_s", "decel_mps2", "vehicle_length_m", "min_gap_m", "horizon_s",
             "leader_range_m", "speed_gain", "speed_gain_right", "follower_reaction_time_s", "cav_reaction_time_s",
             "assertive", "blocked_holdoff_s", "probability_near", "probability_far", "probability_gating",
             "particle_motion", "accel_mps2", "assertive_first_step", "probability_located_factor", "min_probability",
             "mandatory_strategic", "lookahead_left", "mandatory_gap_relief", "closed_lane_lookahead_m",
             "mandatory_probability", "mandatory_probability_located", "mandatory_min_lookahead_speed_mps")


class PredictorNode(Node):
    """Thin rclpy adapter around :class:`PredictorCycle`."""

    def __init__(self, **kwargs):
        super().__init__("ecolc_predictor", **kwargs)
        self.period_s = float(self.declare_parameter("period_s", 1.0).value)
        self.lc_enabled = bool(self.declare_parameter("lane_change_model", True).value)
        # evaluation only (eco-oracle): told lane changes replace the LC model's (how: oracle_mode)
        self.oracle = bool(self.declare_parameter("oracle", False).value)
        self.future = FutureLaneChanges()
        settings = PredictorSettings(horizon_s=float(self.declare_parameter("horizon_s", 10.0).value),
                                     dt_s=float(self.declare_parameter("dt_s", 1.0).value),
                                     lane_change_model=self.lc_enabled,
                                     oracle_mode=str(self.declare_parameter("oracle_mode", "full").value))
        self.cell = CellModelParams(**declare_dataclass_params(self, "cell", CellModelParams, CELL_PARAMS))
        self.lc = LaneChangeParams(**declare_dataclass_params(self, "lane_change", LaneChangeParams, LC_PARAMS))
        self.cycle = PredictorCycle(self.cell, self.lc, settings, self.period_s, declare_road_layout(self))
        self._ego, self._v2v, self._spat, self._plan = None, None, None, None   # latest inputs
        # wall seconds a due estimate waits for its step's /ego/state and /v2v when they are
        # flowing but not in yet (processes: DDS does not order them against the estimate)
        self.input_wait_s = float(self.declare_parameter("input_wait_s", 0.05).value)

        group = MutuallyExclusiveCallbackGroup()
        self._wait = WallWait(self, self.input_wait_s, self._on_hold_timeout, group)   # an estimate and its inputs
        self.pub = self.create_publisher(TrafficPrediction, "/traffic/prediction", DATA_QOS)
        self.diagnostics = DiagnosticsReporter(self)
        self.v2v_gate = InputGate(self, self.diagnostics, "/v2v", "v2v_source_node", "sumo_bridge",
                                  msg_auth.v2v_array_payload, "v2v")
        # inputs first, the trigger (/traffic/estimate) last: waiting samples go in subscription order
        subs = [(EgoState, "/ego/state", self._on_ego), (V2VArray, "/v2v", self._on_v2v),
                (SPaT, "/spat", self._on_spat)]
        if self.oracle:
            subs += [(TrafficPrediction, "/eval/future_lane_changes", self._on_future),
                     (AccelCommand, "/ego/accel_cmd", self._on_plan)]
        for cls, topic, cb in subs + [(TrafficState, "/traffic/estimate", self._on_estimate)]:
            self.create_subscription(cls, topic, cb, DATA_QOS, callback_group=group)
        self.get_logger().info(f"predicting {settings.horizon_s} s every {self.period_s} s, "
                               f"lane-change model {'on' if self.lc_enabled else 'off (standard PW)'}")

    @property
    def core(self):
        return self.cycle.core

    @property
    def n_cycles(self) -> int:
        return self.cycle.n_cycles

    def _on_ego(self, msg: EgoState) -> None:
        self._ego = convert.ego_from_msg(msg)
        self._release_if_complete()

    def _on_v2v(self, msg: V2VArray) -> None:
        if self.v2v_gate.admit(msg):
            self._v2v, merged = merge_v2v(self._v2v, convert.v2v_from_msg(msg))
            if merged:   # a second array of this step from the bound source: merged, never a replacement
                self.diagnostics.count("v2v_arrays_merged")
            self._release_if_complete()

    def _in_flight(self, t_s: float) -> tuple:
        return inputs_in_flight(t_s, self._ego.time_s if self._ego else None,
                                self._v2v.stamp_s if self._v2v else None, self.period_s)

    def _release_if_complete(self) -> None:
        if self._wait.held is not None and not self._in_flight(to_seconds(self._wait.held.header.stamp)):
            self._cycle(self._wait.take())

    def _on_hold_timeout(self) -> None:
        if self._wait.held is not None:     # the timer is destroyed with the hold it limits
            self.diagnostics.count("input_wait_timeouts")
            self._cycle(self._wait.take())

    def _on_spat(self, msg: SPaT) -> None:
        spat = convert.spat_from_msg(msg)
        if spat is None:
            self.diagnostics.count("spat_rejected")
        self._spat = spat or self._spat

    def _on_future(self, msg: TrafficPrediction) -> None:
        self.future.add(to_seconds(msg.header.stamp), convert.lane_changes_from_msg(msg))

    def _on_plan(self, msg: AccelCommand) -> None:
        self._plan = convert.plan_from_msg(msg)

    def _on_estimate(self, msg: TrafficState) -> None:
        if self._wait.held is not None:     # a newer estimate: the held one goes with what it has
            self._cycle(self._wait.take())
        t_s = to_seconds(msg.header.stamp)
        if self.cycle.due(t_s) and self._in_flight(t_s):
            self._wait.hold(msg)
            return
        self._cycle(msg)

    def _cycle(self, msg: TrafficState) -> None:
        est = convert.estimate_from_msg(msg)
        override = None
        if self.oracle and self.cycle.due(est.t_s):
            override, missing = self.future.at(est.t_s)
            if missing:
                self.diagnostics.count("oracle_future_missing")
        v2v = self._v2v
        out = self.cycle.run(est, v2v.reports if v2v else (), v2v.stamp_s if v2v else None, self._ego,
                             spat=self._spat, lane_change_override=override, ego_plan=self._plan)
        if out.status in (STATUS_NEGATIVE_STAMP, STATUS_MALFORMED):
            self.diagnostics.count(out.status)
        if out.status == STATUS_MALFORMED:
            self.get_logger().warning("dropped a malformed /traffic/estimate", throttle_duration_sec=5.0)
            self.diagnostics.set_level(WARN, "malformed estimate dropped")
            self.diagnostics.publish(msg.header.stamp)
            return
        if out.status != STATUS_OK:
            return   # predictions run at t = n * period_s (what the controller waits for)
        for reason, n in out.rejected.items():
            self.diagnostics.count(f"reports_dropped_{reason}", n)
        pred = out.prediction
        self.pub.publish(convert.prediction_msg(pred, msg, self.lc_enabled))
        self.diagnostics.set("cycles", self.n_cycles)
        self.diagnostics.set("lane_changes_predicted_last_cycle", len(pred.events))
        self.diagnostics.set("cut_ins_predicted_last_cycle", sum(pred.in_front_of_ego))
        self.diagnostics.set_level(*((OK, "predicting") if out.ego_used else
                                     (WARN, "no recent /ego/state: no preceding-vehicle trajectory")))
        self.diagnostics.publish(to_time_msg(est.t_s))


def main(args=None) -> int:
    """Executable: ``ros2 run ecolc_predictor predictor --ros-args -p use_sim_time:=true``."""
    return spin_node(PredictorNode, args)


if __name__ == "__main__":
    sys.exit(main())
