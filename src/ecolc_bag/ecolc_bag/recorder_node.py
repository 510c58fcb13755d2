"""Recorder node: every topic (or a chosen set) into a rosbag2-compatible MCAP bag.

Run::

    record --output runs/demo/bag                           # all topics
    record -o runs/demo/bag --topics /v2v /spat /clock      # a chosen set
    record --ros-args --params-file config/record.yaml      # parameters from YAML
    ros2 run ecolc_bag record -o bag                        # native ROS 2 install

Parameters (all optional): ``output`` (bag directory; default
``./rosbag2_<date>-<time>``), ``topics`` (names or fnmatch patterns such as
``/ego/*``; empty = all), ``exclude`` (names or patterns), ``include_hidden`` (false),
``discovery_period_s`` (0.2), ``flush_period_s`` (1.0), ``chunk_size_bytes``
(262144), ``compression`` (zstd | lz4 | none), ``qos_depth`` (1000).

Behaviour:

- Topics are discovered every ``discovery_period_s`` with ``get_topic_names_and_types``
  and subscribed as soon as one publisher is known, with serialized (``raw=True``)
  subscriptions, so messages are stored byte for byte, never deserialized.
- QoS follows rosbag2: reliable if every publisher is reliable, otherwise best effort;
  transient local if every publisher is (latched messages are then recorded),
  otherwise volatile. The publishers' offered profiles are stored in the bag.
- Topics whose type cannot be imported, whose ``.msg`` definition cannot be found,
  or that carry several types are skipped with one warning (see ``skipped_topics``);
  payload bytes are never parsed, so a malformed message cannot stop the recorder.
- Times: ``log_time`` is the wall-clock (system, Unix epoch) receive time in ns, which
  is the ROS clock when ``use_sim_time`` is false. With ``use_sim_time`` the simulated
  clock is *not* used for log_time (it can pause, jump or run faster than real time in
  lockstep mode): log_time stays wall receive time, the payloads keep their sim-time
  header stamps, and recording ``/clock`` keeps the sim-time timeline in the bag.
  ``publish_time`` is the publisher's DDS source timestamp.
- SIGINT/SIGTERM (or ``destroy_node``) close the bag cleanly and print per-topic
  counts; a SIGKILL leaves the file readable up to its last flushed chunk (at most
  ``flush_period_s`` of data lost), see ``python -m ecolc_bag.recover``.
"""
from __future__ import annotations

import argparse
import sys
import threading
from functools import partial
from typing import Sequence

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden

from ecolc_common.cli import entry_point
from ecolc_common.node_util import run_until_signal

from .bag_writer import BagWriter, resolve_output
from .node_args import absolute_name, init_node, string_list, topic_selected
from .msgdefs import DefinitionNotFoundError
from .ros_types import import_message_type, profile_to_dict, request_qos_for_offers


