"""Run a lockstep node graph in one process with its messages handed over directly, not by DDS.

The evaluation runner's fast path (docs/evaluation_runner.md, "The loopback"): the same
node objects as :class:`~ecolc_system.graph.InProcessGraph` (built by
:func:`ecolc_system.run_graph.run_scenario` from the launch file, with the same
parameters), but no executor spins them. Each message a node publishes is serialized to
CDR exactly as ``publish`` does (:func:`rclpy.serialization.serialize_message`), queued,
and deserialized as an executor's ``take`` does: a subscriber sees the values the bytes
carry (float32 rounding, array types), as over DDS. One message object per delivery and
message type goes to every subscription of the topic: the nodes read their inputs and
never modify them (a callback that did would pass its change on to the next
subscriber). Topics nobody in the graph subscribes to (``/sim/ground_truth``,
``/diagnostics``) are not serialized at all; ``/rosout`` and ``/parameter_events`` stay
on DDS. A node must create its publishers and subscriptions in its constructor (they
are put on the loopback by :meth:`LoopbackGraph.add`); timers may come and go.

Order (why the results equal the DDS graph's): one FIFO queue. A node's callbacks run in
the order its messages were published, which is the order a lockstep step's messages
reach it over DDS (the bridge publishes clock, SPaT, ego state, V2V; each node gets the
step's answers it waits for only after their inputs). A lockstep graph (the bridge
waits for every answer of a step, ``wait_for_estimate``/``wait_for_prediction``) is
deterministic under every interleaving DDS may produce, and the queue gives one of them.

Timers: the bridge, the graph's driver (:meth:`LoopbackGraph.run_bridge`), is never
ticked by its timer. The vehicle nodes' timers on ROS time (``use_sim_time``: the
estimator's period) fire once ``/clock`` has made them due and the messages queued with
that ``/clock`` (the rest of the bridge's step) are delivered, as the single-threaded
executor takes them in the wait after those samples. Wall-clock one-shot timers (the
estimator's ego wait, the controller's prediction wait) and the bridge's lockstep
timeout are what happens when nothing else can: when the queue is empty and the bridge
still waits, the one due first fires at once instead of after its wall time, and the
time so skipped counts for every other wait (a wait started after it, a periodic timer's
next period). So the only difference from the DDS graph is time: no wait is ever slept.

No recorder (a bag needs DDS subscribers), no ``realtime`` clock mode, no callbacks with
message info: :class:`LoopbackError` says so at start.

rclpy is imported lazily (as in :mod:`ecolc_system.graph`).
"""
from __future__ import annotations

import math
import time
from collections import defaultdict, deque
from typing import Callable

from ecolc_system.graph import INFRASTRUCTURE_TOPICS, pick_domain_id

#: rclpy's TimeSource subscribes to it (``use_sim_time``); the bridge publishes it each step.
CLOCK_TOPIC = "/clock"


class LoopbackError(ValueError):
    """The graph cannot run on the loopback (a node or mode it does not support)."""


class _WallSkips:
    """Wall time the loopback skipped instead of waiting it through [ns], and what each
    wait has left after it: a wait's wall-clock time left minus what was skipped since it
    was first seen. (A periodic rcl timer keeps its schedule on the wall clock when it is
    fired early, so what was skipped since it was first seen applies to its later periods
    too.)"""

    def __init__(self):
        self.total_ns = 0.0
        self._since: dict = {}     # wait (timer, or the bridge's step) -> total_ns when first seen

    def left_ns(self, wait, wall_left_ns: float) -> float:
        return max(0.0, wall_left_ns - (self.total_ns - self._since.setdefault(wait, self.total_ns)))

    def skip(self, ns: float) -> None:
        self.total_ns += max(0.0, ns)


