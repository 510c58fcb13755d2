"""Fault injection on SPaT: missing, late or contradicting itself (docs/fault_injection.md).

The controller node is driven by direct calls of its callbacks (no DDS, so every
step is deterministic): a fake ego vehicle approaches the stop line at 500 m while
the fixed-time signal (20 s green, 2 s yellow, 20 s red) is red, with the SPaT it
receives damaged in one way per case. Whatever the SPaT says, the CAV must never
cross on red, and no plan the controller applies (optimal or held) may cross the
line at a time the newest SPaT does not show as green.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from rclpy.parameter import Parameter

from ecolc_common.spat_conv import spat_intervals
from ecolc_common.timeconv import to_time_msg
from ecolc_controller.node import ControllerNode
from ecolc_msgs.msg import AccelCommand, EgoState, MovementState, PhaseInterval, SPaT, TrafficPrediction

from helpers.nodes import Captured, leased_context

STOP_LINE_M = 500.0
GREEN_S, YELLOW_S, RED_S = 20.0, 2.0, 20.0
CYCLE_S = GREEN_S + YELLOW_S + RED_S
DT = 0.5
CODE = {"green": MovementState.PROTECTED_MOVEMENT_ALLOWED, "yellow": MovementState.PROTECTED_CLEARANCE,
        "red": MovementState.STOP_AND_REMAIN}


def true_state(t: float) -> str:
    u = t % CYCLE_S
    return "green" if u < GREEN_S else "yellow" if u < GREEN_S + YELLOW_S else "red"


def true_intervals(t: float, horizon_s: float = 90.0) -> list[tuple[str, float, float]]:
    """The plan's phases from the one in effect at t on, like the bridge sends them."""
    start = math.floor(t / CYCLE_S) * CYCLE_S
    out = []
    while start < t + horizon_s:
        for state, length in (("green", GREEN_S), ("yellow", YELLOW_S), ("red", RED_S)):
            if start + length > t:
                out.append((state, start, start + length))
            start += length
    return out


def spat_msg(stamp_s: float, intervals, event_state: int | None = None, stop_line_m: float = STOP_LINE_M) -> SPaT:
    if event_state is None:
        event_state = CODE[next((s for s, a, b in intervals if a <= stamp_s < b), "red")]
    movement = MovementState(signal_group=2, event_state=event_state,
                             upcoming=[PhaseInterval(event_state=CODE.get(s, s) if isinstance(s, str) else s,
                                                     start_time_s=float(a), end_time_s=float(b))
                                       for s, a, b in intervals])
    if intervals:
        movement.min_end_time_s = movement.max_end_time_s = movement.likely_end_time_s = float(intervals[0][2])
    msg = SPaT(intersection_id="tls", stop_line_position_m=stop_line_m, movements=[movement])
    msg.header.stamp = to_time_msg(max(stamp_s, 0.0))
    return msg


# SPaT faults: step time -> the message received at that step (None: nothing received)
def good(t):
    return spat_msg(t, true_intervals(t))


def missing_after(t0):
    return lambda t: good(t) if t < t0 else None


def late(delay_s):
    return lambda t: spat_msg(t - delay_s, true_intervals(t - delay_s))


def overlapping(t):
    iv = true_intervals(t)
    return spat_msg(t, [("green", iv[0][1], iv[0][2] + 5.0)] + iv[1:])   # green runs into the next phase


def unsorted(t):
    return spat_msg(t, list(reversed(true_intervals(t))), event_state=CODE[true_state(t)])


def state_says_red_intervals_say_green(t):
    return spat_msg(t, [("green", t, t + 60.0)], event_state=CODE["red"])


def state_says_green_intervals_say_red(t):
    return spat_msg(t, true_intervals(t), event_state=CODE["green"])


def flapping(t):
    """Every other message contradicts itself."""
    return good(t) if int(round(t / DT)) % 2 else state_says_red_intervals_say_green(t)


def nan_times(t):
    iv = true_intervals(t)
    return spat_msg(t, [(iv[0][0], iv[0][1], math.nan)] + iv[1:], event_state=CODE[true_state(t)])


def only_current_state(t):
    """No upcoming intervals: the current state until its likely end."""
    iv = true_intervals(t)[0]
    msg = spat_msg(t, [], event_state=CODE[iv[0]])
    msg.movements[0].likely_end_time_s = iv[2]
    return msg


