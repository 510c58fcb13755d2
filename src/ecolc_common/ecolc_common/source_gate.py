"""Accept an input topic only from its bound source (no rclpy).

Two mechanisms (README "Trust at the vehicle interface"):

* graph detection: the node lists the topic's publishers (rclpy's
  ``get_publishers_info_by_topic``) and passes their node names to
  :meth:`SourceGate.set_publishers`; any node other than the bound one is *foreign*
  and raises an alarm (on ``/diagnostics``, naming the node) until it is gone;
* authentication (:mod:`ecolc_common.msg_auth`): with a key, every message must carry
  a valid tag and a new sequence number.

Decision (:meth:`SourceGate.admit`): with authentication on, a message that verifies
comes from the bound source, whoever else publishes, so a foreign publisher is only an
alarm and its messages are dropped one by one. With authentication off, messages
cannot be told apart: while a foreign publisher exists every message is rejected
(``foreign_publisher``) and the node applies its documented safe action. An empty
bound name switches graph detection off (a test or tool that drives the node
directly).

Key mismatch (``key_mismatch``, a configuration error, not a rogue): with a key, a
message that fails authentication (no tag or a wrong one) while the bound source is
the topic's only publisher and no message has verified yet means the bound source
signs with another key or none. With ``flag_tagged`` (the bridge, whose commands come
from a controller it never replays) and no key, a tagged message means the sender has
a key and this node has none. Such messages are rejected as ``key_mismatch`` and
:attr:`SourceGate.key_mismatch` is set, from the first such message on.

Nodes still in discovery are listed by rmw with the placeholder name
``_NODE_NAME_UNKNOWN_``; they are not foreign (their name comes with the next graph
update, and a real foreign node is then named).
"""
from __future__ import annotations

from collections import Counter
from typing import Callable, Iterable, Sequence, TypeVar

from ecolc_common.msg_auth import BAD_TAG, UNAUTHENTICATED, Verifier

FOREIGN_PUBLISHER = "foreign_publisher"
KEY_MISMATCH = "key_mismatch"
#: rmw's name for a node whose name is not discovered yet
UNKNOWN_NODE_NAME = "_NODE_NAME_UNKNOWN_"

T = TypeVar("T")


def node_matches(bound: str, name: str, namespace: str = "/") -> bool:
    """``bound`` names this node: ``"ecolc_controller"`` (any namespace) or a full
    ``"/ns/ecolc_controller"``."""
    if "/" not in bound:
        return name == bound
    full = namespace.rstrip("/") + "/" + name
    return full == "/" + bound.strip("/")


class SourceGate:
    """Bound source, foreign publishers and the admission decision of one topic."""

    def __init__(self, topic: str, bound_node: str, verifier: Verifier | None = None, flag_tagged: bool = False):
        self.topic = topic
        self.bound_node = bound_node
        self.verifier = verifier
        self.flag_tagged = flag_tagged
        self.key_mismatch = False   # set by the first key_mismatch rejection
        self._verified_any = False
        self.foreign: tuple[str, ...] = ()
        self.rejected: Counter[str] = Counter()
        self.alarms = 0    # foreign publishers that appeared (each counted once while present)

    @property
    def authenticated(self) -> bool:
        return self.verifier is not None

    def set_publishers(self, nodes: Iterable[tuple[str, str]]) -> tuple[list[str], list[str]]:
        """Update from the topic's publishers ``(node name, namespace)``; returns the
        full names of foreign nodes that (appeared, disappeared) since the last call."""
        if not self.bound_node:
            return [], []
        now = tuple(sorted({ns.rstrip("/") + "/" + name for name, ns in nodes
                            if name != UNKNOWN_NODE_NAME and not node_matches(self.bound_node, name, ns)}))
        appeared = [n for n in now if n not in self.foreign]
        gone = [n for n in self.foreign if n not in now]
        self.alarms += len(appeared)
        self.foreign = now
        return appeared, gone

    @property
    def unsafe(self) -> bool:
        """Messages cannot be trusted: a foreign publisher and no authentication."""
        return bool(self.foreign) and not self.authenticated

    def admit(self, msg) -> str | None:
        """None if ``msg`` is accepted as from the bound source, else the reason (counted)."""
        if self.verifier is not None:
            reason = self.verifier.check(msg)
            if reason is None:
                self._verified_any = True
            elif reason in (BAD_TAG, UNAUTHENTICATED) and not self.foreign and not self._verified_any:
                reason = KEY_MISMATCH
        elif self.foreign:
            reason = FOREIGN_PUBLISHER
        else:
            reason = KEY_MISMATCH if self.flag_tagged and len(bytes(msg.tag)) else None
        if reason is not None:
            self.rejected[reason] += 1
            self.key_mismatch = self.key_mismatch or reason == KEY_MISMATCH
        return reason


def merge_by_key(first: Sequence[T], second: Sequence[T], key: Callable[[T], str],
                 time_s: Callable[[T], float]) -> list[T]:
    """Reports of two arrays of one step from one source, merged by vehicle: one per
    key, the newer (``time_s``) wins, on equal times the second array's; the first
    array's order, then the second's new keys."""
    merged: dict[str, T] = {}
    for r in first:
        k = key(r)
        if k not in merged or time_s(r) >= time_s(merged[k]):
            merged[k] = r
    for r in second:
        k = key(r)
        if k not in merged or time_s(r) >= time_s(merged[k]):
            merged[k] = r
    return list(merged.values())
