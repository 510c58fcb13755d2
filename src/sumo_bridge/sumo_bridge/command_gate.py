"""The vehicle command gate: which acceleration the bridge applies (no rclpy).

Like Autoware's vehicle command gate, this sits between the controller and the
actuator. The bridge node converts each ``/ego/accel_cmd`` and passes it to
:meth:`CommandGate.offer` with the result of its source check
(:class:`ecolc_common.source_gate.SourceGate`); before each simulation step it asks
:meth:`CommandGate.command_for_step` what to apply.

An authentic command (tag verified, or no authentication and no foreign publisher)
must also pass bounds checks, in this order:

* finite acceleration (``nonfinite``);
* stamp not in the future (``stamp_in_future``: later than the bridge's time plus
  ``future_tolerance_s``) and not older than ``hold_limit_s`` (``stamp_too_old``);
* ``accel_min_mps2 <= a <= accel_max_mps2`` (``accel_out_of_range``);
* jerk: a rise over the last accepted command of more than ``jerk_max_mps3`` times
  the stamp difference (at least ``min_dt_s``) fails (``jerk_limit``). Only rises are
  limited: a sudden brake is how the controller's safe law answers a cut-in, and a
  gate that delayed braking would make the car less safe.

The defaults lie outside the envelope of the ecolc controller (-4.5 to 2.6 m/s^2,
rises of at most (2.6 + 4.5) / 0.5 = 14.2 m/s^3 per 0.5 s step), so the bound
controller never trips them; they catch a corrupted or foreign command.

**Safe action** (documented; applied by :meth:`command_for_step`): the constant
deceleration ``-safe_decel_mps2`` (2 m/s^2, IDM's comfortable deceleration; SUMO
and a real car stop at standstill), applied

* for the step after an authentic command failed its bounds checks (``bounds``),
* while no valid command is newer than ``command_timeout_s`` (``command_timeout``;
  recovers with the next valid command), and
* while a foreign publisher exists with authentication off (``foreign_publisher``):
  its commands cannot be told apart from the controller's, and
* once the bound controller's commands showed a key mismatch (``key_mismatch``: it
  signs with another key, or the bridge has none; :mod:`ecolc_common.source_gate`),
  from then on: a configuration error that no later command can repair.

Before the first valid command nothing is applied (SUMO's own driver model keeps the
CAV, as before the controller starts). Rejected messages of a failed source check are
dropped; they change nothing.
"""
from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass

#: bounds-check reasons
NONFINITE = "nonfinite"
STAMP_IN_FUTURE = "stamp_in_future"
STAMP_TOO_OLD = "stamp_too_old"
ACCEL_OUT_OF_RANGE = "accel_out_of_range"
JERK_LIMIT = "jerk_limit"
#: safe-action causes
BOUNDS = "bounds"
COMMAND_TIMEOUT = "command_timeout"
FOREIGN = "foreign_publisher"
KEY_MISMATCH = "key_mismatch"


@dataclass(frozen=True)
class GateParams:
    accel_min_mps2: float = -6.0      # hardest braking accepted [m/s^2]
    accel_max_mps2: float = 3.0       # strongest acceleration accepted [m/s^2]
    jerk_max_mps3: float = 15.0       # largest rise of the acceleration [m/s^3]
    min_dt_s: float = 0.5             # jerk is computed over at least this time [s] (one step)
    hold_limit_s: float = 1.0         # oldest command stamp accepted, behind the bridge's time [s]
    future_tolerance_s: float = 1e-6  # newest command stamp accepted, ahead of it [s]
    command_timeout_s: float = 1.0    # no valid command newer than this -> safe action [s]
    safe_decel_mps2: float = 2.0      # the safe action's deceleration [m/s^2]

    def __post_init__(self):
        if not self.accel_min_mps2 < 0.0 < self.accel_max_mps2:
            raise ValueError("need accel_min_mps2 < 0 < accel_max_mps2")
        if not (self.jerk_max_mps3 > 0.0 and self.min_dt_s > 0.0 and self.hold_limit_s >= 0.0
                and self.command_timeout_s > 0.0 and 0.0 < self.safe_decel_mps2 <= -self.accel_min_mps2):
            raise ValueError("gate limits must be positive, safe_decel_mps2 within the braking limit")


