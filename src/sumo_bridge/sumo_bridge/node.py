"""``sumo_bridge`` node: SUMO (libsumo) as the road of the ecolc graph.

Every simulation step it publishes ``/clock``, ``/v2v`` (connected vehicles only),
``/ego/state``, ``/spat`` (within V2I range) and ``/sim/ground_truth``; it applies
``/ego/accel_cmd`` to the CAV. Clocking modes (docs/architecture.md, Clocking):

* ``lockstep`` (default): after publishing step *k* the bridge waits for the
  ``AccelCommand`` stamped with step *k*'s time, then advances. A command that does
  not arrive within ``lockstep_timeout_s`` (wall time) is logged and counted, and the
  last command holds for that step. Deterministic; used by tests and evaluation.
* ``realtime``: SUMO advances at ``realtime_factor`` × wall-clock rate, paced by a
  timer of one step period (it sleeps between steps); a late command means the last
  one holds, up to ``gate.command_timeout_s``.

Command gate (:mod:`sumo_bridge.command_gate`, README "Trust at the vehicle
interface"): commands are accepted only from the bound controller (parameter
``controller_node``, default ``ecolc_controller``; "" = graph detection off). With
``auth_key_file`` set, each command must carry a valid HMAC tag and a new sequence
number (:mod:`ecolc_common.msg_auth`); other publishers of ``/ego/accel_cmd`` raise an
alarm on ``/diagnostics`` and their commands are dropped. Without a key, a foreign
publisher makes the bridge apply the gate's safe action until it is gone. Accepted
commands pass the gate's bounds checks; failures, rejections and timeouts are counted
on ``/diagnostics`` and in the summary (``gate``). With a key the bridge also signs
its ``/v2v`` arrays.

With ``cav_mode`` ``krauss`` or ``glosa`` SUMO drives the CAV and commands are
ignored. At the end of a run (CAV left the segment, end time, SIGINT/SIGTERM or a
SUMO error) it writes ``summary.json`` into the run folder and exits.
"""
from __future__ import annotations

import json
import math
import signal
import sys
import time
from pathlib import Path

import rclpy
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from ecolc_common import msg_auth
from ecolc_common.cli import debug_requested, print_user_error
from ecolc_common.diagnostics import ERROR, OK, WARN, DiagnosticsReporter
from ecolc_common.node_util import build_checked, check_ros_args, declare_dataclass_params
from ecolc_common.qos import CLOCK_QOS, DATA_QOS
from ecolc_common.schedule import on_grid
from ecolc_common.timeconv import to_time_msg
from ecolc_common.source_gate import FOREIGN_PUBLISHER, KEY_MISMATCH, SourceGate
from ecolc_model.lane_change_truth import lane_changes_from_json, lane_changes_to_json
from ecolc_msgs.msg import (AccelCommand, EgoState, GroundTruth, LaneChangeEvent, SPaT, TrafficPrediction,
                            TrafficState, V2VArray)
from sumo_bridge import conversions
from sumo_bridge.command_gate import CommandGate, GateParams
from sumo_bridge.drive_log import DriveLog
from sumo_bridge.interventions import InterventionLog
from sumo_bridge.paths import new_run_dir
from sumo_bridge.scenario import ScenarioError, default_scenario_path, load_scenario, parse_override_items
from sumo_bridge.sim import SimulationError, SumoSession

CAV_MODES = ("external", "krauss", "glosa")
CLOCK_MODES = ("lockstep", "realtime")

#: Period of the stepping timer [s]: 1 ms while the timer paces the steps (real time;
#: lockstep steps that wait for nobody), 50 ms while a lockstep step waits for its
#: answers - the answer's callback advances at once, the timer only checks the
#: timeout then (polling at 1 kHz cost a third of a core while waiting).
STEP_TIMER_S = 0.001
WAIT_TIMER_S = 0.05


def _ns(t_s: float) -> int:
    return int(round(t_s * 1e9))


