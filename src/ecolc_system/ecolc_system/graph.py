"""Run several rclpy nodes in one process on their own DDS domain.

This is what the test harness, ``make demo`` and the evaluation runner use to spin
the real node graph in-process: one ``rclpy.Context`` with its own domain id, one
executor spinning in a background thread. Nodes must accept a ``context`` keyword
argument and pass it on to ``rclpy.node.Node``.

The executor is single-threaded by default: a lockstep graph runs its callbacks one
after the other anyway, and rclpy 7.1's ``MultiThreadedExecutor`` re-queues a
callback's task while it still waits in the thread pool (fixed upstream in
ros2/rclpy#1547), so its spin thread can loop holding the GIL and queue thousands of
copies: measured on the default eco-lc run, 1-2x real time and 70-140 s CPU instead
of 45-50x and 3-4.5 s with the single-threaded executor (same results).

``executor="events"`` spins the graph with rclpy's ``EventsExecutor`` instead (C++,
in rclpy since 7.1 under ``rclpy.experimental``): it dispatches each callback as its
event arrives instead of rebuilding a wait set per callback (eco-lc loop CPU 2.5
instead of 3.0 s, docs/evaluation_runner.md). Lockstep runs give the same results with either (the bridge
waits for every answer of a step before it advances; checked metric by metric in
``tests/integration/test_worker.py``); the evaluation runner uses it over DDS
(``ECOLC_RUN_EXECUTOR=events``), tests and the demo keep the single-threaded executor.
The evaluation runner's default needs no executor at all:
:class:`ecolc_system.loopback.LoopbackGraph` hands the same nodes' messages over in process.

This module imports rclpy lazily so that ``ecolc_model``'s algorithm modules stay
usable without ROS.
"""
from __future__ import annotations

import logging
import os
import threading
import time
from collections import defaultdict
from typing import Callable, Iterable

#: ROS's own topics, left out of :meth:`InProcessGraph.unmatched` by default
INFRASTRUCTURE_TOPICS = frozenset({"/rosout", "/parameter_events"})


def pick_domain_id(offset: int = 0) -> int:
    """A DDS domain id in [1, 100] derived from the process id.

    Parallel test or sweep processes on one machine get different domains so their
    traffic never mixes (docs/architecture.md). Linux keeps domain ids 0-101 free of port clashes.
    """
    return 1 + (os.getpid() + offset) % 100


