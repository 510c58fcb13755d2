"""``ecolc_msgs/EgoState`` -> :class:`ecolc_model.ego.EgoState` (the one conversion the
predictor and the controller share)."""
from __future__ import annotations

from ecolc_common.timeconv import to_seconds
from ecolc_model.ego import EgoState


def ego_state(msg) -> EgoState:
    """The message's fields as the core type, stamped with its header."""
    return EgoState(position_m=float(msg.position_m), speed_mps=float(msg.speed_mps),
                    accel_mps2=float(msg.accel_mps2), lane=int(msg.lane), has_leader=bool(msg.has_leader),
                    gap_m=float(msg.gap_m), leader_speed_mps=float(msg.leader_speed_mps),
                    leader_id=str(msg.leader_id), vehicle_id=str(msg.vehicle_id),
                    time_s=to_seconds(msg.header.stamp))
