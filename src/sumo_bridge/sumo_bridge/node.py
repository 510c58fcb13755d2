"""``sumo_bridge`` node: SUMO (libsumo) as the road of the ecolc graph.

Every simulation step it publishes ``/clock``, ``/v2v`` (connected vehicles only),
``/ego/state``, ``/spat`` (within V2I range) and ``/sim/ground_truth``
(:mod:`sumo_bridge.step_outputs`) and applies ``/ego/accel_cmd`` to the CAV: the
commands of the bound ``controller_node`` (``auth_key_file``: HMAC-tagged; with a key
the ``/v2v`` arrays are signed too) that pass the command gate, else its safe action
(:mod:`sumo_bridge.command_input`). When it steps is :mod:`sumo_bridge.lockstep`'s
(``lockstep``, the default: each step waits for its answers up to
``lockstep_timeout_s`` of wall time, then the last command holds; ``realtime``:
``realtime_factor`` x the wall-clock rate). Parameters:
:class:`~sumo_bridge.bridge_params.BridgeParams` and ``gate.*``. With ``cav_mode``
``krauss`` or ``glosa`` SUMO drives the CAV and commands are ignored. At the end of a
run (CAV left the segment, end time, SIGINT/SIGTERM or a SUMO error) it writes
``summary.json`` (:mod:`sumo_bridge.run_summary`) into the run folder and exits.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node

from ecolc_common import msg_auth
from ecolc_common.diagnostics import ERROR, DiagnosticsReporter
from ecolc_common.node_util import declare_dataclass_params, spin_until_finished
from ecolc_common.qos import DATA_QOS
from ecolc_msgs.msg import AccelCommand, TrafficPrediction, TrafficState
from sumo_bridge import run_summary
from sumo_bridge.bridge_params import BridgeParams
from sumo_bridge.command_input import CommandInput
from sumo_bridge.drive_log import DriveLog
from sumo_bridge.interventions import InterventionLog
from sumo_bridge.lockstep import STEP_TIMER_S, StepClock, msg_stamp_ns
from sumo_bridge.paths import new_run_dir
from sumo_bridge.scenario import ScenarioError, default_scenario_path, load_scenario, parse_override_items
from sumo_bridge.sim import SimulationError, SumoSession
from sumo_bridge.peer_wait import bridge_peers
from sumo_bridge.step_outputs import StepOutputs


class SumoBridge(Node):
    """Thin rclpy adapter around :class:`SumoSession` and :class:`StepClock`."""

    def __init__(self, **kwargs):
        super().__init__("sumo_bridge", **kwargs)
        self.params = p = BridgeParams(**declare_dataclass_params(self, "", BridgeParams))
        self.clock_mode = p.clock_mode   # what a driver of the bridge checks (ecolc_system.loopback)
        self._created, self._start_requested = time.monotonic(), not p.start_paused
        self.scenario = load_scenario(p.scenario or str(default_scenario_path()),
                                      overrides=parse_override_items(p.overrides))
        step_s = self.scenario.simulation.step_s
        self.counts, self.interventions = run_summary.BridgeCounts(), InterventionLog()
        self.diagnostics = DiagnosticsReporter(self)
        key = msg_auth.load_key(p.auth_key_file) if p.auth_key_file else None   # KeyFileError: a clear start-up error
        self.commands = CommandInput(self, self.diagnostics, self.counts, step_s, p.controller_node, key)
        # who drove the CAV (summary "driven_by"; SUMO driving an external-mode CAV is an error)
        self.drive_log = DriveLog(p.cav_mode, p.lockstep, grace_s=self.commands.gate.params.command_timeout_s)
        self.clock = StepClock(p.clock_mode, step_s, p.realtime_factor, p.lockstep_timeout_s,
                               command=p.cav_mode == "external", estimate=p.wait_for_estimate,
                               prediction_period_s=p.prediction_period_s if p.wait_for_prediction else None)
        self.finished, self.exit_code, self.summary = False, 0, None
        self._session: SumoSession | None = None
        self._ego_present = False    # the CAV was in the network after the last step
        self._wall_start = time.monotonic()
        self._last_diag_t, self._t_s = -float("inf"), 0.0

        group = MutuallyExclusiveCallbackGroup()
        self.outputs = StepOutputs(self, self.scenario, p.publish_ground_truth, p.oracle_horizon_s > 0.0,
                                   msg_auth.Signer(key, msg_auth.v2v_array_payload) if key else None)
        answers = {"/ego/accel_cmd": self.create_subscription(AccelCommand, "/ego/accel_cmd", self._on_command,
                                                              DATA_QOS, callback_group=group)}
        for wanted, cls, topic, callback in (
                (p.wait_for_estimate, TrafficState, "/traffic/estimate", self._on_estimate),
                (p.wait_for_prediction, TrafficPrediction, "/traffic/prediction", self._on_prediction)):
            if wanted:   # lockstep answers besides the command
                answers[topic] = self.create_subscription(cls, topic, callback, DATA_QOS, callback_group=group)
        self._peers = bridge_peers(p, self.outputs, answers, self.get_logger().warning)   # by hand: who answers
        # (a no-argument callback: an rclpy that hands a timer callback its TimerInfo
        # must not fill poll's wait_expired)
        self._timer = self.create_timer(STEP_TIMER_S, lambda: self.poll(), callback_group=group)
        self._timer_s = STEP_TIMER_S
        self.run_dir = Path(p.run_dir) if p.run_dir else new_run_dir(self.scenario.name, p.cav_mode)
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self.get_logger().info(
            f"scenario '{self.scenario.name}' (seed {self.scenario.seed}), cav_mode={p.cav_mode}, "
            f"clock_mode={p.clock_mode}, run_dir={self.run_dir}")

    def start(self) -> None:
        """Let a bridge made with ``start_paused`` take its first step."""
        self._start_requested = True

    # -- answers -------------------------------------------------------------------------
    def _on_command(self, msg: AccelCommand) -> None:
        if self.finished:
            return
        verdict = self.commands.offer(msg, self._t_s)
        if verdict.accepted:
            self.interventions.observe(msg.mode, msg.cause)
        if not CommandInput.answers_step(verdict):
            return
        stamp = msg_stamp_ns(msg.header.stamp)
        if self.clock.lockstep.is_older(stamp):
            self.counts.commands_late += 1
            self.diagnostics.count("commands_for_older_steps")
        self._answered("command", stamp)

    def _on_estimate(self, msg: TrafficState) -> None:
        self._answered("estimate", msg_stamp_ns(msg.header.stamp))

    def _on_prediction(self, msg: TrafficPrediction) -> None:
        self._answered("prediction", msg_stamp_ns(msg.header.stamp))

    def _answered(self, kind: str, stamp: int) -> None:
        """Lockstep: one of the answers for the awaited step arrived; advance when all did."""
        if not self.finished and self.clock.lockstep.answer(kind, stamp):
            self._advance()

    # -- stepping ----------------------------------------------------------------------
    @property
    def awaiting(self) -> bool:
        """A lockstep step waits for its answers (command, estimate, prediction)."""
        return self.clock.lockstep.waiting

    @property
    def steps(self) -> int:
        """Simulation steps taken so far."""
        return self.counts.steps

    def lockstep_wait_left_s(self) -> float:
        """Wall time left before the awaited answers time out [s] (inf: none awaited)."""
        return self.clock.lockstep.wait_left_s(time.monotonic())

    def poll(self, wait_expired: bool = False) -> None:
        """The stepping timer's work (or a driver's, :class:`ecolc_system.loopback.LoopbackGraph`): start
        SUMO once started and the peers match, step unless answers are awaited (``wait_expired``: they time out)."""
        if self.finished:
            return
        if self._session is None:
            if self._start_requested and self._peers.ready(time.monotonic() - self._created - self.params.start_delay_s):
                self._start_session()
            return
        tick = self.clock.tick(time.monotonic(), wait_expired)
        if tick.timed_out:
            self.counts.lockstep_timeouts += 1
            self.diagnostics.count("lockstep_timeouts")
            self.get_logger().warning(
                f"no {' and '.join(tick.timed_out)} for t={self._t_s:.1f} s within {self.clock.lockstep.timeout_s} "
                "s: advancing (the last command holds)", throttle_duration_sec=5.0)
        if tick.advance:
            self._advance()

    def _start_session(self) -> None:
        p = self.params
        try:
            events = run_summary.oracle_events(p.oracle_horizon_s, p.oracle_events_file)
            self._session = SumoSession(self.scenario, self.run_dir, cav_mode=p.cav_mode, oracle_events=events)
            self._session.start()
        except (SimulationError, ScenarioError, OSError, ValueError) as exc:   # ValueError: a bad events file
            self._fail(f"could not start SUMO: {exc}")
            return
        self._wall_start = time.monotonic()
        self.clock.start(self._wall_start)
        self._pace_timer()

    def _advance(self) -> None:
        """Apply the current command, step SUMO once, publish the step."""
        session, p = self._session, self.params
        try:
            applied = self.commands.for_step(self._t_s, self._ego_present) if p.cav_mode == "external" else None
            if applied is not None and applied.accel_mps2 is not None:
                session.apply_accel(applied.accel_mps2)
            if self._ego_present and self.drive_log.record(self._t_s, applied.accel_mps2 if applied else None,
                                                           applied.safe_cause if applied else None):
                self.get_logger().error(self.drive_log.error())   # SUMO drives an engaged CAV (once)
            result = session.step()
        except Exception as exc:  # noqa: BLE001 - also a backend failure the session did not wrap:
            # it must still end the run with its summary, not kill the executor thread
            self._fail(f"SUMO error at t={self._t_s:.1f} s: {exc}" if isinstance(exc, SimulationError)
                       else f"SUMO failed at t={self._t_s:.1f} s: {type(exc).__name__}: {exc}")
            return
        self.counts.steps += 1
        self._ego_present = result.ego is not None
        t_s = self._t_s = result.time_s
        stamp = self.outputs.publish_clock(t_s)
        try:
            self.outputs.publish_future(session, result, p.oracle_horizon_s, p.prediction_period_s)
        except SimulationError as exc:
            self._fail(f"oracle failed: {exc}")
        self.outputs.publish_spat(result)
        self.clock.stepped(t_s, result.ego is not None, time.monotonic())
        self.outputs.publish_vehicles(result)
        self.counts.ego_states += int(result.ego is not None)
        if t_s - self._last_diag_t >= 1.0:
            self._publish_diagnostics(stamp)
        self._pace_timer()
        if session.done:
            self._finish()

    def _pace_timer(self) -> None:   # the stepping timer takes the clock's period (from its next call)
        period_s = self.clock.timer_period_s()
        if period_s != self._timer_s:
            self._timer.timer_period_ns = int(period_s * 1e9)
            self._timer_s = period_s

    def _publish_diagnostics(self, stamp) -> None:
        self._last_diag_t = self._t_s
        for key, value in dict(self.counts.as_dict(), sim_time_s=f"{self._t_s:.1f}",
                               sumo_overrides=self._session.overrides,
                               command_timeouts=self.commands.gate.timeouts).items():
            self.diagnostics.set(key, value)
        self.diagnostics.set_level(*self.commands.status(self.counts.lockstep_timeouts))
        self.diagnostics.publish(stamp)

    # -- end of run --------------------------------------------------------------------
    def _fail(self, message: str) -> None:
        self.get_logger().error(message)
        self.diagnostics.set_level(ERROR, message)
        self.diagnostics.publish()
        self.exit_code = 2
        self._finish(error=message)

    def _finish(self, error: str | None = None, interrupted: bool = False) -> None:
        """Write summary.json, close SUMO; idempotent."""
        if self.finished:
            return
        self.finished = True   # poll and the callbacks return at once from now on
        session_summary = run_summary.close_session(self._session, self.run_dir, self.get_logger().warning)
        bridge = run_summary.bridge_section(self.counts, self.params, time.monotonic() - self._wall_start, self._t_s)
        error = error or self.commands.key_mismatch_error or self.drive_log.error()
        self.exit_code = 1 if error is not None and self.exit_code == 0 else self.exit_code
        self.summary = run_summary.run_summary(
            session_summary, bridge, self.interventions, self.commands.summary(),
            self.scenario.name, self.scenario.seed, self.drive_log.summary(), error, interrupted)
        path = run_summary.write_summary(self.run_dir, self.summary)
        self.get_logger().info(f"run finished at t={self._t_s:.1f} s; summary written to {path}")

    def interrupt(self) -> None:
        self._finish(interrupted=True)


def main(args=None) -> int:
    """Executable: ``ros2 run sumo_bridge bridge --ros-args -p cav_mode:=krauss``."""
    return spin_until_finished(SumoBridge, args)


if __name__ == "__main__":
    sys.exit(main())
