"""Estimator and predictor nodes: V2V only from the bound source, authenticated; a
second array of one step merged by vehicle id (callbacks called directly)."""
from __future__ import annotations

import pytest
from rclpy.parameter import Parameter

from ecolc_common import msg_auth
from ecolc_common.timeconv import to_time_msg
from ecolc_estimator.node import EstimatorNode
from ecolc_msgs.msg import EgoState, V2VArray, V2VReport
from ecolc_predictor.node import PredictorNode
from helpers.nodes import leased_context


@pytest.fixture(scope="module")
def context():
    with leased_context(hint=93) as ctx:
        yield ctx


@pytest.fixture(scope="module")
def key_file(tmp_path_factory):
    return msg_auth.generate_key_file(tmp_path_factory.mktemp("key") / "launch.key")


def node(cls, context, key_file, **params):
    values = {"use_sim_time": True, "auth_key_file": str(key_file), "v2v_source_node": "", **params}
    return cls(context=context, parameter_overrides=[Parameter(k, value=v) for k, v in values.items()])


def array(t, reports, signer=None):
    msg = V2VArray(reports=reports)
    msg.header.stamp = to_time_msg(t)
    return signer.sign(msg) if signer else msg


def report(vid, t, x):
    return V2VReport(vehicle_id=vid, lane=0, position_m=x, speed_mps=10.0, stamp=to_time_msg(t),
                     has_leader=False, gap_m=float("nan"), leader_speed_mps=float("nan"))


def sub(n, topic):
    return next(s.callback for s in n.subscriptions if s.topic_name == topic)


def test_predictor_merges_a_second_signed_array_and_rejects_unsigned_ones(context, key_file):
    pred = node(PredictorNode, context, key_file)
    signer = msg_auth.Signer(msg_auth.load_key(key_file), msg_auth.v2v_array_payload)
    on_v2v = sub(pred, "/v2v")
    on_v2v(array(5.0, [report("a", 5.0, 100.0), report("b", 5.0, 200.0)], signer))
    on_v2v(array(5.0, [report("b", 5.0, 210.0), report("c", 5.0, 300.0)], signer))   # same step: merged
    on_v2v(array(5.0, [report("phantom", 5.0, 50.0)]))                                 # unsigned: rejected
    assert [(r.vehicle_id, r.position_m) for r in pred._v2v.reports] == [("a", 100.0), ("b", 210.0), ("c", 300.0)]
    assert pred.diagnostics.counters["v2v_arrays_merged"] == 1
    assert pred.diagnostics.counters["v2v_rejected_unauthenticated"] == 1
    on_v2v(array(5.5, [report("d", 5.5, 400.0)], signer))                             # a later step replaces
    assert [r.vehicle_id for r in pred._v2v.reports] == ["d"]
    pred.destroy_node()


def test_estimator_merges_into_a_held_array_and_drops_a_replay(context, key_file):
    est = node(EstimatorNode, context, key_file, ego_wait_s=60.0)
    cycles = []

    def run_cycle(t_s, reports):   # what the cycle got (the core is not under test here)
        cycles.append((t_s, sorted((r.vehicle_id, r.position_m) for r in reports)))

    est._run_cycle = run_cycle
    signer = msg_auth.Signer(msg_auth.load_key(key_file), msg_auth.v2v_array_payload)
    on_v2v, on_ego = sub(est, "/v2v"), sub(est, "/ego/state")
    ego = EgoState(vehicle_id="cav", lane=1, position_m=250.0, speed_mps=10.0, has_leader=False,
                   gap_m=float("nan"), leader_speed_mps=float("nan"))
    ego.header.stamp = to_time_msg(4.5)
    on_ego(ego)                                            # ego states flow, the one for 5.0 s is still to come
    first = array(5.0, [report("a", 5.0, 100.0), report("b", 5.0, 200.0)], signer)
    on_v2v(first)
    assert est.trigger.held is not None and cycles == []          # held for the ego state
    on_v2v(array(5.0, [report("b", 5.0, 205.0), report("c", 5.0, 300.0)], signer))
    on_v2v(first)                                          # replayed: old sequence number
    ego5 = EgoState(vehicle_id="cav", lane=1, position_m=255.0, speed_mps=10.0, has_leader=False,
                    gap_m=float("nan"), leader_speed_mps=float("nan"))
    ego5.header.stamp = to_time_msg(5.0)
    on_ego(ego5)                                           # releases the held, merged cycle
    assert cycles == [(5.0, [("a", 100.0), ("b", 205.0), ("c", 300.0), ("cav", 255.0)])]
    assert est.diagnostics.counters["v2v_arrays_merged"] == 1
    assert est.diagnostics.counters["v2v_rejected_replayed_sequence"] == 1
    on_v2v(array(5.0, [report("late", 5.0, 10.0)], signer))   # after the cycle of its step: counted, skipped
    assert est.diagnostics.counters["v2v_arrays_after_cycle"] == 1 and len(cycles) == 1
    est.destroy_node()
