"""sumo_bridge.command_gate: bounds checks, safe action, timeout (hand-made sequences)."""
import math

import pytest

from sumo_bridge.command_gate import (ACCEL_OUT_OF_RANGE, BOUNDS, COMMAND_TIMEOUT, FOREIGN, JERK_LIMIT, NONFINITE,
                                      KEY_MISMATCH, STAMP_IN_FUTURE, STAMP_TOO_OLD, CommandGate, GateParams)

P = GateParams()   # -6 .. 3 m/s^2, 15 m/s^3, hold 1 s, timeout 1 s, safe -2 m/s^2, dt >= 0.5 s


def test_nothing_applied_before_the_first_valid_command():
    gate = CommandGate(P)
    assert gate.command_for_step(0.0, False).accel_mps2 is None


def test_accepted_command_is_applied_until_the_timeout_then_safe_decel_then_recovers():
    gate = CommandGate(P)
    assert gate.offer(10.0, 10.0, 1.0, None).accepted
    assert gate.command_for_step(10.0, False).accel_mps2 == 1.0
    assert gate.command_for_step(11.0, False).accel_mps2 == 1.0        # 1.0 s old: still within
    late = gate.command_for_step(11.5, False)
    assert (late.accel_mps2, late.safe_cause) == (-2.0, COMMAND_TIMEOUT)
    gate.command_for_step(12.0, False)
    assert gate.timeouts == 1 and gate.safe_steps[COMMAND_TIMEOUT] == 2
    assert gate.offer(12.0, 12.0, 0.5, None).accepted                  # the controller is back
    assert gate.command_for_step(12.0, False).accel_mps2 == 0.5
    gate.command_for_step(13.5, False)
    assert gate.timeouts == 2                                         # a new episode


@pytest.mark.parametrize("now, stamp, accel, reason", [
    (10.0, 10.0, math.nan, NONFINITE), (10.0, math.inf, 1.0, NONFINITE),
    (10.0, 10.5, 1.0, STAMP_IN_FUTURE), (10.0, 8.5, 1.0, STAMP_TOO_OLD),
    (10.0, 10.0, 3.01, ACCEL_OUT_OF_RANGE), (10.0, 10.0, -6.5, ACCEL_OUT_OF_RANGE)])
def test_bounds_failures_are_counted_and_replaced_by_the_safe_action(now, stamp, accel, reason):
    gate = CommandGate(P)
    assert gate.offer(now - 0.5, now - 0.5, 0.0, None).accepted
    v = gate.offer(now, stamp, accel, None)
    assert (v.accepted, v.reason, v.authentic) == (False, reason, True)
    assert gate.rejected == {reason: 1}
    applied = gate.command_for_step(now, False)
    assert (applied.accel_mps2, applied.safe_cause) == (-2.0, BOUNDS)


def test_stamp_exactly_at_the_hold_limit_is_accepted():
    gate = CommandGate(P)
    assert gate.offer(10.0, 9.0, 0.0, None).accepted


def test_jerk_limit_bounds_rises_only():
    gate = CommandGate(P)
    assert gate.offer(10.0, 10.0, -4.5, None).accepted
    assert gate.offer(10.5, 10.5, 3.0, None).accepted                  # +7.5 in 0.5 s = 15 m/s^3: at the limit
    assert gate.offer(11.0, 11.0, -6.0, None).accepted                 # braking at once is never limited
    v = gate.offer(11.5, 11.5, 2.0, None)                              # +8.0 in 0.5 s = 16 m/s^3
    assert (v.accepted, v.reason) == (False, JERK_LIMIT)
    # the reference stays the last accepted command (-6.0 at 11.0): over 1 s, +8 is allowed
    assert gate.offer(12.0, 12.0, 2.0, None).accepted
    # two commands with one stamp: the jerk is taken over at least one step (0.5 s):
    # -4.0 -> +3.0 is 14 m/s^3 over 0.5 s, accepted (over 0 s it would be infinite)
    assert gate.offer(12.5, 12.5, -4.0, None).accepted
    assert gate.offer(12.5, 12.5, 3.0, None).accepted
    assert gate.command_for_step(12.5, False).accel_mps2 == 3.0


def test_source_rejections_are_dropped_without_changing_the_command():
    gate = CommandGate(P)
    assert gate.offer(10.0, 10.0, 1.0, None).accepted
    v = gate.offer(10.0, 10.0, 3.0, "unauthenticated")
    assert (v.accepted, v.authentic) == (False, False)
    assert gate.command_for_step(10.0, False).accel_mps2 == 1.0 and not gate.rejected


def test_foreign_publisher_without_authentication_forces_the_safe_action():
    gate = CommandGate(P)
    applied = gate.command_for_step(5.0, True)
    assert (applied.accel_mps2, applied.safe_cause) == (-2.0, FOREIGN)
    assert gate.offer(5.0, 5.0, 1.0, None).accepted
    assert gate.command_for_step(5.0, True).safe_cause == FOREIGN
    assert gate.command_for_step(5.5, False).accel_mps2 == 1.0        # gone: the controller drives again


def test_key_mismatch_forces_the_safe_action_before_and_after_any_command():
    gate = CommandGate(P)
    assert gate.command_for_step(0.5, False, key_mismatch=True) == gate.command_for_step(1.0, False, True)
    assert gate.command_for_step(1.5, False, True).safe_cause == KEY_MISMATCH
    assert gate.offer(1.5, 1.5, 1.0, None).accepted
    assert (gate.command_for_step(1.5, True, True).accel_mps2, gate.safe_steps[KEY_MISMATCH]) == (-2.0, 4)


def test_params_are_validated():
    with pytest.raises(ValueError):
        GateParams(accel_min_mps2=1.0)
    with pytest.raises(ValueError):
        GateParams(safe_decel_mps2=7.0)
