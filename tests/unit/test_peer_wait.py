"""The bridge's wait for its answering peers before the first step (sumo_bridge.peer_wait)."""
from sumo_bridge.peer_wait import PeerWait, unmatched


class Pub:
    def __init__(self, n):
        self.n = n

    def get_subscription_count(self):
        return self.n


class Sub:
    def __init__(self, n):
        self.n = n

    def get_publisher_count(self):
        return self.n


def test_unmatched_names_each_topic_without_its_peer():
    assert unmatched({"/v2v": Pub(0), "/ego/state": Pub(2)}, {"/traffic/estimate": Sub(0)}) == \
        ["/v2v (no subscriber)", "/traffic/estimate (no publisher)"]
    assert unmatched({"/v2v": Pub(1)}, {"/traffic/estimate": Sub(1)}) == []


def test_the_first_step_waits_for_the_peers_then_starts_anyway_and_says_so():
    warned = []
    v2v, estimate = Pub(0), Sub(1)
    wait = PeerWait(10.0, {"/v2v": v2v}, {"/traffic/estimate": estimate}, warned.append)
    assert not wait.ready(-0.5)                 # the start delay is not over
    assert not wait.ready(2.0)                  # the estimator has not matched /v2v yet
    v2v.n = 1
    assert wait.ready(2.5) and warned == []     # matched: go
    v2v.n = 0
    assert wait.ready(10.0) and len(warned) == 1 and "/v2v (no subscriber)" in warned[0]


def test_no_wait_when_an_in_process_caller_starts_the_bridge():
    assert PeerWait(0.0, {"/v2v": Pub(0)}, {}, print).ready(0.0)
