"""``ecolc_estimator`` node: UKF traffic-state estimate of the cells ahead.

Subscribes ``/v2v``, ``/ego/state`` and ``/spat``; every estimation period (0.5 s of
ROS time) publishes ``/traffic/estimate`` (``ecolc_msgs/TrafficState``: density and
speed per lane and cell with their variances).

When a cycle runs and with which reports (the ``n × period_s`` grid, the CAV's own
``/ego/state`` within ``ego_tolerance_s``, the ego wait of at most ``ego_wait_s`` wall
time, predict-only cycles after ``3 × period_s`` without ``/v2v``) is decided by
:class:`~ecolc_estimator.estimator_cycle.EstimatorCycle` (pure functions of stamps; its
docstring has the rules). V2V only from the bound source
(:class:`~ecolc_common.input_gate.InputGate`: ``v2v_source_node``, ``auth_key_file``);
bad reports are dropped by :class:`~ecolc_model.report_filter.ReportFilter`. Both
count what they drop on ``/diagnostics``.
"""
from __future__ import annotations

import sys

from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node

from ecolc_common import msg_auth
from ecolc_common.diagnostics import OK, WARN, DiagnosticsReporter
from ecolc_common.input_gate import InputGate
from ecolc_common.node_util import declare_dataclass_params, spin_node
from ecolc_common.qos import DATA_QOS
from ecolc_common.timeconv import to_seconds, to_time_msg
from ecolc_common.wall_wait import WallWait
from ecolc_estimator import convert
from ecolc_estimator.estimator_cycle import COUNT, CYCLE, EstimatorCycle
from ecolc_estimator.estimator_core import EstimatorCore
from ecolc_estimator.ukf_core import UKFParams
from ecolc_model.cell_model import SignalTiming
from ecolc_model.grid import CellGrid
from ecolc_model.params import CellModelParams
from ecolc_model.report_filter import ReportLimits
from ecolc_msgs.msg import EgoState, SPaT, TrafficState, V2VArray

#: ROS parameter name -> (dataclass, field) for the tunable model settings.
CELL_PARAMS = ("cell_length_m", "v0_mps", "rho_jam_veh_per_m", "c_mps", "tau_s", "c0_sq_m2_per_s2",
               "epsilon_veh_per_m", "red_light_cells")
UKF_PARAMS = ("q_density_per_s", "q_speed_per_s", "sigma_speed_mps", "sigma_spacing_rel",
              "sigma_spacing_min_m", "max_spacing_m", "p0_density_std", "p0_speed_std", "alpha",
              "filter_form", "band_cells", "analysis_cells", "analysis_halo_cells")
LIMIT_PARAMS = ("speed_max_mps", "accel_abs_max_mps2", "max_age_s", "future_tolerance_s", "jump_margin_m")