@dataclass(frozen=True)
class Verdict:
    accepted: bool
    reason: str | None = None     # why not (bounds-check or source-check reason)
    authentic: bool = False       # from the bound source (lockstep: this answers the step)


@dataclass(frozen=True)
class Applied:
    accel_mps2: float | None      # None: nothing to apply yet
    safe_cause: str | None = None  # set when this is the safe action


class CommandGate:
    """Bounds checks, timeout and safe action of the commands for one CAV."""

    def __init__(self, params: GateParams = GateParams()):
        self.params = params
        self.last_stamp_s: float | None = None     # of the last accepted command
        self.last_accel_mps2: float | None = None
        self._failed_since_accept = False
        self.rejected: Counter[str] = Counter()    # bounds-check failures by reason
        self.safe_steps: Counter[str] = Counter()  # steps with the safe action, by cause
        self.timeouts = 0                          # episodes of command_timeout
        self._in_timeout = False

    def offer(self, now_s: float, stamp_s: float, accel_mps2: float, source_reason: str | None) -> Verdict:
        """A received command at the bridge's time ``now_s``; ``source_reason`` is the
        source check's rejection (None: from the bound source)."""
        if source_reason is not None:
            return Verdict(False, source_reason, authentic=False)
        reason = self._bounds(now_s, stamp_s, accel_mps2)
        if reason is not None:
            self.rejected[reason] += 1
            self._failed_since_accept = True
            return Verdict(False, reason, authentic=True)
        self.last_stamp_s, self.last_accel_mps2 = float(stamp_s), float(accel_mps2)
        self._failed_since_accept = False
        return Verdict(True, None, authentic=True)

    def _bounds(self, now_s: float, stamp_s: float, a: float) -> str | None:
        p = self.params
        if not (math.isfinite(a) and math.isfinite(stamp_s)):
            return NONFINITE
        if stamp_s > now_s + p.future_tolerance_s:
            return STAMP_IN_FUTURE
        if stamp_s < now_s - p.hold_limit_s - 1e-9:
            return STAMP_TOO_OLD
        if not p.accel_min_mps2 <= a <= p.accel_max_mps2:
            return ACCEL_OUT_OF_RANGE
        if self.last_accel_mps2 is not None:
            dt = max(stamp_s - self.last_stamp_s, p.min_dt_s)
            if a - self.last_accel_mps2 > p.jerk_max_mps3 * dt + 1e-9:
                return JERK_LIMIT
        return None

    def command_for_step(self, now_s: float, foreign_unsafe: bool, key_mismatch: bool = False) -> Applied:
        """What to apply for the step that starts at ``now_s``; ``foreign_unsafe``: a
        foreign publisher exists and authentication is off; ``key_mismatch``: the
        bound controller's commands failed authentication for a key mismatch."""
        p = self.params
        if self.last_accel_mps2 is None and not (foreign_unsafe or key_mismatch):
            return Applied(None)
        cause = None
        if key_mismatch:
            cause = KEY_MISMATCH
        elif foreign_unsafe:
            cause = FOREIGN
        elif now_s - self.last_stamp_s > p.command_timeout_s + 1e-9:
            cause = COMMAND_TIMEOUT
            if not self._in_timeout:
                self.timeouts += 1
        elif self._failed_since_accept:
            cause = BOUNDS
        self._in_timeout = cause == COMMAND_TIMEOUT
        if cause is None:
            return Applied(self.last_accel_mps2)
        self.safe_steps[cause] += 1
        return Applied(-p.safe_decel_mps2, cause)