class SumoBridge(Node):
    """Thin rclpy adapter around :class:`sumo_bridge.sim.SumoSession`."""

    def __init__(self, **kwargs):
        super().__init__("sumo_bridge", **kwargs)
        self.declare_parameter("scenario", "")
        self.declare_parameter("run_dir", "")
        self.declare_parameter("overrides", [""])   # "key=value" items; "" entries ignored
        self.declare_parameter("cav_mode", "external")
        self.declare_parameter("clock_mode", "lockstep")
        self.declare_parameter("lockstep_timeout_s", 1.0)
        self.declare_parameter("realtime_factor", 1.0)
        self.declare_parameter("publish_ground_truth", True)
        self.declare_parameter("start_delay_s", 0.0)
        self.declare_parameter("start_paused", False)
        self.declare_parameter("wait_for_estimate", False)
        self.declare_parameter("wait_for_prediction", False)
        self.declare_parameter("prediction_period_s", 1.0)
        self.declare_parameter("controller_node", "ecolc_controller")
        self.declare_parameter("auth_key_file", "")
        # evaluation only (eco-oracle): publish the true lane changes of the next
        # oracle_horizon_s seconds on /eval/future_lane_changes (0 = off), read from a
        # previous lockstep run's lane_changes.json (ecolc_eval.oracle_replay)
        self.declare_parameter("oracle_horizon_s", 0.0)
        self.declare_parameter("oracle_events_file", "")

        self.cav_mode = self._choice("cav_mode", CAV_MODES)
        self.clock_mode = self._choice("clock_mode", CLOCK_MODES)
        self.lockstep_timeout_s = float(self.get_parameter("lockstep_timeout_s").value)
        self.realtime_factor = float(self.get_parameter("realtime_factor").value)
        self.publish_truth = bool(self.get_parameter("publish_ground_truth").value)
        # Wall time to wait before the first step, so that subscribers (a recorder)
        # have discovered the topics and miss nothing.
        self.start_delay_s = float(self.get_parameter("start_delay_s").value)
        self._created = time.monotonic()
        # start_paused: no step before start() is called, e.g. by an in-process caller
        # once every peer is matched (ecolc_system.graph.start_when_matched).
        self._start_requested = not bool(self.get_parameter("start_paused").value)
        # lockstep with SUMO driving the CAV but the estimator running (accuracy runs):
        # wait for the /traffic/estimate of each step instead of a command.
        self.wait_for_estimate = bool(self.get_parameter("wait_for_estimate").value)
        # ... and, on the predictor's time grid, for its /traffic/prediction, so that a
        # slow predictor cannot fall behind the steps (full lockstep determinism).
        self.wait_for_prediction = bool(self.get_parameter("wait_for_prediction").value)
        self.prediction_period_s = float(self.get_parameter("prediction_period_s").value)
        self.oracle_horizon_s = float(self.get_parameter("oracle_horizon_s").value)
        self.oracle_events_file = str(self.get_parameter("oracle_events_file").value)

        scenario_path = self.get_parameter("scenario").value or str(default_scenario_path())
        overrides = parse_override_items(self.get_parameter("overrides").value)
        self.scenario = load_scenario(scenario_path, overrides=overrides)
        gate_kw = declare_dataclass_params(self, "gate", GateParams, [
            f for f in GateParams.__dataclass_fields__ if f != "min_dt_s"])
        self.gate = CommandGate(GateParams(min_dt_s=self.scenario.simulation.step_s, **gate_kw))
        key_file = self.get_parameter("auth_key_file").value
        key = msg_auth.load_key(key_file) if key_file else None   # KeyFileError: a clear start-up error
        self.cmd_source = SourceGate("/ego/accel_cmd", self.get_parameter("controller_node").value,
                                     msg_auth.Verifier(key, msg_auth.accel_command_payload) if key else None,
                                     flag_tagged=True)
        # who drove the CAV (summary "driven_by"; SUMO driving an external-mode CAV is an error)
        self.drive_log = DriveLog(self.cav_mode, lockstep=self.clock_mode == "lockstep",
                                  grace_s=self.gate.params.command_timeout_s)
        self._key_mismatch_error: str | None = None
        self._v2v_signer = msg_auth.Signer(key, msg_auth.v2v_array_payload) if key else None
        self._logged_causes: set[str] = set()
        self._ego_present = False    # the CAV was in the network after the last step
        run_dir = self.get_parameter("run_dir").value
        self.run_dir = Path(run_dir) if run_dir else new_run_dir(self.scenario.name, self.cav_mode)
        self.run_dir.mkdir(parents=True, exist_ok=True)

        self.finished = False
        self.exit_code = 0
        self.summary: dict | None = None
        self.interventions = InterventionLog()
        self._session: SumoSession | None = None
        self._awaiting_ns: int | None = None     # stamp of the step whose answers we wait for
        self._awaiting: set[str] = set()         # what is still missing: "command", "estimate"
        self._wait_started = 0.0
        self._stats = {"commands_received": 0, "commands_rejected": 0, "commands_late": 0,
                       "lockstep_timeouts": 0, "steps": 0, "safe_action_steps": 0, "ego_states": 0}
        self._wall_start = time.monotonic()
        self._next_wall = self._wall_start
        self._last_diag_t = -math.inf
        self._t_s = 0.0

        group = MutuallyExclusiveCallbackGroup()
        self.pub_clock = self.create_publisher(Clock, "/clock", CLOCK_QOS)
        self.pub_v2v = self.create_publisher(V2VArray, "/v2v", DATA_QOS)
        self.pub_ego = self.create_publisher(EgoState, "/ego/state", DATA_QOS)
        self.pub_spat = self.create_publisher(SPaT, "/spat", DATA_QOS)
        self.pub_truth = self.create_publisher(GroundTruth, "/sim/ground_truth", DATA_QOS)
        self.pub_future = (self.create_publisher(TrafficPrediction, "/eval/future_lane_changes", DATA_QOS)
                           if self.oracle_horizon_s > 0.0 else None)
        self.diagnostics = DiagnosticsReporter(self)
        self.create_subscription(AccelCommand, "/ego/accel_cmd", self._on_command, DATA_QOS,
                                 callback_group=group)
        if self.wait_for_estimate:
            self.create_subscription(TrafficState, "/traffic/estimate", self._on_estimate, DATA_QOS,
                                     callback_group=group)
        if self.wait_for_prediction:
            self.create_subscription(TrafficPrediction, "/traffic/prediction", self._on_prediction, DATA_QOS,
                                     callback_group=group)
        # (a no-argument callback: an rclpy that hands a timer callback its TimerInfo
        # must not fill poll's wait_expired)
        self._timer = self.create_timer(STEP_TIMER_S, lambda: self._tick(), callback_group=group)
        self._timer_s = STEP_TIMER_S
        self.get_logger().info(
            f"scenario '{self.scenario.name}' (seed {self.scenario.seed}), cav_mode={self.cav_mode}, "
            f"clock_mode={self.clock_mode}, run_dir={self.run_dir}")

    # -- parameters ------------------------------------------------------------------
    def _choice(self, name: str, allowed: tuple[str, ...]) -> str:
        value = self.get_parameter(name).value
        if value not in allowed:
            raise ValueError(f"parameter {name}: '{value}' is not one of {', '.join(allowed)}")
        return value

    def start(self) -> None:
        """Let a bridge made with ``start_paused`` take its first step."""
        self._start_requested = True

    # -- command input -----------------------------------------------------------------
    def _on_command(self, msg: AccelCommand) -> None:
        if self.finished:
            return
        stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        self._check_publishers()   # a failed tag is a rogue or a key mismatch: decide on the current graph
        verdict = self.gate.offer(self._t_s, stamp_ns * 1e-9, float(msg.accel_mps2), self.cmd_source.admit(msg))
        if verdict.accepted:
            self._stats["commands_received"] += 1
            self.interventions.observe(msg.mode, msg.cause)
        else:
            self._stats["commands_rejected"] += 1
            self.diagnostics.count(f"commands_rejected_{verdict.reason}")
            if verdict.reason == KEY_MISMATCH:
                self._report_key_mismatch()
            else:
                self._log_once(verdict.reason, f"rejected /ego/accel_cmd ({verdict.reason}) stamped "
                           f"{stamp_ns * 1e-9:.2f} s at t={self._t_s:.2f} s"
                           + ("" if verdict.authentic else ": dropped, not from the bound controller"))
            # Only the bound controller answers a lockstep step; without authentication a
            # foreign publisher's command cannot be told apart (the safe action applies).
            # A key mismatch is the bound controller's answer too (it cannot be repaired).
            if not (verdict.authentic or verdict.reason in (FOREIGN_PUBLISHER, KEY_MISMATCH)):
                return
        if self._awaiting_ns is not None and stamp_ns < self._awaiting_ns:
            self._stats["commands_late"] += 1
            self.diagnostics.count("commands_for_older_steps")
        self._answered("command", stamp_ns)

    def _report_key_mismatch(self) -> None:
        """One ERROR line the first time: a configuration error, not a rogue."""
        if self._key_mismatch_error is not None:
            return
        why = ("the controller signs its commands but this bridge has no auth_key_file"
               if not self.cmd_source.authenticated else
               f"the commands of '{self.cmd_source.bound_node}', the only publisher, fail authentication "
               "(it has another auth_key_file, or none)")
        self._key_mismatch_error = (f"key mismatch on /ego/accel_cmd: {why}; give every node the same "
                                    "auth_key_file. Applying the safe action for the rest of the run")
        self.get_logger().error(self._key_mismatch_error)

    def _log_once(self, cause: str, message: str) -> None:
        """A warning the first time ``cause`` happens in this run (then only counted)."""
        if cause not in self._logged_causes:
            self._logged_causes.add(cause)
            self.get_logger().warning(message + " (logged once; counted on /diagnostics)")

    def _check_publishers(self) -> None:
        """Graph detection: publishers of /ego/accel_cmd other than the bound controller."""
        infos = self.get_publishers_info_by_topic("/ego/accel_cmd")
        appeared, gone = self.cmd_source.set_publishers((i.node_name, i.node_namespace) for i in infos)
        for name in appeared:
            self.diagnostics.count("foreign_publisher_alarms")
            action = ("its commands fail authentication and are dropped" if self.cmd_source.authenticated
                      else "no authentication: applying the safe action until it is gone")
            self.get_logger().error(f"ALARM: node {name} publishes /ego/accel_cmd but is not the bound "
                                    f"controller '{self.cmd_source.bound_node}': {action}")
        for name in gone:
            self.get_logger().warning(f"foreign publisher {name} of /ego/accel_cmd is gone")
        if appeared or gone:
            self.diagnostics.set("foreign_publishers", ",".join(self.cmd_source.foreign))

    def _on_estimate(self, msg: TrafficState) -> None:
        self._answered("estimate", msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)

    def _on_prediction(self, msg: TrafficPrediction) -> None:
        self._answered("prediction", msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)

    def _answered(self, kind: str, stamp_ns: int) -> None:
        """Lockstep: one of the answers for the awaited step arrived; advance when all did."""
        if self.finished or self._awaiting_ns is None or stamp_ns != self._awaiting_ns:
            return
        self._awaiting.discard(kind)
        if not self._awaiting:
            self._awaiting_ns = None
            self._advance()

    def _await(self, kind: str, t_s: float) -> None:
        self._awaiting_ns = _ns(t_s)
        self._awaiting.add(kind)
        self._wait_started = time.monotonic()

    # -- stepping ----------------------------------------------------------------------
    @property
    def awaiting(self) -> bool:
        """A lockstep step waits for its answers (command, estimate, prediction)."""
        return self._awaiting_ns is not None

    @property
    def steps(self) -> int:
        """Simulation steps taken so far."""
        return self._stats["steps"]

    def lockstep_wait_left_s(self) -> float:
        """Wall time left before the awaited answers time out [s] (inf: none awaited)."""
        if self._awaiting_ns is None:
            return math.inf
        return max(0.0, self.lockstep_timeout_s - (time.monotonic() - self._wait_started))

    def poll(self, wait_expired: bool = False) -> None:
        """What the stepping timer does, for a caller that drives the bridge itself
        (:class:`ecolc_system.loopback.LoopbackGraph`): start SUMO once started, take the
        next step unless answers are awaited; ``wait_expired``: the awaited answers count
        as timed out now (the lockstep timeout: counted, the last command holds)."""
        self._tick(wait_expired)

    def _tick(self, wait_expired: bool = False) -> None:
        if self.finished:
            return
        if self._session is None:
            if self._start_requested and time.monotonic() - self._created >= self.start_delay_s:
                self._start_session()
            return
        if self._awaiting_ns is not None:
            if not wait_expired and time.monotonic() - self._wait_started < self.lockstep_timeout_s:
                return
            self._stats["lockstep_timeouts"] += 1
            self.diagnostics.count("lockstep_timeouts")
            missing = " and ".join(sorted(self._awaiting))
            self.get_logger().warning(
                f"no {missing} for t={self._t_s:.1f} s within {self.lockstep_timeout_s} s: "
                "advancing (the last command holds)", throttle_duration_sec=5.0)
            self._awaiting_ns = None
            self._awaiting.clear()
        if self.clock_mode == "realtime":
            # The timer fires once per step period (it sleeps in between); half a period
            # of slack absorbs its jitter without skipping a step.
            period = self._idle_period_s()
            now = time.monotonic()
            if now < self._next_wall - 0.5 * period:
                return
            self._next_wall = max(self._next_wall + period, now - 1.0)
        self._advance()

    def _idle_period_s(self) -> float:
        """Stepping timer period while no lockstep answer is awaited: one step period in
        real time, STEP_TIMER_S in lockstep."""
        if self.clock_mode == "realtime":
            return self.scenario.simulation.step_s / self.realtime_factor
        return STEP_TIMER_S

    def _start_session(self) -> None:
        try:
            events = None
            if self.oracle_horizon_s > 0.0:
                if not self.oracle_events_file:
                    raise ValueError("oracle_horizon_s > 0 needs oracle_events_file (a previous run's "
                                     "lane_changes.json; python -m ecolc_eval.oracle_replay makes them)")
                events = lane_changes_from_json(Path(self.oracle_events_file).read_text())
            self._session = SumoSession(self.scenario, self.run_dir, cav_mode=self.cav_mode,
                                        oracle_events=events)
            self._session.start()
        except (SimulationError, ScenarioError, OSError, ValueError) as exc:   # ValueError: a bad events file
            self._fail(f"could not start SUMO: {exc}")
            return
        self._wall_start = self._next_wall = time.monotonic()
        self._pace_timer(self._idle_period_s())

    def _advance(self) -> None:
        """Apply the current command, step SUMO once, publish the step."""
        session = self._session
        try:
            applied = self._apply_command(session) if self.cav_mode == "external" else None
            if self._ego_present:
                self._note_driver(applied)
            result = session.step()
        except SimulationError as exc:
            self._fail(f"SUMO error at t={self._t_s:.1f} s: {exc}")
            return
        except Exception as exc:  # noqa: BLE001 - a backend failure the session did not wrap
            # must still end the run with its summary, not kill the executor thread
            self._fail(f"SUMO failed at t={self._t_s:.1f} s: {type(exc).__name__}: {exc}")
            return
        self._stats["steps"] += 1
        self._ego_present = result.ego is not None
        t_s = self._t_s = result.time_s
        stamp = to_time_msg(t_s)
        # Order: clock, SPaT and ego first, /v2v after them, so that a node that
        # runs its cycle on /v2v (the estimator) already has this step's ego state.
        self.pub_clock.publish(Clock(clock=stamp))
        if self.pub_future is not None and result.ego is not None and on_grid(t_s, self.prediction_period_s):
            self._publish_future(session, stamp)
        if result.spat is not None:
            self.pub_spat.publish(conversions.spat_msg(result.spat, t_s))
        if self.clock_mode == "lockstep":
            if result.ego is not None and self.cav_mode == "external":
                self._await("command", t_s)
            if self.wait_for_estimate:
                self._await("estimate", t_s)
            if self.wait_for_prediction and on_grid(t_s, self.prediction_period_s):
                self._await("prediction", t_s)
        if result.ego is not None:
            self.pub_ego.publish(conversions.ego_state_msg(result.ego, self.scenario.controlled_cav.vehicle_id, t_s))
            self._stats["ego_states"] += 1
        v2v = conversions.v2v_array_msg(result.v2v, t_s)
        self.pub_v2v.publish(self._v2v_signer.sign(v2v) if self._v2v_signer is not None else v2v)
        if self.publish_truth:
            self.pub_truth.publish(conversions.ground_truth_msg(result.truth, t_s))
        if t_s - self._last_diag_t >= 1.0:
            self._publish_diagnostics(stamp)
        self._pace_timer(WAIT_TIMER_S if self._awaiting_ns is not None else self._idle_period_s())
        if session.done:
            self._finish()

    def _apply_command(self, session):
        """Apply the gate's command for the step that starts now (the safe action when
        due); returns what was applied (None: no CAV on the road)."""
        self._check_publishers()
        if not self._ego_present:
            return None   # no CAV on the road (yet / any more): nothing to command
        applied = self.gate.command_for_step(self._t_s, self.cmd_source.unsafe, self.cmd_source.key_mismatch)
        if applied.safe_cause is not None:
            self._stats["safe_action_steps"] += 1
            self.diagnostics.count(f"safe_action_steps_{applied.safe_cause}")
            self._log_once(f"safe_{applied.safe_cause}",
                           f"t={self._t_s:.1f} s: safe action ({-self.gate.params.safe_decel_mps2:+.1f} m/s^2), "
                           f"cause {applied.safe_cause}; " + ("for the rest of the run" if applied.safe_cause == KEY_MISMATCH
                                                              else "recovers with the next valid command"))
        if applied.accel_mps2 is not None:
            session.apply_accel(applied.accel_mps2)
        return applied

    def _note_driver(self, applied) -> None:
        """Count who drives the CAV in the step that starts now; SUMO driving an
        external-mode CAV after engagement is an ERROR line (once)."""
        if self.drive_log.record(self._t_s, applied.accel_mps2 if applied else None,
                                 applied.safe_cause if applied else None):
            self.get_logger().error(self.drive_log.error())

    def _publish_future(self, session: SumoSession, stamp) -> None:
        """Evaluation only: the true lane changes of the next oracle_horizon_s (a
        TrafficPrediction that carries only ``lane_changes``), before this step's ego and
        V2V so the predictor has them when the step's estimate arrives."""
        try:
            events = session.future_lane_changes(self.oracle_horizon_s)
        except SimulationError as exc:
            self._fail(f"oracle failed: {exc}")
            return
        msg = TrafficPrediction()
        msg.header.stamp = stamp
        msg.lane_change_model_enabled = True
        msg.lane_changes = [LaneChangeEvent(time_s=e.time_s, position_m=e.position_m, from_lane=e.from_lane,
                                            to_lane=e.to_lane, speed_mps=e.speed_mps, vehicle_id=e.vehicle_id,
                                            probability=1.0) for e in events]
        self.pub_future.publish(msg)

    def _pace_timer(self, period_s: float) -> None:
        """Change the stepping timer's period (takes effect after its next call)."""
        if period_s != self._timer_s:
            self._timer.timer_period_ns = int(period_s * 1e9)
            self._timer_s = period_s

    def _publish_diagnostics(self, stamp) -> None:
        self._last_diag_t = self._t_s
        for key, value in self._stats.items():
            self.diagnostics.set(key, value)
        self.diagnostics.set("sim_time_s", f"{self._t_s:.1f}")
        self.diagnostics.set("sumo_overrides", self._session.overrides)
        self.diagnostics.set("command_timeouts", self.gate.timeouts)
        if self.cmd_source.foreign:
            action = ("authenticated commands still drive" if self.cmd_source.authenticated
                      else "safe action applied")
            self.diagnostics.set_level(WARN, f"foreign publisher on /ego/accel_cmd: "
                                             f"{', '.join(self.cmd_source.foreign)} ({action})")
        elif self._stats["lockstep_timeouts"]:
            self.diagnostics.set_level(WARN, "lockstep timeouts: controller answered late")
        else:
            self.diagnostics.set_level(OK, "running")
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
        self.finished = True   # _tick and the callbacks return at once from now on
        summary: dict = {}
        if self._session is not None:
            try:
                summary = self._session.summary()
            except Exception as exc:  # noqa: BLE001 - the summary must still be written
                summary = {"summary_error": str(exc)}
            try:      # every lane change on the corridor (truth; what an oracle replay reads)
                (self.run_dir / "lane_changes.json").write_text(lane_changes_to_json(self._session.lane_changes))
            except OSError as exc:   # the summary must still be written and SUMO closed
                self.get_logger().warning(f"could not write lane_changes.json: {exc}")
            try:
                self._session.close()
            except Exception as exc:  # noqa: BLE001
                self.get_logger().warning(f"closing SUMO: {exc}")
        wall_s = time.monotonic() - self._wall_start
        summary["bridge"] = dict(self._stats, cav_mode=self.cav_mode, clock_mode=self.clock_mode,
                                 wall_time_s=round(wall_s, 3), sim_time_s=self._t_s,
                                 sim_seconds_per_wall_second=round(self._t_s / wall_s, 2) if wall_s > 0 else None)
        summary.update(self.interventions.as_dict())
        summary["gate"] = self.gate_summary()
        summary["scenario"] = {"name": self.scenario.name, "seed": self.scenario.seed}
        summary["driven_by"] = self.drive_log.summary()
        error = error or self._key_mismatch_error or self.drive_log.error()
        if error is not None and self.exit_code == 0:
            self.exit_code = 1
        summary["error"] = error
        summary["interrupted"] = interrupted
        self.summary = summary
        path = self.run_dir / "summary.json"
        path.write_text(json.dumps(summary, indent=2, default=float) + "\n")
        self.get_logger().info(f"run finished at t={self._t_s:.1f} s; summary written to {path}")

    def gate_summary(self) -> dict:
        """The command gate's counts: rejections by reason (source and bounds checks),
        safe-action steps by cause, timeout episodes, foreign-publisher alarms."""
        return {"authenticated": self.cmd_source.authenticated, "bound_controller": self.cmd_source.bound_node,
                "commands_rejected": dict(self.cmd_source.rejected) | dict(self.gate.rejected),
                "safe_action_steps": dict(self.gate.safe_steps), "command_timeouts": self.gate.timeouts,
                "foreign_publisher_alarms": self.cmd_source.alarms}

    def interrupt(self) -> None:
        self._finish(interrupted=True)


def main(args=None) -> int:
    """Executable: ``ros2 run sumo_bridge bridge --ros-args -p cav_mode:=krauss``."""
    try:
        check_ros_args(args)
    except ValueError as exc:
        if debug_requested():
            raise
        return print_user_error(exc)
    rclpy.init(args=args, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    stop = {"signal": None}

    def on_signal(signum, _frame):
        stop["signal"] = signum

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    try:
        node = build_checked(SumoBridge)
    except (ScenarioError, ValueError) as exc:
        rclpy.try_shutdown()
        if debug_requested():
            raise
        return print_user_error(exc)
    executor = rclpy.executors.SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while not node.finished:
            if stop["signal"] is not None:
                node.get_logger().info(f"signal {stop['signal']}: shutting down")
                node.interrupt()
                break
            executor.spin_once(timeout_sec=0.1)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return node.exit_code


if __name__ == "__main__":
    sys.exit(main())
