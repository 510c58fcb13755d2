"""Replay node: publish a bag's messages onto their topics with the recorded timing.

Run::

    replay runs/demo/bag                         # recorded timing
    replay runs/demo/bag --rate 2 --clock        # twice as fast, publish /clock
    replay runs/demo/bag --rate 0 --topics /v2v  # as fast as possible, one topic
    ros2 run ecolc_bag replay runs/demo/bag      # native ROS 2 install

Parameters: ``bag`` (directory or .mcap), ``rate`` (1.0; 0 = as fast as possible),
``topics`` (names or fnmatch patterns; empty = all), ``clock`` (false), ``clock_hz``
(40), ``start_paused`` (false; call :meth:`Replay.resume`), ``loop`` (false),
``start_delay_s`` (0.0; a fixed wait before the first message), ``wait_for_subscribers``
(0; playback starts once every replayed topic, and /clock if published, has at least
this many matched subscriptions: a wait for the DDS match instead of a guessed delay),
``qos_depth`` (1000).

Behaviour:

- Messages are published serialized (``Publisher.publish(bytes)``, i.e.
  ``publish_raw``): the recorded CDR bytes go out unchanged, nothing is deserialized.
  A publisher still needs the message class, so topics whose type cannot be imported
  are skipped with a warning.
- Timing: in a bag that records ``/clock`` (every ecolc run: the bridge's simulation
  time), each message is due at the simulation time of the latest ``/clock`` before it
  (:mod:`ecolc_bag.sim_time`), divided by ``rate``: ``--rate 4`` is four simulated
  seconds per wall second, whatever the recording's own pace (a lockstep run is
  recorded much faster than real time). A bag without ``/clock`` follows its
  recorded ``log_time`` deltas divided by ``rate``. From a background thread
  (monotonic wall clock); a message that is already late is sent at once, so the
  order is always the bag's order. Time spent paused is not counted.
- Publisher QoS follows rosbag2: the recorded reliability/durability when all
  recorded publishers agreed, else reliable + volatile.
- With ``clock`` the node publishes ``rosgraph_msgs/Clock``: in a bag with
  ``/clock``, the recorded simulation time, each time it changes and before the
  messages of that step (nothing in between: no time that was not recorded); in a
  bag without, the replayed log time, at ``clock_hz`` and before every message. A
  ``/clock`` topic in the bag is then not replayed itself. Without ``clock``, a
  recorded ``/clock`` is replayed like any topic (with ``--topics``, only if selected).
- ``done`` turns true once every message was published (never with ``loop``).
- The executable waits, once done, until every reliable subscriber acknowledged every
  message (``Publisher.wait_for_all_acked``, at most 10 s) before it exits, so that
  the tail of the bag is not lost with the node.
"""
from __future__ import annotations

import argparse
import sys
import threading
import time
from typing import Sequence

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ecolc_common.cli import entry_point
from ecolc_common.node_util import run_until_signal

from .bag_reader import BagReader
from .node_args import absolute_name, init_node, string_list, topic_selected
from .playback import PlaybackSchedule
from .ros_types import import_message_type, offer_qos_for_recorded
from .sim_time import CLOCK_TOPIC


