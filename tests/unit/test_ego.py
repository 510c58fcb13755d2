"""ecolc_model.ego: the one ego-state type, and its conversion from the message."""
from __future__ import annotations

import math

from ecolc_common.ego_conv import ego_state
from ecolc_common.timeconv import to_time_msg
from ecolc_model.ego import EgoState
from ecolc_model.reports import V2VReport
from ecolc_msgs.msg import EgoState as EgoStateMsg


def test_finiteness_of_own_state_and_of_leader():
    e = EgoState(position_m=10.0, speed_mps=5.0, time_s=1.0)
    assert e.is_finite() and e.leader_is_finite()                 # no leader: nothing to check
    assert not EgoState(position_m=10.0, speed_mps=5.0).is_finite()   # no stamp yet
    assert not EgoState(position_m=math.nan, speed_mps=5.0, time_s=1.0).is_finite()
    assert not EgoState(position_m=10.0, speed_mps=5.0, time_s=1.0, has_leader=True, gap_m=math.inf,
                        leader_speed_mps=3.0).leader_is_finite()


def test_the_ego_is_one_more_v2v_report():
    e = EgoState(position_m=250.0, speed_mps=10.0, accel_mps2=0.5, lane=1, has_leader=True, gap_m=30.0,
                 leader_speed_mps=9.0, leader_id="l1.002", vehicle_id="cav", time_s=5.0)
    assert e.report() == V2VReport("cav", 1, 250.0, 10.0, 0.5, 5.0, True, 30.0, 9.0)


def test_message_conversion_keeps_every_field_and_the_header_stamp():
    msg = EgoStateMsg(vehicle_id="cav", lane=1, position_m=250.0, speed_mps=10.0, accel_mps2=-1.5,
                      has_leader=True, gap_m=30.0, leader_speed_mps=9.0, leader_id="l1.002")
    msg.header.stamp = to_time_msg(12.5)
    assert ego_state(msg) == EgoState(250.0, 10.0, -1.5, 1, True, 30.0, 9.0, "l1.002", "cav", 12.5)