class InProcessGraph:
    """Spin nodes in a private ``rclpy.Context`` on one domain.

    >>> with InProcessGraph(domain_id=42) as graph:
    ...     node = graph.add(MyNode)
    ...     graph.spin_until(lambda: node.done, timeout_s=5.0)
    """

    EXECUTORS = ("single", "multi", "events")

    def __init__(self, domain_id: int | None = None, n_threads: int = 1, executor: str = "single",
                 count_published: bool = False):
        """``n_threads`` > 1: a ``MultiThreadedExecutor`` with that many threads (see the
        module docstring for why that is not the default); ``executor``: ``single``,
        ``multi`` (``n_threads`` threads) or ``events`` (rclpy's ``EventsExecutor``).
        ``count_published``: count the messages each node added later publishes on its
        reliable publishers (:meth:`published_counts`), so that a recorder can be waited
        for until it has every one (:func:`wait_recorded`)."""
        import rclpy
        from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor

        if executor not in self.EXECUTORS:
            raise ValueError(f"executor '{executor}' is not one of {', '.join(self.EXECUTORS)}")
        if n_threads > 1:
            executor = "multi"
        self.domain_id = pick_domain_id() if domain_id is None else int(domain_id)
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=self.domain_id)
        if executor == "events":
            from rclpy.experimental import EventsExecutor

            self.executor = EventsExecutor(context=self.context)
        elif executor == "multi":
            self.executor = MultiThreadedExecutor(num_threads=max(n_threads, 2), context=self.context)
        else:
            self.executor = SingleThreadedExecutor(context=self.context)
        self.nodes = []
        self._thread: threading.Thread | None = None
        self._count_published = bool(count_published)
        self._published: dict[str, int] = defaultdict(int)

    def add(self, node_factory: Callable, *args, **kwargs):
        """Create a node with this graph's context, add it to the executor, return it."""
        node = node_factory(*args, context=self.context, **kwargs)
        if self._count_published:
            for pub in list(node.publishers):
                self._count(pub)
        self.nodes.append(node)
        self.executor.add_node(node)
        self._ensure_spinning()
        return node

    def _count(self, pub) -> None:
        """Count what ``pub`` publishes (reliable publishers only: a best-effort sample may
        be dropped, so it can never be waited for)."""
        from rclpy.qos import ReliabilityPolicy

        if pub.qos_profile.reliability != ReliabilityPolicy.RELIABLE:
            return
        publish, topic, counts = pub.publish, pub.topic_name, self._published

        def counted(msg):
            publish(msg)
            counts[topic] += 1     # after the call: the sample is in the readers' queues

        pub.publish = counted

    def published_counts(self) -> dict[str, int]:
        """Messages published per topic on the counted publishers (``count_published``)."""
        return dict(self._published)

    def remove(self, node) -> None:
        """Take a node out of the graph and destroy it (simulates a crashed peer)."""
        self.executor.remove_node(node)
        self.nodes.remove(node)
        node.destroy_node()

    def _ensure_spinning(self) -> None:
        if self._thread is None:
            self._thread = threading.Thread(target=self._spin, name="ecolc-graph", daemon=True)
            self._thread.start()

    def _spin(self) -> None:
        from rclpy.exceptions import InvalidHandle
        from rclpy.executors import ExternalShutdownException

        try:
            while self.context.ok():
                try:
                    self.executor.spin_once(timeout_sec=0.05)
                except InvalidHandle:
                    # A callback of a node that remove() destroyed while it ran: that
                    # node is gone (as a crashed process would be), the others spin on.
                    continue
        except (ExternalShutdownException, KeyboardInterrupt):
            pass
        except Exception:  # noqa: BLE001 - rclpy raises RCLError when shut down mid-wait
            if self.context.ok():
                raise

    def spin_until(self, predicate: Callable[[], bool], timeout_s: float, poll_s: float = 0.01) -> bool:
        """Wait (while the executor spins) until ``predicate()`` is true; False on timeout."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if predicate():
                return True
            time.sleep(poll_s)
        return bool(predicate())

    def unmatched(self, topics: Iterable[str] | None = None) -> list[str]:
        """The endpoints of this graph's nodes that DDS has not yet matched with every
        endpoint of the other kind on their topic in this graph, as lines
        ``"node: publisher /topic 1/2 matched"``; empty when all are matched.

        ``topics``: the (resolved) topic names to check; default every topic that has
        both a publisher and a subscription in the graph, except
        :data:`INFRASTRUCTURE_TOPICS`. A peer outside the graph (another process) only
        raises the counts, so it never makes a topic look unmatched.
        """
        pubs, subs = defaultdict(list), defaultdict(list)
        for node in list(self.nodes):
            for pub in list(node.publishers):
                pubs[pub.topic_name].append((node, pub))
            for sub in list(node.subscriptions):
                subs[sub.topic_name].append((node, sub))
        names = (set(pubs) & set(subs)) - INFRASTRUCTURE_TOPICS if topics is None else set(topics)
        out = []
        for name in sorted(names):
            for node, pub in pubs[name]:
                n = pub.get_subscription_count()
                if n < len(subs[name]):
                    out.append(f"{node.get_name()}: publisher {name} {n}/{len(subs[name])} matched")
            for node, sub in subs[name]:
                n = sub.get_publisher_count()
                if n < len(pubs[name]):
                    out.append(f"{node.get_name()}: subscription {name} {n}/{len(pubs[name])} matched")
        return out

    def wait_matched(self, topics: Iterable[str] | None = None, timeout_s: float = 30.0) -> list[str]:
        """Wait until :meth:`unmatched` is empty (every publisher and subscription on
        the checked topics sees all of its peers in the graph); returns what is still
        unmatched after ``timeout_s`` (empty: all matched)."""
        topics = None if topics is None else list(topics)
        self.spin_until(lambda: not self.unmatched(topics), timeout_s)
        return self.unmatched(topics)

    def shutdown(self) -> None:
        """Destroy every node and shut the context down (idempotent)."""
        for node in list(self.nodes):
            try:
                self.executor.remove_node(node)
                node.destroy_node()
            except Exception:  # noqa: BLE001 - best effort during teardown
                pass
        self.nodes.clear()
        if self.context.ok():
            self.context.try_shutdown()
        # The executor's shutdown wakes its wait, so the spin thread ends at once instead
        # of at the end of its spin_once timeout.
        self.executor.shutdown(timeout_sec=1.0)
        if self._thread is not None:
            self._thread.join(timeout=2.0)

    def __enter__(self) -> "InProcessGraph":
        return self

    def __exit__(self, *exc) -> None:
        self.shutdown()


def start_when_matched(graph: InProcessGraph, bridge, recorder=None, timeout_s: float = 60.0,
                       on_matched: Callable[[], None] | None = None) -> list[str]:
    """Start ``bridge`` (a ``SumoBridge`` made with ``start_paused``) once ``recorder``
    (if given) subscribed to every topic published in ``graph`` that it selects (but
    :data:`INFRASTRUCTURE_TOPICS`) and every endpoint in ``graph`` is matched (:meth:`InProcessGraph.wait_matched`): a wait for DDS
    discovery instead of a fixed start delay, so no peer misses the first step.

    After ``timeout_s`` the bridge starts anyway with a warning (the lockstep timeouts
    and message counts then show what was lost). ``on_matched`` is called just before
    the bridge is started (e.g. to take the message counts the run starts from). Returns
    what was still unmatched.
    """
    deadline = time.monotonic() + timeout_s
    if recorder is not None:
        wanted = {p.topic_name for node in list(graph.nodes) for p in list(node.publishers)
                  if recorder.selects(p.topic_name)} - INFRASTRUCTURE_TOPICS
        graph.spin_until(lambda: recorder.subscribed_topics >= wanted, timeout_s)
    left = graph.wait_matched(timeout_s=max(0.0, deadline - time.monotonic()))
    if recorder is not None:
        missing = wanted - recorder.subscribed_topics
        left += [f"{recorder.get_name()}: not subscribed to {t}" for t in sorted(missing)]
    if left:
        logging.getLogger(__name__).warning("starting the bridge with endpoints unmatched after %.0f s: %s",
                                            timeout_s, "; ".join(left))
    if on_matched is not None:
        on_matched()
    bridge.start()
    return left


def recorded_shortfall(graph: InProcessGraph, recorder, published_since: dict, recorded_since: dict) -> dict:
    """Per topic the recorder selects: messages published on the graph's counted
    publishers since ``published_since`` (:meth:`InProcessGraph.published_counts`) that
    the recorder has not yet recorded since ``recorded_since`` (its ``counts`` then);
    only topics with a shortfall."""
    published, recorded = graph.published_counts(), recorder.counts
    out = {}
    for topic, n in published.items():
        if not recorder.selects(topic) or topic in INFRASTRUCTURE_TOPICS:
            continue
        missing = (n - published_since.get(topic, 0)) - (recorded.get(topic, 0) - recorded_since.get(topic, 0))
        if missing > 0:
            out[topic] = missing
    return out


def wait_recorded(graph: InProcessGraph, recorder, published_since: dict, recorded_since: dict,
                  quiet_s: float = 0.2, timeout_s: float = 10.0) -> dict:
    """Wait (while the executor spins) until ``recorder`` has recorded every message the
    graph's counted publishers published since the given counts (:func:`recorded_shortfall`
    empty) and none was published for ``quiet_s``. The counts make sure nothing published
    is lost when the bag closes; the quiet time is for what is still to be published (a
    lockstep node's answer to the bridge's last step comes after the bridge finished, and
    the publishers cannot know it is coming). Returns the shortfall left after
    ``timeout_s`` (empty: complete)."""
    state = {"total": None, "since": time.monotonic()}

    def done() -> bool:
        total = sum(graph.published_counts().values())
        if total != state["total"]:
            state["total"], state["since"] = total, time.monotonic()
        if recorded_shortfall(graph, recorder, published_since, recorded_since):
            return False
        return time.monotonic() - state["since"] >= quiet_s

    graph.spin_until(done, timeout_s, poll_s=0.005)
    return recorded_shortfall(graph, recorder, published_since, recorded_since)
