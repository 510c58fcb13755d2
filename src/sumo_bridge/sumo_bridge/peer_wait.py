"""Before its first step, a bridge started as its own process waits for the nodes that
answer it (by hand, ``tools/launch``): a fixed ``start_delay_s`` alone depends on how fast
the other processes start and discover each other, and a first /v2v array that no
estimator has matched yet is lost (volatile QoS), so the first lockstep step would wait
its whole ``lockstep_timeout_s`` for an estimate that never comes.

:class:`PeerWait` is ready once every awaited peer is matched: a subscription on each of
the bridge's publishers that a peer reads (``/v2v`` for the estimator, ``/ego/state`` for
the controller), a publisher on each answer it subscribes (``/traffic/estimate``,
``/traffic/prediction``, ``/ego/accel_cmd``), or once ``peer_wait_s`` has passed (then it
says once which were missing). ``peer_wait_s`` 0 does not wait (an in-process caller
starts the bridge itself once everything is matched: ``ecolc_system.graph``).
"""
from __future__ import annotations

from typing import Any, Callable, Mapping


def unmatched(publishers: Mapping[str, Any], subscriptions: Mapping[str, Any]) -> list[str]:
    """The topics without their peer: publishers without a matched subscription, then
    subscriptions without a matched publisher."""
    return ([f"{topic} (no subscriber)" for topic, p in publishers.items() if p.get_subscription_count() == 0]
            + [f"{topic} (no publisher)" for topic, s in subscriptions.items() if s.get_publisher_count() == 0])


class PeerWait:
    """Whether the first step may be taken, ``waited_s`` after the start delay."""

    def __init__(self, wait_s: float, publishers: Mapping[str, Any], subscriptions: Mapping[str, Any],
                 warn: Callable[[str], None]):
        self.wait_s, self.publishers, self.subscriptions, self._warn = float(wait_s), publishers, subscriptions, warn

    def ready(self, waited_s: float) -> bool:
        if waited_s < 0.0:
            return False
        if self.wait_s <= 0.0:
            return True
        missing = unmatched(self.publishers, self.subscriptions)
        if missing and waited_s < self.wait_s:
            return False
        if missing:
            self._warn(f"starting without a matched peer after {self.wait_s:g} s: {', '.join(missing)}")
        return True


def bridge_peers(params, outputs, answers: Mapping[str, Any], warn: Callable[[str], None]) -> PeerWait:
    """The bridge's wait: ``/ego/state`` and ``/ego/accel_cmd`` when the controller drives
    the CAV, ``/v2v`` when an estimate is awaited, and every answer subscription in
    ``answers`` (topic -> subscription)."""
    external = params.cav_mode == "external"
    publishers = {**({"/ego/state": outputs.ego} if external else {}),
                  **({"/v2v": outputs.v2v} if params.wait_for_estimate else {})}
    return PeerWait(params.peer_wait_s, publishers,
                    {k: s for k, s in answers.items() if external or k != "/ego/accel_cmd"}, warn)
