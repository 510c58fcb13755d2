"""Node side of the bridge's command gate (README "Trust at the vehicle interface").

:class:`CommandInput` puts ``/ego/accel_cmd`` through the source check
(:class:`ecolc_common.source_gate.SourceGate`: the bound controller, its HMAC tags) and
the bounds checks (:class:`sumo_bridge.command_gate.CommandGate`), and gives the command
for each step. It reports: a foreign publisher is an ERROR line naming it and
``foreign_publisher_alarms`` on ``/diagnostics``; a rejected command is counted as
``commands_rejected_<reason>`` and logged once per reason; a safe-action step is counted
as ``safe_action_steps_<cause>`` and logged once per cause. A key mismatch (the bound
controller's commands fail authentication) is a configuration error: one ERROR line,
kept as the run's error, and the safe action for the rest of the run.
"""
from __future__ import annotations

from ecolc_common import msg_auth
from ecolc_common.diagnostics import OK, WARN
from ecolc_common.input_gate import check_publishers
from ecolc_common.node_util import declare_dataclass_params
from ecolc_common.source_gate import FOREIGN_PUBLISHER, KEY_MISMATCH, SourceGate
from sumo_bridge.command_gate import Applied, CommandGate, GateParams, Verdict
from sumo_bridge.lockstep import msg_stamp_ns
from sumo_bridge.run_summary import BridgeCounts

TOPIC = "/ego/accel_cmd"


class CommandInput:
    """The commands of the bound controller ``controller_node``, checked (``key``: the
    per-launch HMAC key, None: no authentication); declares the node's ``gate.*``
    parameters."""

    def __init__(self, node, diagnostics, counts: BridgeCounts, step_s: float, controller_node: str,
                 key: bytes | None) -> None:
        self._node, self._diagnostics, self._counts = node, diagnostics, counts
        # parameters gate.<field> of GateParams; the jerk is judged over at least one step
        gate_kw = declare_dataclass_params(node, "gate", GateParams, [
            f for f in GateParams.__dataclass_fields__ if f != "min_dt_s"])
        self.gate = CommandGate(GateParams(min_dt_s=step_s, **gate_kw))
        self.source = SourceGate(TOPIC, controller_node,
                                 msg_auth.Verifier(key, msg_auth.accel_command_payload) if key else None,
                                 flag_tagged=True)
        self.key_mismatch_error: str | None = None
        self._logged: set[str] = set()

    def log_once(self, cause: str, message: str) -> None:
        """A warning the first time ``cause`` happens in this run (then only counted)."""
        if cause not in self._logged:
            self._logged.add(cause)
            self._node.get_logger().warning(message + " (logged once; counted on /diagnostics)")

    def check_publishers(self) -> None:
        """Graph detection: publishers of /ego/accel_cmd other than the bound controller."""
        check_publishers(self._node, self._diagnostics, self.source, "", "controller",
                         "its commands fail authentication and are dropped",
                         "no authentication: applying the safe action until it is gone")

    def offer(self, msg, t_s: float) -> Verdict:
        """Put one command through both checks at the bridge's time ``t_s``."""
        stamp_s = msg_stamp_ns(msg.header.stamp) * 1e-9
        self.check_publishers()   # a failed tag is a rogue or a key mismatch: decide on the current graph
        verdict = self.gate.offer(t_s, stamp_s, float(msg.accel_mps2), self.source.admit(msg))
        if verdict.accepted:
            self._counts.commands_received += 1
            return verdict
        self._counts.commands_rejected += 1
        self._diagnostics.count(f"commands_rejected_{verdict.reason}")
        if verdict.reason == KEY_MISMATCH:
            self._report_key_mismatch()
        else:
            self.log_once(verdict.reason, f"rejected {TOPIC} ({verdict.reason}) stamped {stamp_s:.2f} s at "
                          f"t={t_s:.2f} s" + ("" if verdict.authentic else ": dropped, not from the bound controller"))
        return verdict

    @staticmethod
    def answers_step(verdict: Verdict) -> bool:
        """Whether the command answers a lockstep step: accepted or not, the bound
        controller's does; without authentication a foreign publisher's cannot be told
        apart (the safe action applies); a key mismatch is the bound controller's answer
        too (it cannot be repaired)."""
        return verdict.accepted or verdict.authentic or verdict.reason in (FOREIGN_PUBLISHER, KEY_MISMATCH)

    def _report_key_mismatch(self) -> None:
        """One ERROR line the first time: a configuration error, not a rogue."""
        if self.key_mismatch_error is not None:
            return
        why = ("the controller signs its commands but this bridge has no auth_key_file"
               if not self.source.authenticated else
               f"the commands of '{self.source.bound_node}', the only publisher, fail authentication "
               "(it has another auth_key_file, or none)")
        self.key_mismatch_error = (f"key mismatch on {TOPIC}: {why}; give every node the same "
                                   "auth_key_file. Applying the safe action for the rest of the run")
        self._node.get_logger().error(self.key_mismatch_error)

    def for_step(self, t_s: float, ego_present: bool) -> Applied | None:
        """The gate's command for the step that starts at ``t_s`` (the safe action when
        due: counted and logged once per cause); None without the CAV on the road (yet
        or any more): nothing to command. Lists the publishers first."""
        self.check_publishers()
        if not ego_present:
            return None
        applied = self.gate.command_for_step(t_s, self.source.unsafe, self.source.key_mismatch)
        cause = applied.safe_cause
        if cause is not None:
            self._counts.safe_action_steps += 1
            self._diagnostics.count(f"safe_action_steps_{cause}")
            self.log_once(f"safe_{cause}", f"t={t_s:.1f} s: safe action ({-self.gate.params.safe_decel_mps2:+.1f} "
                          f"m/s^2), cause {cause}; " + ("for the rest of the run" if cause == KEY_MISMATCH
                                                        else "recovers with the next valid command"))
        return applied

    def status(self, lockstep_timeouts: int) -> tuple[int, str]:
        """The bridge's ``/diagnostics`` level and message: a foreign publisher, late
        answers (``lockstep_timeouts`` so far), or running."""
        if self.source.foreign:
            action = "authenticated commands still drive" if self.source.authenticated else "safe action applied"
            return WARN, f"foreign publisher on {TOPIC}: {', '.join(self.source.foreign)} ({action})"
        if lockstep_timeouts:
            return WARN, "lockstep timeouts: controller answered late"
        return OK, "running"

    def summary(self) -> dict:
        """The summary's ``gate``: rejections by reason (source and bounds checks),
        safe-action steps by cause, timeout episodes, foreign-publisher alarms."""
        return {"authenticated": self.source.authenticated, "bound_controller": self.source.bound_node,
                "commands_rejected": dict(self.source.rejected) | dict(self.gate.rejected),
                "safe_action_steps": dict(self.gate.safe_steps), "command_timeouts": self.gate.timeouts,
                "foreign_publisher_alarms": self.source.alarms}
