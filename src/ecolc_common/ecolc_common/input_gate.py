"""Node side of :class:`ecolc_common.source_gate.SourceGate` for a subscribed topic.

Declares the node's ``auth_key_file`` and the bound-source parameter, lists the
topic's publishers before each admission (graph detection), and reports: a foreign
publisher is an ERROR log line naming it and ``<prefix>_foreign_publisher_alarms`` on
``/diagnostics``; a rejected message is counted as ``<prefix>_rejected_<reason>`` and
logged once per reason. A key mismatch (the bound source's messages fail
authentication: it has another key or none) is a configuration error, one ERROR line
that says so; its messages are rejected like any other failure. The bridge's command
input reports its foreign publishers with the same :func:`check_publishers`.
"""
from __future__ import annotations

from ecolc_common import msg_auth
from ecolc_common.source_gate import FOREIGN_PUBLISHER, KEY_MISMATCH, SourceGate


class InputGate:
    """Admit messages of ``topic`` only from the node named by parameter ``bound_param``."""

    def __init__(self, node, diagnostics, topic: str, bound_param: str, bound_default: str, payload, prefix: str):
        self._node = node
        self._diagnostics = diagnostics
        self._prefix = prefix
        bound = node.declare_parameter(bound_param, bound_default).value
        key_file = node.declare_parameter("auth_key_file", "").value
        verifier = msg_auth.Verifier(msg_auth.load_key(key_file), payload) if key_file else None
        self.gate = SourceGate(topic, bound, verifier)
        self._logged: set[str] = set()

    def check_publishers(self) -> None:
        check_publishers(self._node, self._diagnostics, self.gate, f"{self._prefix}_", "source",
                         "its messages fail authentication and are dropped",
                         "no authentication: every message is rejected until it is gone")

    def admit(self, msg) -> bool:
        """True if ``msg`` is from the bound source; else counted (and logged once per reason)."""
        self.check_publishers()
        reason = self.gate.admit(msg)
        if reason is None:
            return True
        self._diagnostics.count(f"{self._prefix}_rejected_{reason}")
        if reason not in self._logged and reason == KEY_MISMATCH:
            self._logged.add(reason)
            self._node.get_logger().error(
                f"key mismatch on {self.gate.topic}: the messages of '{self.gate.bound_node}', its only "
                "publisher, fail authentication (it has another auth_key_file, or none); give every node "
                "the same auth_key_file. Every message is rejected (logged once; counted on /diagnostics)")
        elif reason not in self._logged:
            self._logged.add(reason)
            why = ("a foreign publisher exists and messages are not authenticated" if reason == FOREIGN_PUBLISHER
                   else "failed authentication")
            self._node.get_logger().warning(
                f"rejected {self.gate.topic} message ({reason}): {why}; only '{self.gate.bound_node}' "
                f"is trusted (logged once; counted on /diagnostics)")
        return False


def check_publishers(node, diagnostics, gate: SourceGate, prefix: str, role: str, authenticated_action: str,
                     unauthenticated_action: str) -> None:
    """Graph detection for ``gate``'s topic: the publishers ``node`` sees now. Each one
    that appeared and is not the bound ``role`` (source, controller) is an ERROR line
    naming it and what happens to its messages, and ``<prefix>foreign_publisher_alarms``;
    one that is gone a warning; ``<prefix>foreign_publishers`` lists those left."""
    infos = node.get_publishers_info_by_topic(gate.topic)
    appeared, gone = gate.set_publishers((i.node_name, i.node_namespace) for i in infos)
    log = node.get_logger()
    for name in appeared:
        diagnostics.count(f"{prefix}foreign_publisher_alarms")
        action = authenticated_action if gate.authenticated else unauthenticated_action
        log.error(f"ALARM: node {name} publishes {gate.topic} but is not the bound {role} '{gate.bound_node}': {action}")
    for name in gone:
        log.warning(f"foreign publisher {name} of {gate.topic} is gone")
    if appeared or gone:
        diagnostics.set(f"{prefix}foreign_publishers", ",".join(gate.foreign))