class Replay(Node):
    """Publish the messages of a bag with their recorded timing.

    ``bag``, ``rate``, ``topics``, ``clock``, ``start_paused`` and ``loop`` given here
    override the parameters of the same name; other keyword arguments go to
    ``rclpy.node.Node``.
    """

    def __init__(self, *, bag: str | None = None, rate: float | None = None,
                 topics: Sequence[str] | None = None, clock: bool | None = None,
                 start_paused: bool | None = None, loop: bool | None = None,
                 node_name: str = "ecolc_replay", **node_kwargs):
        given = {"bag": None if bag is None else str(bag),
                 "rate": None if rate is None else float(rate),
                 "topics": None if topics is None else list(topics),
                 "clock": clock, "start_paused": start_paused, "loop": loop}
        init_node(self, node_name, given, node_kwargs)

    def _setup(self) -> None:
        self.declare_parameter("bag", "")
        self.declare_parameter("rate", 1.0)
        self.declare_parameter("topics", [], ParameterDescriptor(dynamic_typing=True))
        self.declare_parameter("clock", False)
        self.declare_parameter("clock_hz", 40.0)
        self.declare_parameter("start_paused", False)
        self.declare_parameter("loop", False)
        self.declare_parameter("start_delay_s", 0.0)
        self.declare_parameter("wait_for_subscribers", 0)
        self.declare_parameter("qos_depth", 1000)
        param = self.get_parameter
        bag_path = str(param("bag").value)
        if not bag_path:
            raise ValueError("replay: parameter 'bag' (the bag to play) is required")
        self.rate = float(param("rate").value)
        if self.rate < 0.0:
            raise ValueError(f"replay: rate must be >= 0 (0 = as fast as possible), "
                             f"got {self.rate}")
        self.publish_clock = bool(param("clock").value)
        self.clock_period_s = 1.0 / max(1e-3, float(param("clock_hz").value))
        self.loop = bool(param("loop").value)
        self._start_delay_s = max(0.0, float(param("start_delay_s").value))
        self._wait_for_subscribers = max(0, int(param("wait_for_subscribers").value))
        self.reader = BagReader(bag_path)
        info = self.reader.info()
        self.bag_info = info
        #: the bag records /clock (a run's simulation time): pace and --clock by it
        self.sim_clock = CLOCK_TOPIC in info.topics
        selected = [absolute_name(t) for t in string_list(param("topics").value)]
        depth = int(param("qos_depth").value)
        self._topic_publishers: dict[str, object] = {}
        self.skipped_topics: dict[str, str] = {}
        for name, topic in sorted(info.topics.items()):
            if not topic_selected(name, selected, []):
                continue
            if self.publish_clock and name == CLOCK_TOPIC:
                self.skipped_topics[name] = "replaced by the published clock"
                continue
            msg_class = import_message_type(topic.type)
            if msg_class is None:
                self.skipped_topics[name] = f"type {topic.type} cannot be imported"
                self.get_logger().warning(f"not replaying {name}: type {topic.type} "
                                          "cannot be imported")
                continue
            qos = offer_qos_for_recorded(topic.offered_qos_profiles, depth)
            self._topic_publishers[name] = self.create_publisher(msg_class, name, qos)
        self._clock_publisher = None
        if self.publish_clock:
            from rosgraph_msgs.msg import Clock

            self._clock_msg_class = Clock
            self._clock_publisher = self.create_publisher(
                Clock, CLOCK_TOPIC, QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                                               reliability=ReliabilityPolicy.RELIABLE,
                                               durability=DurabilityPolicy.VOLATILE))
        self._stop = threading.Event()
        self._running = threading.Event()
        if not bool(param("start_paused").value):
            self._running.set()
        self._done = threading.Event()
        self._count_lock = threading.Lock()
        self._counts: dict[str, int] = {name: 0 for name in self._topic_publishers}
        self.get_logger().info(
            f"replaying {info.message_count} messages of {len(self._topic_publishers)} topics "
            f"from {bag_path} at rate {self.rate:g}"
            + (" (bag was cut short: " + info.stop_reason + ")" if not info.complete else ""))
        self._thread = threading.Thread(target=self._play, name="ecolc-replay", daemon=True)
        self._thread.start()

    # ------------------------------------------------------------------ state
    @property
    def done(self) -> bool:
        """True once every selected message was published (never when looping)."""
        return self._done.is_set()

    @property
    def paused(self) -> bool:
        return not self._running.is_set()

    @property
    def topics(self) -> list[str]:
        """Topics this node publishes (excluding /clock)."""
        return sorted(self._topic_publishers)

    @property
    def counts(self) -> dict[str, int]:
        """Messages published per topic so far."""
        with self._count_lock:
            return dict(self._counts)

    def subscription_counts(self) -> dict[str, int]:
        """Matched subscriptions per replayed topic, and /clock (to wait for discovery)."""
        counts = {name: pub.get_subscription_count()
                  for name, pub in self._topic_publishers.items()}
        if self._clock_publisher is not None:
            counts[CLOCK_TOPIC] = self._clock_publisher.get_subscription_count()
        return counts

    def pause(self) -> None:
        self._running.clear()

    def resume(self) -> None:
        self._running.set()

    def wait_done(self, timeout_s: float | None = None) -> bool:
        return self._done.wait(timeout_s)

    # --------------------------------------------------------------- playback
    def _play(self) -> None:
        try:
            if self._start_delay_s and self._stop.wait(self._start_delay_s):
                return
            if not self._wait_matched():
                return
            while not self._stop.is_set():
                self._play_once()
                if not self.loop or self._stop.is_set():
                    break
            if not self._stop.is_set():
                self._done.set()
        except Exception as exc:  # noqa: BLE001 - keep the node alive, report
            if not self._stop.is_set():
                self.get_logger().error(f"replay stopped: {exc!r}")
                self._done.set()

    def _wait_matched(self) -> bool:
        """Block until every publisher has ``wait_for_subscribers`` matched
        subscriptions; False if stopped first."""
        n = self._wait_for_subscribers
        if n == 0:
            return True
        logged = False
        while not self._stop.is_set():
            missing = sorted(t for t, c in self.subscription_counts().items() if c < n)
            if not missing:
                return True
            if not logged:
                self.get_logger().info(f"waiting for {n} subscriber(s) on {', '.join(missing)}")
                logged = True
            self._stop.wait(0.02)
        return False

    def all_acked(self, timeout_s: float) -> bool:
        """Wait until every reliable subscriber acknowledged everything published
        (best-effort publishers count as acknowledged); False on timeout."""
        from rclpy.duration import Duration

        deadline = time.monotonic() + timeout_s
        pubs = list(self._topic_publishers.values())
        if self._clock_publisher is not None:
            pubs.append(self._clock_publisher)
        for pub in pubs:
            left_s = max(0.0, deadline - time.monotonic())
            if not pub.wait_for_all_acked(Duration(nanoseconds=int(left_s * 1e9))):
                return False
        return True

    def _wait_running(self) -> float:
        """Block while paused; returns the paused time [s]."""
        if self._running.is_set():
            return 0.0
        t0 = time.monotonic()
        while not self._running.wait(0.05):
            if self._stop.is_set():
                break
        return time.monotonic() - t0

    def _play_once(self) -> None:
        wanted = set(self._topic_publishers)
        clock = self._clock_publisher is not None
        schedule = PlaybackSchedule(self.rate, self.sim_clock, self.clock_period_s)
        for msg in self.reader.messages(topics=schedule.topics_to_read(wanted, self.sim_clock)):
            if self._stop.is_set():
                return
            moved = schedule.arrive(msg.topic, msg.data)
            paused_s = self._wait_running()
            schedule.begin(msg.log_time_ns, time.monotonic(), paused_s)
            due_s = schedule.due_s(msg.log_time_ns)
            while due_s is not None and not self._stop.is_set():
                now_s = time.monotonic()
                if now_s >= due_s:
                    break
                stamp_ns = schedule.log_clock_due(now_s, msg.log_time_ns) if clock else None
                if stamp_ns is not None:
                    self._send_clock(stamp_ns)
                self._stop.wait(schedule.wait_s(due_s, now_s, clock))
                paused_s = self._wait_running()
                schedule.paused(paused_s)
                due_s += paused_s
            if self._stop.is_set():
                return
            stamp_ns = schedule.clock_for_message(msg.log_time_ns, moved) if clock else None
            if stamp_ns is not None:
                self._send_clock(stamp_ns)
                if not self.sim_clock:
                    schedule.log_clock_sent(time.monotonic())
            if msg.topic not in wanted:
                continue
            self._topic_publishers[msg.topic].publish(msg.data)
            with self._count_lock:
                self._counts[msg.topic] += 1

    def _send_clock(self, stamp_ns: int) -> None:
        clock = self._clock_msg_class()
        clock.clock.sec, clock.clock.nanosec = divmod(int(stamp_ns), 1_000_000_000)
        self._clock_publisher.publish(clock)

    # --------------------------------------------------------------- shutdown
    def stop(self) -> None:
        """Stop playback and wait for the playback thread (idempotent)."""
        self._stop.set()
        self._running.set()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout=5.0)

    def destroy_node(self):
        self.stop()
        return super().destroy_node()


