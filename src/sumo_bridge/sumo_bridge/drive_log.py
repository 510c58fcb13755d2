"""Who drove the CAV, step by step (no rclpy).

In ``cav_mode: external`` the controller is asked to drive. Each simulation step with
the CAV on the road is one of

* ``controller``: the command gate applied the bound controller's command;
* ``safe_action``: the gate applied its safe deceleration (a failed check, a command
  timeout, a foreign publisher without authentication, a key mismatch);
* ``sumo``: nothing was applied, so SUMO's own driver model (Krauss) moved the CAV.

The controller is *engaged* from the first step on which the CAV is on the road in
lockstep (the bridge waits for that step's command before it advances), and in real
time ``grace_s`` (the gate's ``command_timeout_s``) after the CAV appeared, the time a
starting controller has for its first answer. A SUMO-driven step after engagement
means the run is not the one asked for (the controller's commands never arrived or
never passed the gate); :meth:`DriveLog.error` says so, and the bridge puts it into
the summary's ``error``. In ``krauss`` and ``glosa`` modes every step is SUMO's by
request and never an error.
"""
from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass
class DriveLog:
    """Counts of who drove the CAV; feed one :meth:`record` per step with the CAV present."""

    cav_mode: str
    lockstep: bool
    grace_s: float = 1.0
    controller_steps: int = 0
    safe_action_steps: int = 0
    sumo_steps: int = 0
    sumo_steps_after_engagement: int = 0
    _first_seen_s: float = math.nan
    first_sumo_after_engagement_s: float | None = None

    @property
    def external(self) -> bool:
        return self.cav_mode == "external"

    def record(self, t_s: float, applied_accel_mps2: float | None, safe_cause: str | None) -> bool:
        """One step at simulation time ``t_s`` with the CAV on the road: what the gate
        applied (None: nothing, SUMO drove). True the first time SUMO drove after
        engagement (the caller logs it once)."""
        if math.isnan(self._first_seen_s):
            self._first_seen_s = t_s
        if not self.external or applied_accel_mps2 is None:
            self.sumo_steps += 1
            if self.external and self._engaged(t_s):
                self.sumo_steps_after_engagement += 1
                if self.first_sumo_after_engagement_s is None:
                    self.first_sumo_after_engagement_s = t_s
                    return True
            return False
        if safe_cause is not None:
            self.safe_action_steps += 1
        else:
            self.controller_steps += 1
        return False

    def _engaged(self, t_s: float) -> bool:
        return self.lockstep or t_s - self._first_seen_s >= self.grace_s - 1e-9

    def error(self) -> str | None:
        """The summary's error text when SUMO drove an external-mode CAV after engagement."""
        if not self.sumo_steps_after_engagement:
            return None
        return (f"cav_mode external, but SUMO drove the CAV for {self.sumo_steps_after_engagement} "
                f"step(s) after engagement (first at t={self.first_sumo_after_engagement_s:.1f} s): "
                "no command from the bound controller passed the gate (is the controller running, "
                "with the same auth_key_file?)")

    def summary(self) -> dict:
        """summary.json's ``driven_by``: steps commanded by the controller, under the
        safe action, and driven by SUMO (all, and after engagement)."""
        return {"controller_steps": self.controller_steps, "safe_action_steps": self.safe_action_steps,
                "sumo_steps": self.sumo_steps, "sumo_steps_after_engagement": self.sumo_steps_after_engagement}