@pytest.fixture(scope="module")
def context():
    with leased_context(hint=83) as ctx:
        yield ctx


def make_controller(context, **params) -> ControllerNode:
    node = ControllerNode(context=context, parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])
    node.pub = Captured()
    return node


def prediction(t: float) -> TrafficPrediction:
    msg = TrafficPrediction(dt_s=1.0, n_steps=0)
    msg.header.stamp = to_time_msg(t)
    return msg      # no preceding vehicle


def ego_msg(t, x, v, a) -> EgoState:
    msg = EgoState(vehicle_id="cav", lane=1, position_m=float(x), speed_mps=float(v), accel_mps2=float(a),
                   has_leader=False, gap_m=math.nan, leader_speed_mps=math.nan)
    msg.header.stamp = to_time_msg(t)
    return msg


def plan_crossing_s(t, x, v, accels, dt=DT):
    """When a plan from (x, v) at t crosses the stop line (the earlier of the MPC's and
    SUMO's discretisations), or None."""
    xa = xb = x
    for k, a in enumerate(accels):
        v_next = max(v + a * dt, 0.0)
        xa_next, xb_next = xa + v * dt, xb + v_next * dt
        for x0, x1 in ((xa, xa_next), (xb, xb_next)):
            if x0 < STOP_LINE_M <= x1:
                return t + k * dt + dt * (STOP_LINE_M - x0) / max(x1 - x0, 1e-9)
        xa, xb, v = xa_next, xb_next, v_next
    return None


def drive(node: ControllerNode, spat_at, t0=22.0, x0=380.0, v0=12.0, t_end=52.0):
    """Closed kinematic loop (SUMO's Euler update) over [t0, t_end); returns a log per step."""
    x, v, a, t = x0, v0, 0.0, t0
    log = []
    while t < t_end - 1e-9:
        spat = spat_at(t)
        if spat is not None:
            node._on_spat(spat)
        if abs(t - round(t)) < 1e-9:
            node._on_prediction(prediction(t))
        n = len(node.pub.msgs)
        node._on_ego(ego_msg(t, x, v, a))
        assert len(node.pub.msgs) == n + 1, f"no command at t={t}"
        cmd = node.pub.msgs[-1]
        a = cmd.accel_mps2
        assert math.isfinite(a) and -4.5 - 1e-9 <= a <= 2.6 + 1e-9
        log.append({"t": t, "x": x, "v": v, "cmd": cmd, "spat": spat,
                    "plan_cross_s": plan_crossing_s(t, x, v, cmd.planned_accel_mps2)})
        v_next = max(v + a * DT, 0.0)
        x_next = x + v_next * DT
        if x < STOP_LINE_M <= x_next:
            log[-1]["crossed_at"] = t + DT * (STOP_LINE_M - x) / (x_next - x)
        x, v, t = x_next, v_next, t + DT
    return log


def crossings(log):
    return [e["crossed_at"] for e in log if "crossed_at" in e]


def assert_never_through_red(log):
    for t_cross in crossings(log):
        # crossing in the step that ends a green is allowed only if it was green at its start
        assert true_state(t_cross) != "red", f"crossed on red at t={t_cross:.2f}"
    for e in log:
        if e["cmd"].mode in (AccelCommand.MODE_OPTIMAL, AccelCommand.MODE_HOLD) and e["plan_cross_s"] is not None:
            assert true_state(e["plan_cross_s"]) == "green", (e["t"], e["plan_cross_s"], e["cmd"].reason)


