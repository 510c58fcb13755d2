"""The bridge's publishers, and the order of one simulation step's messages.

Per step: ``/clock``; for an oracle bridge on the prediction grid the true future lane
changes (``/eval/future_lane_changes``, before the step's ego state and V2V so that the
predictor has them when the step's estimate arrives); ``/spat`` within V2I range;
``/ego/state``; ``/v2v`` (signed with a key), and ``/sim/ground_truth``. Clock, SPaT and
ego state come before ``/v2v``, so that a node that runs its cycle on ``/v2v`` (the
estimator) already has this step's ego state. The messages are built by
:mod:`sumo_bridge.convert`.
"""
from __future__ import annotations

from rosgraph_msgs.msg import Clock

from ecolc_common.qos import CLOCK_QOS, DATA_QOS
from ecolc_common.schedule import on_grid
from ecolc_common.timeconv import to_time_msg
from ecolc_msgs.msg import EgoState, GroundTruth, SPaT, TrafficPrediction, V2VArray
from sumo_bridge import convert


class StepOutputs:
    """Publishers of ``node`` for a scenario's steps (``signer``: a
    :class:`ecolc_common.msg_auth.Signer` of the V2V arrays, or None)."""

    def __init__(self, node, scenario, publish_truth: bool, oracle: bool, signer=None) -> None:
        self.clock = node.create_publisher(Clock, "/clock", CLOCK_QOS)
        self.v2v = node.create_publisher(V2VArray, "/v2v", DATA_QOS)
        self.ego = node.create_publisher(EgoState, "/ego/state", DATA_QOS)
        self.spat = node.create_publisher(SPaT, "/spat", DATA_QOS)
        self.truth = node.create_publisher(GroundTruth, "/sim/ground_truth", DATA_QOS)
        self.future = (node.create_publisher(TrafficPrediction, "/eval/future_lane_changes", DATA_QOS)
                       if oracle else None)
        self._publish_truth, self._signer = publish_truth, signer
        self._cav_id = scenario.controlled_cav.vehicle_id
        self._intersection_id = scenario.signal.intersection_id

    def publish_clock(self, t_s: float):
        """``/clock`` at ``t_s``; returns the stamp."""
        stamp = to_time_msg(t_s)
        self.clock.publish(Clock(clock=stamp))
        return stamp

    def publish_future(self, session, result, horizon_s: float, period_s: float) -> None:
        """Evaluation only, for an oracle bridge with the CAV on the road on the grid of
        ``period_s``: the true lane changes of the next ``horizon_s`` of ``session``
        (:class:`~sumo_bridge.sim.SumoSession`; its SimulationError is passed on)."""
        if self.future is None or result.ego is None or not on_grid(result.time_s, period_s):
            return
        events = session.future_lane_changes(horizon_s)
        self.future.publish(convert.future_lane_changes_msg(events, result.time_s))

    def publish_spat(self, result) -> None:
        if result.spat is not None:
            self.spat.publish(convert.spat_msg(result, self._intersection_id))

    def publish_vehicles(self, result) -> None:
        """The step's ``/ego/state`` (with the CAV on the road), ``/v2v`` and ground truth."""
        t_s = result.time_s
        if result.ego is not None:
            self.ego.publish(convert.ego_state_msg(result.ego, self._cav_id, t_s))
        v2v = convert.v2v_array_msg(result.v2v, t_s)
        self.v2v.publish(self._signer.sign(v2v) if self._signer is not None else v2v)
        if self._publish_truth:
            self.truth.publish(convert.ground_truth_msg(result.truth, t_s))