class LoopbackGraph:
    """Nodes in a private ``rclpy.Context``; their data topics served by an in-process queue.

    >>> with LoopbackGraph() as graph:
    ...     bridge = graph.add(SumoBridge, parameter_overrides=[...])   # start_paused
    ...     estimator = graph.add(EstimatorNode, ...)
    ...     graph.run_bridge(bridge, timeout_s=600.0)
    """

    def __init__(self, domain_id: int | None = None):
        import rclpy
        from rclpy.serialization import deserialize_message

        self._deserialize = deserialize_message     # bound once: called per delivered message
        # The nodes still need a context (parameters, clocks, graph queries); its DDS
        # participant carries only /rosout and /parameter_events.
        self.domain_id = pick_domain_id() if domain_id is None else int(domain_id)
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=self.domain_id)
        self.nodes: list = []
        self._subscribers: dict[str, list] = defaultdict(list)   # topic -> subscriptions, graph order
        self._queue: deque = deque()                              # (topic, CDR bytes)
        self.delivered: dict[str, int] = defaultdict(int)          # topic -> messages delivered
        self.n_delivered = 0

    # -- building --------------------------------------------------------------------
    def add(self, node_factory: Callable, *args, **kwargs):
        """Create a node with this graph's context, put it on the loopback, return it."""
        from rclpy.subscription import Subscription

        node = node_factory(*args, context=self.context, **kwargs)
        for sub in list(node.subscriptions):
            if sub.topic_name in INFRASTRUCTURE_TOPICS:
                continue
            if sub._callback_type is not Subscription.CallbackType.MessageOnly or sub.raw:
                raise LoopbackError(f"{node.get_name()}: subscription {sub.topic_name} takes message info "
                                    "or raw bytes, which the loopback does not provide")
            self._subscribers[sub.topic_name].append(sub)
        for pub in list(node.publishers):
            if pub.topic_name not in INFRASTRUCTURE_TOPICS:
                pub.publish = self._publisher(pub.topic_name)
        self.nodes.append(node)
        return node

    def _publisher(self, topic: str) -> Callable:
        from rclpy.serialization import serialize_message

        subscribers, queue = self._subscribers, self._queue

        def publish(msg) -> None:
            if subscribers.get(topic):     # looked up per message: every node is added before the run
                queue.append((topic, serialize_message(msg)))

        return publish

    # -- running ---------------------------------------------------------------------
    def deliver_next(self) -> str | None:
        """Hand the oldest queued message to every subscription of its topic (what their
        callbacks publish is queued behind the rest); returns its topic, None if the
        queue was empty."""
        if not self._queue:
            return None
        topic, data = self._queue.popleft()
        taken = {}      # msg_type -> the message, one deserialization per type
        for sub in self._subscribers[topic]:
            msg = taken.get(sub.msg_type)
            if msg is None:
                msg = taken[sub.msg_type] = self._deserialize(data, sub.msg_type)
            sub.callback(msg)
        self.delivered[topic] += 1
        self.n_delivered += 1
        return topic

    def deliver_all(self) -> int:
        """Deliver until the queue is empty; returns how many messages were delivered."""
        n = 0
        while self.deliver_next() is not None:
            n += 1
        return n

    def _timers(self, driver, steady: bool) -> list:
        from rclpy.clock import ClockType

        return [t for node in self.nodes if node is not driver for t in list(node.timers)
                if (t.clock.clock_type == ClockType.STEADY_TIME) == steady and not t.is_canceled()]

    @staticmethod
    def _fire(timer) -> None:
        with timer.handle:
            timer.handle.call_timer()
        timer.callback()

    def _fire_due_ros_timers(self, driver) -> bool:
        """Fire the vehicle nodes' ROS-time timers that ``/clock`` made due; True if any fired."""
        fired = False
        for timer in self._timers(driver, steady=False):
            if timer.is_ready():
                self._fire(timer)
                fired = True
        return fired

    def run_bridge(self, bridge, timeout_s: float = 3600.0) -> bool:
        """Run the lockstep graph driven by ``bridge`` (a ``SumoBridge`` made with
        ``start_paused`` in ``lockstep`` clock mode) until it wrote its summary; False if
        ``timeout_s`` of wall time passed first (the bridge is then interrupted).

        Wall time that nobody waits through is skipped: when the graph is quiet and the
        bridge waits, the wall-clock timer due first (of the vehicle nodes' and the
        bridge's own lockstep timeout) is due now, and the time skipped to it counts for
        every other wait (``_WallSkips``), so waits end in the order they would on a
        wall clock and a periodic wall-clock timer fires a bounded number of times."""
        if bridge.clock_mode != "lockstep":
            raise LoopbackError(f"the loopback runs lockstep graphs only, not clock_mode '{bridge.clock_mode}'")
        deadline = time.monotonic() + timeout_s
        skips = _WallSkips()
        bridge.start()
        bridge.poll()                         # starts SUMO
        timers_after = None    # delivery count after which the ROS-time timers /clock made due fire
        while bridge.summary is None:
            if time.monotonic() > deadline:
                bridge.interrupt()
                return False
            topic = self.deliver_next()
            if topic == CLOCK_TOPIC and timers_after is None:
                # as an executor: the timers made due by /clock run after the samples
                # that waited beside it (the rest of the bridge's step)
                timers_after = self.n_delivered + len(self._queue)
            if topic is not None and (timers_after is None or self.n_delivered < timers_after):
                continue
            timers_after = None
            if self._fire_due_ros_timers(bridge) or self._queue:
                continue
            if not bridge.awaiting:
                bridge.poll()                 # nothing to wait for: the next step
                continue
            # Quiet and the bridge waits: what would end the wait on a wall clock ends it now.
            bridge_left_ns = skips.left_ns(("bridge", bridge.steps), bridge.lockstep_wait_left_s() * 1e9)
            timers = [(skips.left_ns(t, t.time_until_next_call() or 0), t)
                      for t in self._timers(bridge, steady=True)]
            left_ns, timer = min(timers, key=lambda w: w[0], default=(math.inf, None))
            if timer is not None and left_ns <= bridge_left_ns:
                skips.skip(left_ns)
                self._fire(timer)
            else:
                skips.skip(bridge_left_ns)
                bridge.poll(wait_expired=True)
        return True

    # -- teardown --------------------------------------------------------------------
    def shutdown(self) -> None:
        """Destroy every node and shut the context down (idempotent)."""
        for node in list(self.nodes):
            try:
                node.destroy_node()
            except Exception:  # noqa: BLE001 - best effort during teardown
                pass
        self.nodes.clear()
        self._queue.clear()
        if self.context.ok():
            self.context.try_shutdown()

    def __enter__(self) -> "LoopbackGraph":
        return self

    def __exit__(self, *exc) -> None:
        self.shutdown()
