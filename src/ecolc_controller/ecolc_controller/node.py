"""``ecolc_controller`` node: energy-optimal MPC acceleration for the CAV.

Subscribes ``/ego/state``, ``/traffic/prediction`` and ``/spat``; publishes
``/ego/accel_cmd`` (``ecolc_msgs/AccelCommand``) once per ego state (every 0.5 s
step): the acceleration to apply, the plan, the mode and the solve time.

Re-planning runs on the 1 s grid of ROS time (``replan_period_s``), where an ego state
waits for the ``/traffic/prediction`` of its stamp at most ``prediction_wait_s`` of wall
time; between re-plans the accepted plan is held (an ego state whose period's prediction
is still in flight waits for it as long); the supervisor falls back to the safe
law of :mod:`ecolc_controller.safe_law` (mode FALLBACK) or its safety filter (mode FILTERED; reason and cause in the command and on
``/diagnostics``) when a plan fails or inputs are missing or stale. These decisions and
the safety rules (a malformed SPaT or ``map_stop_line_m``: unknown phases count as red; a
non-finite command: comfort braking) are
:class:`~ecolc_controller.controller_cycle.ControllerCycle`'s.

With ``auth_key_file`` set, every command carries a sequence number and an HMAC tag
(:mod:`ecolc_common.msg_auth`) that the bridge's command gate verifies.
"""
from __future__ import annotations

import math
import sys
from collections import Counter

from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node

from ecolc_common import msg_auth
from ecolc_common.diagnostics import OK, WARN, DiagnosticsReporter
from ecolc_common.wall_wait import WallWait
from ecolc_common.node_util import declare_dataclass_params, spin_node
from ecolc_common.qos import DATA_QOS
from ecolc_common.timeconv import to_seconds
from ecolc_controller import convert
from ecolc_controller.controller_core import ControllerCore
from ecolc_controller.controller_cycle import REPLAN, STEP, WAIT, ControllerCycle
from ecolc_controller.mpc_params import MpcParams
from ecolc_controller.supervisor import FALLBACK, FILTERED, OPTIMAL, SupervisorParams
from ecolc_msgs.msg import AccelCommand, EgoState, SPaT, TrafficPrediction

MPC_PARAMS = ("w_accel", "w_jerk", "time_headway_min_s", "gap_min_m", "confidence_beta", "speed_max_mps",
              "accel_min_mps2", "accel_max_mps2", "spat_range_m", "timeout_s", "energy_objective",
              "recuperation_efficiency", "pace_weight", "pace_headway_s", "cut_in_mode", "queue_aware_arrival",
              "pace_while_gliding", "solver", "entrant_model", "entrant_headway_ramp_s", "entrant_accel_mps2")