def parse_args(argv: Sequence[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="replay", description="Replay an MCAP bag.")
    parser.add_argument("bag", help="bag directory or .mcap file")
    parser.add_argument("-r", "--rate", type=float,
                        help="playback rate factor (default 1; 0 = as fast as possible)")
    parser.add_argument("--topics", nargs="+", metavar="TOPIC",
                        help="topics or fnmatch patterns to replay (default: all)")
    parser.add_argument("--clock", action="store_true",
                        help="publish /clock from the recorded time")
    parser.add_argument("--loop", action="store_true", help="replay again and again")
    parser.add_argument("--delay", type=float, metavar="S",
                        help="wait S seconds before the first message")
    parser.add_argument("--wait-for-subscribers", type=int, metavar="N",
                        help="start once every replayed topic has N matched subscribers")
    return parser.parse_args(argv)


@entry_point
def main(argv: Sequence[str] | None = None) -> int:
    """Executable: replay until the bag is done or SIGINT/SIGTERM, print counts."""
    from rclpy.utilities import remove_ros_args

    argv = list(sys.argv if argv is None else argv)
    args = parse_args(remove_ros_args(argv)[1:])

    def make_node():
        overrides = []
        if args.delay is not None:
            overrides.append(Parameter("start_delay_s", value=float(args.delay)))
        if args.wait_for_subscribers is not None:
            overrides.append(Parameter("wait_for_subscribers", value=int(args.wait_for_subscribers)))
        return Replay(bag=args.bag, rate=args.rate, topics=args.topics,
                      clock=True if args.clock else None, loop=True if args.loop else None,
                      parameter_overrides=overrides)

    def spin(executor, node, running):
        while running() and not node.done:
            executor.spin_once(timeout_sec=0.1)
        if running() and not node.all_acked(10.0):  # reliable readers have the tail
            node.get_logger().warning("not every subscriber acknowledged the last messages")

    def close(node):
        node.stop()
        counts = node.counts
        print(f"replayed {sum(counts.values())} messages", flush=True)
        for topic, count in sorted(counts.items()):
            print(f"  {topic}  {count}", flush=True)

    return run_until_signal("replay", argv, make_node, spin, close)


if __name__ == "__main__":
    raise SystemExit(main())