CASES = {
    "correct SPaT": (good, "crosses"),
    "missing after 2 s": (missing_after(24.0), "stops"),
    "3 s late (older than max_spat_age_s)": (late(3.0), "stops"),
    "1 s late": (late(1.0), "crosses"),
    "overlapping intervals": (overlapping, "stops"),
    "unsorted intervals": (unsorted, "stops"),
    "state red, intervals green": (state_says_red_intervals_say_green, "stops"),
    "state green, intervals red": (state_says_green_intervals_say_red, "no red"),   # consistent from 42 s
    "every other message contradictory": (flapping, "no red"),
    "non-finite interval times": (nan_times, "stops"),
    "only the current state": (only_current_state, "no red"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_controller_never_plans_through_a_red_it_cannot_rule_out(context, case):
    spat_at, expect = CASES[case]
    node = make_controller(context)
    try:
        log = drive(node, spat_at)
    finally:
        node.destroy_node()
    assert_never_through_red(log)
    x_end = log[-1]["x"]
    if expect == "crosses":
        assert crossings(log) and all(true_state(t) == "green" for t in crossings(log))
    elif expect == "stops":
        assert not crossings(log) and x_end < STOP_LINE_M and log[-1]["v"] < 0.5, (x_end, log[-1]["v"])
    rejected = node.diagnostics.counters["spat_rejected"]
    assert (rejected > 0) == (case in ("overlapping intervals", "unsorted intervals", "state red, intervals green",
                                       "state green, intervals red", "every other message contradictory",
                                       "non-finite interval times")), rejected
    if case == "missing after 2 s":
        reasons = {e["cmd"].reason for e in log if e["cmd"].mode == AccelCommand.MODE_FALLBACK}
        assert any("SPaT stale or missing near the stop line" in r for r in reasons), reasons


def test_spat_that_never_arrives_with_the_stop_line_known_from_the_map(context):
    node = make_controller(context, map_stop_line_m=STOP_LINE_M)
    try:
        log = drive(node, lambda t: None)
    finally:
        node.destroy_node()
    assert_never_through_red(log)
    assert not crossings(log) and log[-1]["x"] < STOP_LINE_M
    assert all(e["cmd"].mode == AccelCommand.MODE_FALLBACK for e in log if STOP_LINE_M - e["x"] <= 350.0)


# --------------------------------------------------------------------------- any message
STATES = st.sampled_from([0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 200])
TIMES = st.floats(min_value=-30.0, max_value=90.0, allow_nan=False) | st.sampled_from([math.nan, math.inf])


@st.composite
def arbitrary_spat(draw):
    n = draw(st.integers(0, 5))
    intervals = []
    for _ in range(n):
        a, length = draw(TIMES), draw(st.floats(min_value=-5.0, max_value=40.0))
        intervals.append((draw(STATES), a, a + length))
    if draw(st.booleans()):
        intervals.sort(key=lambda iv: iv[1] if math.isfinite(iv[1]) else 0.0)
    msg = spat_msg(0.0, [], event_state=draw(STATES))
    msg.movements[0].upcoming = [PhaseInterval(event_state=s, start_time_s=float(a), end_time_s=float(b))
                                 for s, a, b in intervals]
    msg.movements[0].likely_end_time_s = draw(TIMES)
    return msg, draw(st.floats(min_value=-3.0, max_value=0.0))


@pytest.fixture(scope="module")
def shared_controller(context):
    node = make_controller(context)
    yield node
    node.destroy_node()


@settings(max_examples=40, deadline=None)
@given(case=arbitrary_spat())
def test_any_spat_message_no_applied_plan_crosses_outside_its_green(shared_controller, case):
    """Times are relative to now (the message is shifted to now + offset)."""
    node = shared_controller
    msg, age = case
    now = 1000.0 + 10.0 * len(node.pub.msgs)          # a fresh, on-grid time per example
    msg.header.stamp = to_time_msg(now + age)
    for p in msg.movements[0].upcoming:
        p.start_time_s, p.end_time_s = p.start_time_s + now, p.end_time_s + now
    msg.movements[0].likely_end_time_s += now
    node._on_spat(msg)
    node._on_prediction(prediction(now))
    x, v = STOP_LINE_M - 100.0, 12.0
    node._on_ego(ego_msg(now, x, v, 0.0))
    cmd = node.pub.msgs[-1]
    assert math.isfinite(cmd.accel_mps2) and np.all(np.isfinite(cmd.planned_accel_mps2))
    t_cross = plan_crossing_s(now, x, v, cmd.planned_accel_mps2)
    if cmd.mode == AccelCommand.MODE_OPTIMAL and t_cross is not None:
        parsed = spat_intervals(msg, now + age)
        assert parsed is not None, "planned through the line on a rejected SPaT"
        assert any(s == "green" and a <= t_cross < b for s, a, b in parsed.intervals), (t_cross, parsed)
    if cmd.mode == AccelCommand.MODE_FALLBACK:
        assert plan_crossing_s(now, x, v, cmd.planned_accel_mps2[:1]) is None   # 100 m away: stop is possible