class EstimatorNode(Node):
    """Thin rclpy adapter around :class:`EstimatorCycle` (when) and :class:`EstimatorCore` (what)."""

    def __init__(self, **kwargs):
        super().__init__("ecolc_estimator", **kwargs)
        self.period_s = float(self.declare_parameter("period_s", 0.5).value)
        self.trigger = EstimatorCycle(self.period_s, float(self.declare_parameter("ego_wait_s", 0.05).value),
                                    float(self.declare_parameter("ego_tolerance_s", 0.25).value))
        n_lanes = int(self.declare_parameter("n_lanes", 2).value)
        corridor_length_m = float(self.declare_parameter("corridor_length_m", 850.0).value)
        origin_m = float(self.declare_parameter("origin_m", 0.0).value)
        cell = CellModelParams(**declare_dataclass_params(self, "cell", CellModelParams, CELL_PARAMS))
        ukf = UKFParams(**declare_dataclass_params(self, "ukf", UKFParams, UKF_PARAMS))
        grid = CellGrid.covering(n_lanes, corridor_length_m, cell.cell_length_m, origin_m)
        # reports up to the corridor's end (the last cell may reach past it)
        limits = ReportLimits(corridor_length_m=origin_m + corridor_length_m, n_lanes=n_lanes,
                              **declare_dataclass_params(self, "limits", ReportLimits, LIMIT_PARAMS))
        self.core = EstimatorCore(grid, cell, ukf, limits, self.period_s)
        self._spat, self.n_cycles, self.n_predict_only = None, 0, 0

        self._group = MutuallyExclusiveCallbackGroup()
        # the ego wait: the stamp of the held array, limited in wall time
        self._ego_wait = WallWait(self, self.trigger.ego_wait_s, lambda: self._do(self.trigger.on_wait_timeout()),
                                  self._group)
        self.pub = self.create_publisher(TrafficState, "/traffic/estimate", DATA_QOS)
        self.diagnostics = DiagnosticsReporter(self)
        self.v2v_gate = InputGate(self, self.diagnostics, "/v2v", "v2v_source_node", "sumo_bridge",
                                  msg_auth.v2v_array_payload, "v2v")
        # Inputs before the trigger: when samples of several topics wait at once, rclpy's
        # executor takes them in subscription order, so this step's ego state and SPaT are
        # in hand when its /v2v array runs the cycle (lockstep determinism).
        for cls, topic, cb in ((SPaT, "/spat", self._on_spat), (EgoState, "/ego/state", self._on_ego),
                               (V2VArray, "/v2v", self._on_v2v)):
            self.create_subscription(cls, topic, cb, DATA_QOS, callback_group=self._group)
        self.create_timer(self.period_s, lambda: self._do(self.trigger.on_tick(self._now_s())),
                          callback_group=self._group)
        self.get_logger().info(f"estimating {grid.n_lanes} lanes x {self.core.n_cells} cells of "
                               f"{cell.cell_length_m} m every {self.period_s} s")

    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_ego(self, msg: EgoState) -> None:
        self._do(self.trigger.on_ego(convert.ego_report_from_msg(msg)))

    def _on_v2v(self, msg: V2VArray) -> None:
        if self.v2v_gate.admit(msg):
            self._do(self.trigger.on_v2v(to_seconds(msg.header.stamp), convert.reports_from_msg(msg), self._now_s()))
        elif self.v2v_gate.gate.key_mismatch:   # predict only, on the array's step (a lockstep bridge goes on)
            self._do(self.trigger.on_v2v(to_seconds(msg.header.stamp), [], self._now_s()))

    def _on_spat(self, msg: SPaT) -> None:
        spat = convert.spat_from_msg(msg)
        if spat is None:
            self.diagnostics.count("spat_rejected")
            self.get_logger().warning("ignored a malformed /spat message", throttle_duration_sec=5.0)
        self._spat = spat or self._spat

    def _do(self, actions) -> None:
        """Carry out the trigger's actions in order, then start or stop the ego wait."""
        for a in actions:
            if a.kind == CYCLE:
                self._run_cycle(a.t_s, list(a.reports))
            elif a.kind == COUNT:
                self.diagnostics.count(a.text)
            else:
                self.get_logger().warning(a.text, throttle_duration_sec=5.0)
        if self.trigger.held_s != self._ego_wait.held:
            self._ego_wait.take()
            if self.trigger.held_s is not None:
                self._ego_wait.hold(self.trigger.held_s)

    def _run_cycle(self, t_s: float, reports) -> None:
        spat, core = self._spat, self.core
        signal = None if spat is None else SignalTiming.at_stop_line(
            spat.stop_line_m, spat.red_intervals(), core.grid.origin_m, core.cell_params.cell_length_m)
        est = self.core.cycle(t_s, reports, signal)
        self.n_cycles += 1
        self.pub.publish(convert.traffic_state_msg(est, self.core.grid))
        d, log = self.diagnostics, self.get_logger()
        for reason, n in est.rejected.items():
            d.count(f"reports_dropped_{reason}", n)
        if est.rejected:
            log.warning("dropped V2V reports: " + ", ".join(f"{k}={v}" for k, v in sorted(est.rejected.items())),
                        throttle_duration_sec=5.0)
        if est.reset:
            d.count("filter_resets_time_jump")
            log.warning("time went backwards or jumped ahead: estimator restarted")
        self.n_predict_only += bool(est.predict_only)
        d.set_level(*((WARN, "no usable V2V reports: predicting only") if est.predict_only else (OK, "estimating")))
        d.set("cycles", self.n_cycles)
        d.set("measurements_last_cycle", est.n_measurements)
        d.set("covariance_repairs", self.core.ukf.covariance_repairs)
        if est.nonfinite_reset:
            d.count("nonfinite_state_reset")
            log.error("UKF state became non-finite: filter restarted from the prior")
        d.publish(to_time_msg(t_s))


def main(args=None) -> int:
    """Executable: ``ros2 run ecolc_estimator estimator --ros-args -p use_sim_time:=true``."""
    return spin_node(EstimatorNode, args)


if __name__ == "__main__":
    sys.exit(main())
