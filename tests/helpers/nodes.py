"""Nodes driven by direct calls of their callbacks, in an rclpy Context that is never spun."""
from __future__ import annotations

import contextlib

import rclpy

from ecolc_system.domain_lease import lease_domain


@contextlib.contextmanager
def leased_context(hint: int):
    """An initialised ``rclpy.Context`` on a leased DDS domain (``lease_domain(hint)``),
    shut down and the domain released on exit."""
    with lease_domain(hint=hint) as lease:
        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=lease.domain_id)
        try:
            yield ctx
        finally:
            ctx.try_shutdown()


class Captured:
    """Stands in for a node's data publisher: keeps what is published in ``msgs``."""

    def __init__(self):
        self.msgs = []

    def publish(self, msg):
        self.msgs.append(msg)


def captured_node(node_class, context, **kwargs):
    """Fixture body: ``node_class(context=context, **kwargs)`` with its ``pub`` replaced
    by a :class:`Captured`, destroyed at teardown (``yield from captured_node(...)``)."""
    node = node_class(context=context, **kwargs)
    node.pub = Captured()
    yield node
    node.destroy_node()