class Recorder(Node):
    """Subscribe to the selected topics and write every message to an MCAP bag.

    ``output``, ``topics`` and ``exclude`` given here override the parameters of the
    same name; other keyword arguments (``context``, ``parameter_overrides`` ...) go to
    ``rclpy.node.Node``.
    """

    def __init__(self, *, output: str | None = None, topics: Sequence[str] | None = None,
                 exclude: Sequence[str] | None = None, node_name: str = "ecolc_recorder",
                 **node_kwargs):
        given = {"output": None if output is None else str(output),
                 "topics": None if topics is None else list(topics),
                 "exclude": None if exclude is None else list(exclude)}
        init_node(self, node_name, given, node_kwargs)

    def _setup(self) -> None:
        lists = ParameterDescriptor(dynamic_typing=True)
        self.declare_parameter("output", "")
        self.declare_parameter("topics", [], lists)
        self.declare_parameter("exclude", [], lists)
        self.declare_parameter("include_hidden", False)
        self.declare_parameter("discovery_period_s", 0.2)
        self.declare_parameter("flush_period_s", 1.0)
        self.declare_parameter("chunk_size_bytes", 256 * 1024)
        self.declare_parameter("compression", "zstd")
        self.declare_parameter("qos_depth", 1000)
        param = self.get_parameter
        self._include = [absolute_name(t) for t in string_list(param("topics").value)]
        self._exclude = [absolute_name(t) for t in string_list(param("exclude").value)]
        self._include_hidden = bool(param("include_hidden").value)
        self._qos_depth = int(param("qos_depth").value)
        self.bag = BagWriter(
            resolve_output(param("output").value),
            compression=str(param("compression").value),
            chunk_size_bytes=int(param("chunk_size_bytes").value),
            flush_period_s=float(param("flush_period_s").value))
        self._lock = threading.Lock()
        self._subscriptions_by_topic: dict[str, object] = {}
        self.skipped_topics: dict[str, str] = {}
        self._closed = False
        self.get_logger().info(
            f"recording {'all topics' if not self._include else self._include} "
            f"into {self.bag.bag_dir}")
        self._discover()
        # Steady-clock timers: with use_sim_time the node clock follows /clock, which
        # may stand still (no simulator yet) or race ahead (lockstep).
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._discovery_timer = self.create_timer(
            float(param("discovery_period_s").value), self._discover, clock=steady)
        flush_check_s = max(0.05, min(0.25, self.bag.flush_period_s / 2.0))
        self._flush_timer = self.create_timer(flush_check_s, self.bag.flush_if_due,
                                              clock=steady)

    # -------------------------------------------------------------- discovery
    @property
    def bag_dir(self):
        return self.bag.bag_dir

    def selects(self, topic: str) -> bool:
        """Whether ``topic`` passes this recorder's topic selection (``topics``/``exclude``)."""
        return topic_selected(topic, self._include, self._exclude)

    @property
    def subscribed_topics(self) -> set[str]:
        """Topics that have a recording subscription."""
        with self._lock:
            return set(self._subscriptions_by_topic)

    @property
    def counts(self) -> dict[str, int]:
        """Messages recorded per topic so far."""
        return self.bag.counts

    def _skip(self, topic: str, reason: str) -> None:
        self.skipped_topics[topic] = reason
        self.get_logger().warning(f"not recording {topic}: {reason}")

    def _discover(self) -> None:
        if self._closed:
            return
        try:
            names_and_types = self.get_topic_names_and_types()
        except Exception as exc:  # noqa: BLE001 - graph queries fail during shutdown
            self.get_logger().debug(f"topic discovery failed: {exc}")
            return
        for topic, types in names_and_types:
            try:
                self._consider(topic, list(types))
            except Exception as exc:  # noqa: BLE001 - one bad topic never stops recording
                self._skip(topic, f"unexpected error: {exc!r}")

    def _consider(self, topic: str, types: list[str]) -> None:
        if topic in self._subscriptions_by_topic or topic in self.skipped_topics:
            return
        if not topic_selected(topic, self._include, self._exclude):
            return
        if not self._include_hidden and topic_or_service_is_hidden(topic):
            return
        if len(types) != 1:
            self._skip(topic, f"it carries {len(types)} types {types}")
            return
        type_name = types[0]
        msg_class = import_message_type(type_name)
        if msg_class is None:
            self._skip(topic, f"type {type_name} cannot be imported")
            return
        publishers = self.get_publishers_info_by_topic(topic)
        if not publishers:
            return  # only subscribers so far: wait for a publisher to learn its QoS
        offered = [p.qos_profile for p in publishers]
        try:
            self.bag.add_topic(topic, type_name,
                               offered_qos_profiles=[profile_to_dict(q) for q in offered],
                               type_hash=str(publishers[0].topic_type_hash))
        except (ValueError, DefinitionNotFoundError) as exc:
            self._skip(topic, f"no usable definition for {type_name}: {exc}")
            return
        qos = request_qos_for_offers(offered, self._qos_depth)
        subscription = self.create_subscription(
            msg_class, topic, partial(self._on_message, topic), qos, raw=True)
        with self._lock:
            self._subscriptions_by_topic[topic] = subscription
        self.get_logger().info(f"recording {topic} [{type_name}] "
                               f"({qos.reliability.name.lower()}, "
                               f"{qos.durability.name.lower()})")

    def _on_message(self, topic: str, data: bytes, info) -> None:
        publish_ns = None
        if isinstance(info, dict):
            publish_ns = info.get("source_timestamp") or None
        self.bag.write(topic, data, publish_time_ns=publish_ns)

    # --------------------------------------------------------------- shutdown
    def close(self) -> dict[str, int]:
        """Stop recording and close the bag (idempotent); returns per-topic counts."""
        if not self._closed:
            self._closed = True
            for timer in (self._discovery_timer, self._flush_timer):
                timer.cancel()
            self.bag.close()
            self.get_logger().info(
                f"closed {self.bag.bag_dir}: {self.bag.message_count} messages")
        return self.bag.counts

    def destroy_node(self):
        self.close()
        return super().destroy_node()


def format_counts(bag_dir, counts: dict[str, int]) -> str:
    """The per-topic summary printed when the recorder stops."""
    lines = [f"recorded {sum(counts.values())} messages on {len(counts)} topics "
             f"into {bag_dir}"]
    width = max((len(t) for t in counts), default=0)
    lines += [f"  {topic:<{width}}  {count:>8d}" for topic, count in sorted(counts.items())]
    return "\n".join(lines)


def parse_args(argv: Sequence[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="record", description="Record topics to MCAP.")
    parser.add_argument("-o", "--output", help="bag directory to create")
    parser.add_argument("--topics", nargs="+", metavar="TOPIC",
                        help="topics or fnmatch patterns to record (default: all)")
    parser.add_argument("--exclude", nargs="+", metavar="TOPIC",
                        help="topics or patterns not to record")
    return parser.parse_args(argv)


@entry_point
def main(argv: Sequence[str] | None = None) -> int:
    """Executable: record until SIGINT/SIGTERM, then close the bag and print counts."""
    from rclpy.utilities import remove_ros_args

    argv = list(sys.argv if argv is None else argv)
    args = parse_args(remove_ros_args(argv)[1:])

    def spin(executor, node, running):
        while running():
            executor.spin_once(timeout_sec=0.1)

    def close(node):
        counts = node.close()
        print(format_counts(node.bag_dir, counts), flush=True)

    return run_until_signal(
        "record", argv, lambda: Recorder(output=args.output, topics=args.topics, exclude=args.exclude),
        spin, close)


if __name__ == "__main__":
    raise SystemExit(main())