class ControllerNode(Node):
    """Thin rclpy adapter around :class:`ControllerCycle` and its :class:`ControllerCore`."""

    def __init__(self, **kwargs):
        super().__init__("ecolc_controller", **kwargs)
        replan_period_s = float(self.declare_parameter("replan_period_s", 1.0).value)
        self.prediction_wait_s = float(self.declare_parameter("prediction_wait_s", 0.5).value)
        # Stop line known from the map [m] (NaN: none): red until a valid SPaT arrives.
        map_stop_line_m = float(self.declare_parameter("map_stop_line_m", math.nan).value)
        mpc_params = MpcParams(**declare_dataclass_params(self, "mpc", MpcParams, MPC_PARAMS))
        # One horizon with the predictor (launch/ecolc.launch.yaml: horizon_s), in MPC steps.
        mpc_params = mpc_params.with_horizon_s(self.declare_parameter("horizon_s", mpc_params.horizon_s).value)
        # The supervisor's horizon, step, SPaT range, safe set and solver time limit are
        # the MPC's (one wall-clock limit, mpc.timeout_s, so a lockstep run can raise it).
        self.core = ControllerCore(mpc_params, SupervisorParams.from_mpc(mpc_params))
        self.cycle = ControllerCycle(self.core, replan_period_s, map_stop_line_m)
        key_file = self.declare_parameter("auth_key_file", "").value
        self._signer = (msg_auth.Signer(msg_auth.load_key(key_file), msg_auth.accel_command_payload)
                        if key_file else None)
        self.modes, self.n_commands = Counter(), 0

        self._group = MutuallyExclusiveCallbackGroup()
        # the ego state waiting for its prediction, and whether it re-plans then
        self._wait = WallWait(self, self.prediction_wait_s, self._on_wait_timeout, self._group)
        self._pending_replan = False
        self.pub = self.create_publisher(AccelCommand, "/ego/accel_cmd", DATA_QOS)
        self.diagnostics = DiagnosticsReporter(self)
        # SPaT first: the executor takes waiting samples in subscription order, so the
        # step's SPaT is in hand when its ego state is answered.
        for cls, topic, cb in ((SPaT, "/spat", self._on_spat), (EgoState, "/ego/state", self._on_ego),
                               (TrafficPrediction, "/traffic/prediction", self._on_prediction)):
            self.create_subscription(cls, topic, cb, DATA_QOS, callback_group=self._group)
        self.get_logger().info(f"MPC {self.core.mpc.params.horizon_steps} x {self.core.mpc.params.dt_s} s, "
                               f"re-plan every {replan_period_s} s")

    # -- inputs ----------------------------------------------------------------------
    def _on_spat(self, msg: SPaT) -> None:
        if not self.cycle.on_spat(*convert.spat_from_msg(msg)):
            self.diagnostics.count("spat_rejected")
            self.get_logger().warning("ignored a malformed /spat message", throttle_duration_sec=5.0)

    def _on_prediction(self, msg: TrafficPrediction) -> None:
        prediction = convert.prediction_from_msg(msg)
        if not self.cycle.on_prediction(prediction):
            self.diagnostics.count("prediction_horizon_mismatch")
            self.get_logger().error(
                f"refused /traffic/prediction: its horizon is {prediction.horizon_s:g} s, the MPC's "
                f"{self.core.mpc.params.horizon_s:g} s; start predictor and controller with the same "
                "horizon_s (the safe law drives meanwhile)", once=True)
            return
        if self._wait.held is not None and self.cycle.prediction_answers(to_seconds(self._wait.held.header.stamp)):
            self._answer_pending()

    def _on_ego(self, msg: EgoState) -> None:
        if self._wait.held is not None:    # its prediction never came: answer with what we have
            self._answer_pending()
        action = self.cycle.ego_action(to_seconds(msg.header.stamp))
        if action in (STEP, REPLAN):
            self._answer(msg, replan=action == REPLAN)
        else:
            self._pending_replan = action == WAIT
            self._wait.hold(msg)

    def _answer_pending(self) -> None:
        self._answer(self._wait.take(), replan=self._pending_replan)

    def _on_wait_timeout(self) -> None:
        if self._wait.held is not None:   # the timer is destroyed with the wait it limits
            self.diagnostics.count("prediction_wait_timeouts")
            self._answer_pending()

    # -- control step ------------------------------------------------------------------
    def _answer(self, ego_msg: EgoState, replan: bool) -> None:
        cmd = self.cycle.answer(convert.ego_from_msg(ego_msg), replan)
        if cmd.cut_in_probability_invalid:
            self.diagnostics.count("cut_in_probability_invalid")
            self.get_logger().warning("cut-in probability outside [0, 1]: taken as 1", once=True)
        out = convert.command_msg(cmd, ego_msg.header, self.core.mpc.params.dt_s)
        self.pub.publish(self._signer.sign(out) if self._signer is not None else out)
        self.n_commands += 1
        self.modes[cmd.mode] += 1
        if cmd.mode in (FALLBACK, FILTERED):
            self.diagnostics.set_level(WARN, f"{cmd.mode}: {cmd.reason}")
        elif cmd.mode == OPTIMAL:
            self.diagnostics.set_level(OK, "optimal control")
        for mode, n in self.modes.items():
            self.diagnostics.set(f"steps_{mode}", n)
        if cmd.step.result is not None:
            self.diagnostics.set("last_solve_time_ms", f"{1000 * cmd.step.result.solve_time_s:.1f}")
        self.diagnostics.publish(ego_msg.header.stamp)


def main(args=None) -> int:
    """Executable: ``ros2 run ecolc_controller controller --ros-args -p use_sim_time:=true``."""
    return spin_node(ControllerNode, args)


if __name__ == "__main__":
    sys.exit(main())
