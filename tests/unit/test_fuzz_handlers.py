"""Message handlers fuzzed with hypothesis: no exception escapes a callback (docs/fault_injection.md).

Every subscription callback of the estimator, predictor, controller, bridge and V2V
relay nodes is called directly (the nodes are built in an rclpy Context but never
spun) with generated messages: any float (NaN, ±inf, huge, denormal), empty and huge
arrays, array sizes that do not match, any value of the integer fields' types
(``uint8`` lanes 0..255), any stamp (negative seconds, nanoseconds >= 1e9). After each
one, a good message must still be processed normally (the node's state stays sane).
"""
from __future__ import annotations

import importlib
import math
import re

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from hypothesis import HealthCheck, given, settings, strategies as st
from rclpy.parameter import Parameter

from ecolc_common.timeconv import to_time_msg
from ecolc_controller.node import ControllerNode
from ecolc_estimator.node import EstimatorNode
from ecolc_msgs.msg import (AccelCommand, EgoState, MovementState, PhaseInterval, PrecedingTrajectory, SPaT,
                            TrafficPrediction, TrafficState, V2VArray, V2VReport)
from ecolc_predictor.node import PredictorNode
from ecolc_system.v2v_relay import V2VRelay
from sumo_bridge.node import SumoBridge

from helpers.nodes import Captured, captured_node, leased_context

pytestmark = pytest.mark.filterwarnings("ignore::RuntimeWarning")   # numpy overflow on 1e308 inputs

FUZZ = settings(max_examples=75, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                         HealthCheck.too_slow])

# ------------------------------------------------------------------ message strategies
FLOATS = st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from(
    [0.0, -0.0, math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, 15.0, 500.0, -1.0])
INT_RANGES = {"int8": (-2 ** 7, 2 ** 7 - 1), "uint8": (0, 2 ** 8 - 1), "int16": (-2 ** 15, 2 ** 15 - 1),
              "uint16": (0, 2 ** 16 - 1), "int32": (-2 ** 31, 2 ** 31 - 1), "uint32": (0, 2 ** 32 - 1),
              "int64": (-2 ** 63, 2 ** 63 - 1), "uint64": (0, 2 ** 64 - 1)}
MAX_STAMP_S = 2 ** 31 - 1000   # leaves room for the "later" good message after a fuzzed one
STAMPS = st.builds(Time, sec=st.integers(-2 ** 31, MAX_STAMP_S) | st.sampled_from([0, 1, 20, 21]),
                   nanosec=st.integers(0, 2 ** 32 - 1) | st.sampled_from([0, 500_000_000, 999_999_999]))


def _int_strategy(kind: str):
    lo, hi = INT_RANGES[kind]
    return st.integers(lo, hi) | st.sampled_from([lo, hi, 0, 1, 2])


def _message_class(name: str):
    pkg, _, cls = name.partition("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), cls)


def field_strategy(type_name: str, depth: int = 0):
    """A hypothesis strategy for one field type as ``get_fields_and_field_types`` names it."""
    if type_name in ("double", "float"):
        return FLOATS
    if type_name == "boolean":
        return st.booleans()
    if type_name in ("string", "wstring"):
        return st.text(max_size=6)
    if type_name in INT_RANGES:
        return _int_strategy(type_name)
    m = re.fullmatch(r"sequence<(.+)>", type_name)
    if m:
        elem = field_strategy(m.group(1), depth + 1)
        huge = st.builds(lambda x, n: [x] * n, elem, st.sampled_from([1_000, 20_000]))
        small = st.lists(elem, max_size=6 if depth == 0 else 3)
        return small | huge if depth == 0 else small
    if type_name == "builtin_interfaces/Time":
        return STAMPS
    return message_strategy(_message_class(type_name), depth + 1)


def message_strategy(cls, depth: int = 0):
    fields = cls.get_fields_and_field_types()
    return st.fixed_dictionaries({k: field_strategy(t, depth) for k, t in fields.items()}).map(
        lambda kw: cls(**kw))


# Structurally valid messages with fuzzed values reach deeper than random sizes do.
N_LANES, N_CELLS = 2, 57     # the estimator's default corridor (850 m of 15 m cells)


@st.composite
def estimates(draw):
    n = N_LANES * N_CELLS
    msg = draw(message_strategy(TrafficState))
    if draw(st.booleans()):   # right sizes, weird values
        msg.n_lanes, msg.n_cells, msg.cell_length_m = N_LANES, N_CELLS, 15.0
        base = draw(st.sampled_from([0.02, 0.0, 0.13, 1e3]))
        for name in ("density_veh_per_m", "speed_mps", "density_var", "speed_var"):
            arr = np.full(n, base if name.startswith("density") else 10.0)
            for i in draw(st.lists(st.integers(0, n - 1), max_size=4)):
                arr[i] = draw(FLOATS)
            setattr(msg, name, arr.tolist())
        msg.origin_m = draw(st.sampled_from([0.0, -50.0, 1e9]) | FLOATS)
    return msg


@st.composite
def predictions(draw):
    msg = draw(message_strategy(TrafficPrediction))
    if draw(st.booleans()):   # a preceding trajectory of consistent length, weird values
        k = draw(st.integers(1, 12))
        t0 = draw(st.floats(-5.0, 30.0))
        msg.preceding = PrecedingTrajectory(
            time_s=[t0 + i for i in range(k)],
            position_m=[draw(FLOATS) if draw(st.booleans()) else 450.0 + 10 * i for i in range(k)],
            speed_mps=[draw(FLOATS) if draw(st.booleans()) else 10.0 for _ in range(k)],
            sigma_m=[draw(FLOATS) if draw(st.booleans()) else 1.0 for _ in range(k)],
            source=[draw(st.integers(0, 255)) for _ in range(k)])
    return msg


@st.composite
def spats(draw):
    msg = draw(message_strategy(SPaT))
    if draw(st.booleans()):
        msg.stop_line_position_m = 500.0
        msg.movements = [MovementState(
            event_state=draw(_int_strategy("uint8")), likely_end_time_s=draw(FLOATS),
            upcoming=[PhaseInterval(event_state=draw(st.integers(0, 9)), start_time_s=draw(FLOATS),
                                    end_time_s=draw(FLOATS)) for _ in range(draw(st.integers(0, 4)))])]
    return msg


STRATEGIES = {V2VArray: message_strategy(V2VArray), EgoState: message_strategy(EgoState),
              SPaT: spats(), TrafficState: estimates(), TrafficPrediction: predictions(),
              AccelCommand: message_strategy(AccelCommand)}


# ------------------------------------------------------------------ nodes under test
@pytest.fixture(scope="module")
def context():
    with leased_context(hint=89) as ctx:
        yield ctx


def callbacks(node) -> dict:
    """topic -> (message type, callback) of a node's subscriptions."""
    return {s.topic_name: (s.msg_type, s.callback) for s in node.subscriptions}


class Clock:
    """Stamps of the good messages: always later than anything fuzzed so far."""

    def __init__(self):
        self.t = 100.0

    def after(self, msg) -> float:
        stamps = [getattr(getattr(msg, "header", None), "stamp", None)]
        if isinstance(msg, V2VArray):
            stamps += [r.stamp for r in msg.reports[:10]]
        for s in stamps:
            if s is not None:
                self.t = max(self.t, s.sec + s.nanosec * 1e-9)
        self.t = math.floor(self.t) + 2.0      # on the 1 s grid, in a later period
        return self.t


def stamped(msg, t):
    msg.header.stamp = to_time_msg(t)
    return msg


def good_reports(t):
    return [V2VReport(vehicle_id=f"cv{i}", lane=i % 2, position_m=100.0 + 60.0 * i, speed_mps=10.0,
                      stamp=to_time_msg(t), has_leader=True, gap_m=40.0, leader_speed_mps=10.0) for i in range(6)]


def good_ego(t):
    return stamped(EgoState(vehicle_id="cav", lane=1, position_m=300.0, speed_mps=10.0, has_leader=True,
                            gap_m=30.0, leader_speed_mps=10.0), t)


def good_spat(t):
    m = MovementState(event_state=MovementState.PROTECTED_MOVEMENT_ALLOWED,
                      upcoming=[PhaseInterval(event_state=MovementState.PROTECTED_MOVEMENT_ALLOWED,
                                              start_time_s=t - 1.0, end_time_s=t + 19.0),
                                PhaseInterval(event_state=MovementState.PROTECTED_CLEARANCE,
                                              start_time_s=t + 19.0, end_time_s=t + 21.0)])
    return stamped(SPaT(stop_line_position_m=500.0, movements=[m]), t)


def good_estimate(t):
    n = N_LANES * N_CELLS
    return stamped(TrafficState(cell_length_m=15.0, origin_m=0.0, n_lanes=N_LANES, n_cells=N_CELLS,
                                density_veh_per_m=[0.02] * n, speed_mps=[10.0] * n, density_var=[1e-4] * n,
                                speed_var=[1.0] * n), t)


def good_prediction(t):
    k = 11
    pre = PrecedingTrajectory(time_s=[t + i for i in range(k)], position_m=[330.0 + 10.0 * i for i in range(k)],
                              speed_mps=[10.0] * k, sigma_m=[1.0] * k,
                              source=[PrecedingTrajectory.SOURCE_MEASURED_LEADER] * k)
    # the cells at t + 1 ... t + 10 (the controller's 10 s horizon), the leader at t ... t + 10
    return stamped(TrafficPrediction(dt_s=1.0, n_steps=k - 1, n_lanes=N_LANES, n_cells=N_CELLS, cell_length_m=15.0,
                                     preceding=pre), t)


def finite_array(values) -> bool:
    return bool(np.all(np.isfinite(np.asarray(values, float))))


@pytest.fixture(scope="module")
def estimator(context):
    # callbacks are called directly: no bound source (the relay here publishes /v2v too)
    yield from captured_node(EstimatorNode, context, parameter_overrides=[Parameter("v2v_source_node", value="")])


@pytest.fixture(scope="module")
def predictor(context):
    # callbacks are called directly: no bound source (the relay here publishes /v2v too)
    yield from captured_node(PredictorNode, context, parameter_overrides=[Parameter("v2v_source_node", value="")])


@pytest.fixture(scope="module")
def controller(context):
    yield from captured_node(ControllerNode, context)


@pytest.fixture(scope="module")
def bridge(context, tmp_path_factory):
    node = SumoBridge(context=context, parameter_overrides=[
        Parameter("run_dir", value=str(tmp_path_factory.mktemp("fuzz_bridge"))),
        Parameter("wait_for_estimate", value=True)])
    yield node
    node.destroy_node()


@pytest.fixture(scope="module")
def relay(context):
    yield from captured_node(V2VRelay, context, parameter_overrides=[Parameter("drop_p", value=0.1),
                                                                     Parameter("corrupt_p", value=0.1)])


# ------------------------------------------------------------------ the tests
def sane_estimate(est) -> bool:
    rho, v = np.asarray(est.density_veh_per_m), np.asarray(est.speed_mps)
    return (finite_array(rho) and finite_array(v) and finite_array(est.density_var)
            and finite_array(est.speed_var) and (rho.size == 0 or (rho.min() >= 0.0 and rho.max() <= 0.130 + 1e-9
                                                                    and v.min() >= 0.0 and v.max() <= 15.0 + 1e-9)))


def sane_command(cmd) -> bool:
    return (math.isfinite(cmd.accel_mps2) and -4.5 - 1e-9 <= cmd.accel_mps2 <= 2.6 + 1e-9
            and finite_array(cmd.planned_accel_mps2) and math.isfinite(cmd.solve_time_s)
            and all(-4.5 - 1e-9 <= a <= 2.6 + 1e-9 for a in cmd.planned_accel_mps2))


def feed_good_measurements(node, t):
    """Good /spat, /ego/state and /v2v messages stamped t, in that order."""
    cb = callbacks(node)
    cb["/spat"][1](good_spat(t))
    cb["/ego/state"][1](good_ego(t))
    cb["/v2v"][1](stamped(V2VArray(reports=good_reports(t)), t))


def check_estimator(node, clock, fuzzed, start):
    assert all(sane_estimate(e) for e in node.pub.msgs[start:])   # also what the fuzzed input produced
    t = clock.after(fuzzed)
    before = len(node.pub.msgs)
    feed_good_measurements(node, t)
    assert len(node.pub.msgs) == before + 1, "a good /v2v array was not processed"
    est = node.pub.msgs[-1]
    assert est.n_measurements > 0 and est.n_lanes * est.n_cells > 0 and sane_estimate(est)


def check_predictor(node, clock, fuzzed, start):
    assert all(finite_array(p.density_veh_per_m) and finite_array(p.speed_mps) for p in node.pub.msgs[start:])
    t = clock.after(fuzzed)
    before = len(node.pub.msgs)
    feed_good_measurements(node, t)
    callbacks(node)["/traffic/estimate"][1](good_estimate(t))
    assert len(node.pub.msgs) == before + 1, "a good estimate was not processed"
    pred = node.pub.msgs[-1]
    assert finite_array(pred.density_veh_per_m) and finite_array(pred.speed_mps)
    p = pred.preceding
    present = np.frombuffer(bytes(p.source), np.uint8) != PrecedingTrajectory.SOURCE_NONE
    assert present.any()
    for arr in (p.time_s, p.position_m, p.speed_mps, p.sigma_m):
        assert finite_array(np.asarray(arr)[present])


def check_controller(node, clock, fuzzed, start):
    t = clock.after(fuzzed)
    before = len(node.pub.msgs)
    cb = callbacks(node)
    cb["/spat"][1](good_spat(t))
    cb["/traffic/prediction"][1](good_prediction(t))
    cb["/ego/state"][1](good_ego(t))
    assert len(node.pub.msgs) >= before + 1, "a good ego state was not answered"
    # every command, also those answering a fuzzed ego state, is finite and within limits
    assert all(sane_command(c) for c in node.pub.msgs[start:]), [c for c in node.pub.msgs[start:]
                                                                   if not sane_command(c)][:1]
    assert node.pub.msgs[-1].header.stamp == to_time_msg(t)


def check_bridge(node, clock, fuzzed, start):
    cb = callbacks(node)
    t = clock.after(fuzzed)
    node._t_s = t                 # the bridge's time: the good command answers this step
    cb["/ego/accel_cmd"][1](stamped(AccelCommand(accel_mps2=-1.25), t))
    assert node.commands.gate.last_accel_mps2 == -1.25 and node.commands.gate.last_stamp_s == pytest.approx(t)
    if isinstance(fuzzed, AccelCommand) and not math.isfinite(fuzzed.accel_mps2):
        assert node.counts.commands_rejected > 0


def check_relay(node, clock, fuzzed, start):
    t = clock.after(fuzzed)
    before = len(node.pub.msgs)
    callbacks(node)["/v2v_raw"][1](stamped(V2VArray(reports=good_reports(t)), t))
    assert len(node.pub.msgs) == before + 1 and node.pub.msgs[-1].header.stamp == to_time_msg(t)


CASES = [("estimator", "/v2v", check_estimator), ("estimator", "/ego/state", check_estimator),
         ("estimator", "/spat", check_estimator),
         ("predictor", "/traffic/estimate", check_predictor), ("predictor", "/v2v", check_predictor),
         ("predictor", "/ego/state", check_predictor), ("predictor", "/spat", check_predictor),
         ("controller", "/ego/state", check_controller), ("controller", "/traffic/prediction", check_controller),
         ("controller", "/spat", check_controller),
         ("bridge", "/ego/accel_cmd", check_bridge), ("bridge", "/traffic/estimate", check_bridge),
         ("relay", "/v2v_raw", check_relay)]


def test_every_subscription_is_fuzzed(estimator, predictor, controller, bridge, relay):
    nodes = {"estimator": estimator, "predictor": predictor, "controller": controller, "bridge": bridge,
             "relay": relay}
    covered = {(n, topic) for n, topic, _ in CASES}
    for name, node in nodes.items():
        assert set(callbacks(node)) == {topic for n, topic in covered if n == name}, name


@pytest.mark.parametrize("node_name, topic, check", CASES, ids=[f"{n}:{t}" for n, t, _ in CASES])
def test_no_exception_escapes_a_callback(request, node_name, topic, check):
    node = request.getfixturevalue(node_name)
    msg_type, callback = callbacks(node)[topic]
    clock = Clock()

    @FUZZ
    @given(msg=STRATEGIES[msg_type])
    def fuzz(msg):
        start = len(node.pub.msgs) if isinstance(getattr(node, "pub", None), Captured) else 0
        callback(msg)                 # must not raise
        check(node, clock, msg, start)   # outputs sane, and the next good message handled normally

    fuzz()
