"""Recorder and replay over DDS: round trip, independent readers, SIGKILL, CLI, timing.

Every test runs on the isolated domain of the ``ros_graph`` fixture; the subprocess
tests give their child the same domain through ROS_DOMAIN_ID.
"""
import dataclasses
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.serialization import serialize_message

from ecolc_bag.bag_reader import BagReader
from ecolc_bag.recorder_node import Recorder
from ecolc_bag.recover import recover
from ecolc_bag.replay_node import Replay

pytestmark = pytest.mark.dds

DEEP_QOS = QoSProfile(depth=1000)


# ----------------------------------------------------------------- messages
def make_v2v(i):
    from ecolc_msgs.msg import V2VArray, V2VReport

    msg = V2VArray()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 100 + i, 500_000_000
    msg.header.frame_id = "corridor"
    msg.reports = [
        V2VReport(vehicle_id=f"cv{i}_{k}", lane=k % 2, position_m=150.0 + 7.5 * k + i,
                  speed_mps=13.0 - 0.1 * k, accel_mps2=-0.25 * k, has_leader=bool(k % 2),
                  gap_m=12.0 if k % 2 else math.nan,
                  leader_speed_mps=12.5 if k % 2 else math.nan)
        for k in range(i % 5)
    ]
    for k, report in enumerate(msg.reports):
        report.stamp.sec, report.stamp.nanosec = 100 + i, 1000 * k
    return msg


def make_spat(i):
    from ecolc_msgs.msg import MovementState, PhaseInterval, SPaT

    msg = SPaT(intersection_id="tl0", stop_line_position_m=500.0,
               distance_to_stop_line_m=350.0 - i)
    msg.header.stamp.sec = 100 + i
    for group in range(2):
        state = MovementState(signal_group=group, event_state=3 + 3 * group,
                              min_end_time_s=110.0 + i, max_end_time_s=112.0 + i,
                              likely_end_time_s=111.0 + i)
        state.upcoming = [PhaseInterval(event_state=(6, 8, 3)[k % 3],
                                        start_time_s=100.0 + 20.0 * k,
                                        end_time_s=120.0 + 20.0 * k) for k in range(4)]
        msg.movements.append(state)
    return msg


def make_prediction(i):
    from ecolc_msgs.msg import LaneChangeEvent, TrafficPrediction

    n_steps, n_lanes, n_cells = 21, 2, 60
    size = n_steps * n_lanes * n_cells
    rng = np.random.default_rng(i)
    msg = TrafficPrediction(dt_s=0.5, n_steps=n_steps, n_lanes=n_lanes, n_cells=n_cells,
                            cell_length_m=15.0, origin_m=0.0,
                            lane_change_model_enabled=bool(i % 2))
    msg.header.stamp.sec = 100 + i
    msg.density_veh_per_m = rng.uniform(0.0, 0.13, size).tolist()
    msg.speed_mps = rng.uniform(0.0, 15.0, size).tolist()
    msg.speed_mps[i % size] = math.nan
    msg.lane_changes = [LaneChangeEvent(time_s=104.0 + k, position_m=300.0 + k, from_lane=0,
                                        to_lane=1, speed_mps=9.0, vehicle_id=f"v{k}" * k,
                                        in_front_of_ego=k == 1) for k in range(3)]
    traj = msg.preceding
    traj.time_s = [100.0 + 0.5 * k for k in range(20)]
    traj.position_m = [310.0 + 6.0 * k for k in range(20)]
    traj.speed_mps = [12.0] * 20
    traj.sigma_m = [0.1 * k for k in range(20)]
    traj.source = [1] * 10 + [2] * 10
    return msg


def make_string(i):
    from std_msgs.msg import String

    return String(data=f"message {i} \u00e9\u00e8")


TOPICS = {
    "/v2v": ("ecolc_msgs/msg/V2VArray", make_v2v),
    "/spat": ("ecolc_msgs/msg/SPaT", make_spat),
    "/traffic/prediction": ("ecolc_msgs/msg/TrafficPrediction", make_prediction),
    "/chatter": ("std_msgs/msg/String", make_string),
}


def message_stream(n):
    """``n`` (topic, message) pairs over all TOPICS, predictions rarer (they are big)."""
    out = []
    for i in range(n):
        topic = "/traffic/prediction" if i % 10 == 9 else ("/v2v", "/spat", "/chatter")[i % 3]
        out.append((topic, TOPICS[topic][1](i)))
    return out


# -------------------------------------------------------------- comparison
def plain(value):
    """rclpy / rosbags / mcap_ros2 message objects -> nested dicts and lists."""
    if hasattr(value, "get_fields_and_field_types"):
        return {k: plain(getattr(value, k)) for k in value.get_fields_and_field_types()}
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: plain(getattr(value, f.name)) for f in dataclasses.fields(value)
                if not f.name.startswith("__")}
    if hasattr(value, "__slots__") and not isinstance(value, (str, bytes)):
        return {k: plain(getattr(value, k)) for k in value.__slots__ if not k.startswith("__")}
    if isinstance(value, (bytes, bytearray)):
        return list(value)
    if isinstance(value, np.ndarray):
        return [plain(v) for v in value.tolist()]
    if isinstance(value, (list, tuple)) or type(value).__name__ == "array":
        return [plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def same(a, b, path="msg"):
    """Assert that ``b`` has every field of the reference ``a`` with an equal value.

    NaN equals NaN; extra entries of ``b`` (a decoder's constants) are ignored.
    """
    if isinstance(a, dict):
        assert isinstance(b, dict) and set(a) <= set(b), f"{path}: fields {a.keys()} {b}"
        for key in a:
            same(a[key], b[key], f"{path}.{key}")
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), f"{path}: lengths differ"
        for k, (x, y) in enumerate(zip(a, b)):
            same(x, y, f"{path}[{k}]")
    elif isinstance(a, float) or isinstance(b, float):
        assert (math.isnan(a) and math.isnan(b)) or a == b, f"{path}: {a} != {b}"
    else:
        assert a == b, f"{path}: {a!r} != {b!r}"


# ------------------------------------------------------------------ helpers
def start_source(ros_graph, name="bag_test_source"):
    node = ros_graph.add(Node, name)
    pubs = {}
    for topic, (_type_name, factory) in TOPICS.items():
        pubs[topic] = node.create_publisher(type(factory(0)), topic, DEEP_QOS)
    return node, pubs


def wait_connected(ros_graph, recorder, pubs, timeout_s=15.0):
    ok = ros_graph.spin_until(
        lambda: recorder.subscribed_topics >= set(pubs)
        and all(p.get_subscription_count() >= 1 for p in pubs.values()), timeout_s)
    assert ok, f"recorder subscribed only to {recorder.subscribed_topics}"


def publish_all(pubs, stream):
    """Publish the stream; returns the messages sent per topic, as plain values.

    Serialized bytes are not a valid reference: ``serialize_message`` leaves CDR
    alignment padding uninitialized while the DDS path zeroes it, so equal messages
    can differ in padding bytes. Payloads are compared by value (deserialized) against
    what was sent, and byte for byte between bags.
    """
    sent = {topic: [] for topic in pubs}
    for k, (topic, msg) in enumerate(stream):
        pubs[topic].publish(msg)
        sent[topic].append(plain(msg))
        if k % 25 == 24:
            time.sleep(0.01)  # let the executor threads drain (2 shared cores)
    return sent


def recorded_by_topic(bag_dir):
    out = {}
    for msg in BagReader(bag_dir).messages():
        out.setdefault(msg.topic, []).append(msg.data)
    return out


def decoded_by_topic(bag_dir):
    """A bag's messages per topic, deserialized with rclpy, as plain values."""
    from rclpy.serialization import deserialize_message

    classes = {topic: type(factory(0)) for topic, (_t, factory) in TOPICS.items()}
    return {topic: [plain(deserialize_message(d, classes[topic])) for d in data]
            for topic, data in recorded_by_topic(bag_dir).items()}


def record_stream(ros_graph, bag_dir, n):
    source, pubs = start_source(ros_graph)
    recorder = ros_graph.add(Recorder, output=str(bag_dir), topics=list(TOPICS))
    wait_connected(ros_graph, recorder, pubs)
    stream = message_stream(n)
    sent = publish_all(pubs, stream)
    expected = {t: len(v) for t, v in sent.items()}
    assert ros_graph.spin_until(lambda: recorder.counts == expected, 20.0), \
        f"recorded {recorder.counts}, sent {expected}"
    ros_graph.remove(recorder)  # destroy_node closes the bag
    ros_graph.remove(source)
    return stream, sent


def recorded_strings(bag_dir):
    """The std_msgs/String values of a (possibly still open) bag."""
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import String

    try:
        return [deserialize_message(m.data, String).data for m in BagReader(bag_dir).messages()]
    except (OSError, ValueError):
        return []


def child_env(ros_graph):
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(ros_graph.domain_id)
    env["PYTHONUNBUFFERED"] = "1"
    return env


# -------------------------------------------------------------------- tests
def test_record_replay_round_trip_reproduces_every_payload_in_order(ros_graph, tmp_path):
    stream, sent = record_stream(ros_graph, tmp_path / "first", 300)
    same(decoded_by_topic(tmp_path / "first"), sent)  # every value, per-topic order
    log_times = [m.log_time_ns for m in BagReader(tmp_path / "first").messages()]
    assert log_times == sorted(log_times)

    second = ros_graph.add(Recorder, output=str(tmp_path / "second"), topics=list(TOPICS))
    replay = ros_graph.add(Replay, bag=str(tmp_path / "first"), rate=0.0, start_paused=True)
    assert replay.topics == sorted(TOPICS)
    assert ros_graph.spin_until(
        lambda: second.subscribed_topics >= set(TOPICS)
        and all(n >= 1 for n in replay.subscription_counts().values()), 15.0)
    replay.resume()
    expected = {t: len(v) for t, v in sent.items()}
    assert ros_graph.spin_until(lambda: replay.done and second.counts == expected, 20.0), \
        f"replayed {replay.counts}, re-recorded {second.counts}, expected {expected}"
    ros_graph.remove(replay)
    ros_graph.remove(second)
    assert recorded_by_topic(tmp_path / "second") == recorded_by_topic(tmp_path / "first")


def test_bag_is_read_back_by_independent_readers(ros_graph, tmp_path):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    bag_dir = tmp_path / "bag"
    stream, expected = record_stream(ros_graph, bag_dir, 40)

    # rosbags: rosbag2 directory (metadata.yaml + .mcap), types from the bag's definitions
    typestore = get_typestore(Stores.EMPTY)
    got = {}
    with Reader(bag_dir) as reader:
        assert reader.message_count == len(stream)
        assert {c.topic: c.msgtype for c in reader.connections} == \
            {t: spec[0] for t, spec in TOPICS.items()}
        for connection in reader.connections:
            typestore.register(get_types_from_msg(connection.msgdef.data, connection.msgtype))
        for connection, _stamp, raw in reader.messages():
            got.setdefault(connection.topic, []).append(
                plain(typestore.deserialize_cdr(raw, connection.msgtype)))
    for topic in TOPICS:
        for want, have in zip(expected[topic], got[topic], strict=True):
            same(want, have, topic)

    # rosbags AnyReader also checks the recorded RIHS01 type hashes against the definitions
    with AnyReader([Path(bag_dir)]) as reader:
        assert sum(1 for _ in reader.messages()) == len(stream)

    # mcap + mcap_ros2's decoder on the .mcap file alone
    got = {}
    with open(bag_dir / "bag_0.mcap", "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        for schema, channel, _message, ros_msg in reader.iter_decoded_messages():
            assert schema.encoding == "ros2msg" and channel.message_encoding == "cdr"
            got.setdefault(channel.topic, []).append(plain(ros_msg))
    for topic in TOPICS:
        for want, have in zip(expected[topic], got[topic], strict=True):
            same(want, have, topic)


def test_sigkilled_recorder_leaves_a_readable_bag_that_recover_completes(ros_graph, tmp_path):
    from mcap.reader import NonSeekingReader
    from rosbags.rosbag2 import Reader
    from std_msgs.msg import String

    bag_dir = tmp_path / "killed"
    child = subprocess.Popen(
        [sys.executable, "-m", "ecolc_bag.recorder_node", "--output", str(bag_dir),
         "--topics", "/kill_test", "--ros-args", "-p", "flush_period_s:=0.2"],
        env=child_env(ros_graph), stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        node = ros_graph.add(Node, "kill_test_source")
        pub = node.create_publisher(String, "/kill_test", DEEP_QOS)
        published = []

        def tick():
            published.append(len(published))
            pub.publish(String(data=str(published[-1])))

        node.create_timer(0.01, tick)

        def readable():
            try:
                return BagReader(bag_dir).info().message_count >= 60
            except (OSError, ValueError):
                return False

        assert ros_graph.spin_until(readable, 30.0), "recorder child recorded nothing"
        time.sleep(0.3)
        n_published_at_kill = len(published)
        child.send_signal(signal.SIGKILL)
        child.wait(timeout=10)
    finally:
        if child.poll() is None:
            child.kill()
        child.wait(timeout=10)
    assert not (bag_dir / "metadata.yaml").exists()
    info = BagReader(bag_dir).info()
    assert not info.complete
    values = [int(m.data[8:].split(b"\x00")[0]) for m in BagReader(bag_dir).messages()]
    assert values == list(range(values[0], values[0] + len(values))), "gap in the chunks"
    # lost at the end: ~flush_period (0.2 s = 20 messages) plus generous scheduling slack
    assert values[-1] >= n_published_at_kill - 300

    seen = 0
    with open(bag_dir / "killed_0.mcap", "rb") as stream:  # a streaming MCAP reader
        try:
            for _schema, channel, _msg in NonSeekingReader(stream).iter_messages(
                    log_time_order=False):
                assert channel.topic == "/kill_test"
                seen += 1
        except Exception:  # noqa: BLE001 - no footer: the stream ends abruptly
            pass
    assert seen == len(values)

    report = recover(bag_dir)
    assert report.message_count == len(values)
    with Reader(bag_dir) as reader:
        assert reader.message_count == len(values)
        assert [raw for _c, _t, raw in reader.messages()] == \
            [m.data for m in BagReader(bag_dir).messages()]


def test_cli_record_stops_cleanly_on_sigterm_and_replay_cli_publishes(ros_graph, tmp_path):
    from std_msgs.msg import String

    bag_dir = tmp_path / "cli"
    env = child_env(ros_graph)
    recorder = subprocess.Popen(
        [sys.executable, "-m", "ecolc_bag.recorder_node", "-o", str(bag_dir),
         "--topics", "/cli_test", "--ros-args", "-p", "flush_period_s:=0.1"],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    node = ros_graph.add(Node, "cli_test_node")
    pub = node.create_publisher(String, "/cli_test", DEEP_QOS)

    def warmed_up():  # end-to-end check that the child records, not just discovery
        pub.publish(String(data="warm-up"))
        try:
            return BagReader(bag_dir).info().message_count > 0
        except (OSError, ValueError):
            return False

    try:
        assert ros_graph.spin_until(warmed_up, 30.0, poll_s=0.05), "child recorded nothing"
        for i in range(30):
            pub.publish(String(data=f"cli {i}"))
            time.sleep(0.002)
        assert ros_graph.spin_until(lambda: recorded_strings(bag_dir)[-1:] == ["cli 29"], 30.0), \
            recorded_strings(bag_dir)[-3:]
        recorder.send_signal(signal.SIGTERM)
        out, _ = recorder.communicate(timeout=15)
    finally:
        if recorder.poll() is None:
            recorder.kill()
            recorder.communicate()
    assert recorder.returncode == 0, out
    info = BagReader(bag_dir).info()
    assert (bag_dir / "metadata.yaml").is_file() and info.complete
    assert f"recorded {info.message_count} messages" in out and "/cli_test" in out, out
    recorded = recorded_strings(bag_dir)
    assert recorded[-30:] == [f"cli {i}" for i in range(30)], recorded

    received = []
    node.create_subscription(String, "/cli_test", lambda m: received.append(m.data), DEEP_QOS)
    # The child starts once its publisher has matched our subscription (not after a
    # guessed delay: discovery between processes can take seconds under load) and
    # exits once we acknowledged every message.
    replay = subprocess.run(
        [sys.executable, "-m", "ecolc_bag.replay_node", str(bag_dir), "--rate", "0",
         "--wait-for-subscribers", "1"], env=env, capture_output=True, text=True, timeout=120)
    assert replay.returncode == 0, replay.stdout + replay.stderr
    assert f"replayed {len(recorded)} messages" in replay.stdout, replay.stdout
    assert "acknowledged" not in replay.stdout + replay.stderr, replay.stdout + replay.stderr
    assert ros_graph.spin_until(lambda: len(received) >= len(recorded), 30.0), received
    assert received == recorded


def test_replay_rate_and_clock(ros_graph, tmp_path):
    """Order, content and clock of a replay at rate 8 and 0. Of the timing only the lower
    bound is checked (a replay at rate 8 never takes less than span / 8, whatever the
    load); how fast it is goes in ``bench/bench_replay.py``."""
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String

    from ecolc_bag.bag_writer import BagWriter

    t0_ns, span_ns = 1_000_000_000_000, 4_000_000_000
    with BagWriter(tmp_path / "timed") as bag:
        bag.add_topic("/timed", "std_msgs/msg/String")
        for k in range(11):  # 4.0 s of recorded time
            bag.write("/timed", serialize_message(String(data=str(k))),
                      log_time_ns=t0_ns + k * span_ns // 10)
    node = ros_graph.add(Node, "rate_test_node")
    received, clocks = [], []
    node.create_subscription(String, "/timed", lambda m: received.append(m.data), DEEP_QOS)
    node.create_subscription(
        Clock, "/clock",
        lambda m: clocks.append(m.clock.sec * 1_000_000_000 + m.clock.nanosec), DEEP_QOS)

    def play(rate, clock):
        received.clear()
        clocks.clear()
        replay = ros_graph.add(Replay, bag=str(tmp_path / "timed"), rate=rate, clock=clock,
                               start_paused=True)
        assert ros_graph.spin_until(
            lambda: all(n >= 1 for n in replay.subscription_counts().values()), 10.0)
        assert ("/clock" in replay.subscription_counts()) == clock
        assert replay.paused and not replay.done
        t_resume = time.monotonic()
        replay.resume()
        assert replay.wait_done(60.0)
        took_s = time.monotonic() - t_resume
        assert ros_graph.spin_until(lambda: len(received) == 11, 30.0)
        assert received == [str(k) for k in range(11)]
        if clock:
            assert ros_graph.spin_until(lambda: clocks[-1:] == [t0_ns + span_ns], 30.0)
        ros_graph.remove(replay)
        return took_s

    took_s = play(8.0, clock=True)  # 4 s at rate 8: 0.5 s
    assert took_s >= 0.5, f"rate 8 of 4.0 s took {took_s:.3f} s"
    assert clocks == sorted(clocks) and clocks[0] >= t0_ns
    assert len(clocks) > 11  # also published between messages (clock_hz)
    play(0.0, clock=False)  # as fast as possible
    assert clocks == []


def test_replay_of_a_run_follows_its_simulation_time(ros_graph, tmp_path):
    """A bag that records /clock (a run) is replayed in simulated time: ``--clock``
    publishes exactly the recorded simulation times, each before its step's messages,
    and ``rate`` counts simulated seconds (a lockstep run recorded 4.5 simulated
    seconds in 9 ms of log time; at rate 10 the replay takes at least 0.45 s)."""
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String

    from ecolc_bag.bag_writer import BagWriter

    log0_ns, sim0_ns = 1_800_000_000_000_000_000, 100_000_000_000
    sim_ns = [sim0_ns + k * 500_000_000 for k in range(10)]
    with BagWriter(tmp_path / "run") as bag:
        bag.add_topic("/clock", "rosgraph_msgs/msg/Clock")
        bag.add_topic("/step", "std_msgs/msg/String")
        for k, t in enumerate(sim_ns):
            clock = Clock()
            clock.clock.sec, clock.clock.nanosec = divmod(t, 1_000_000_000)
            bag.write("/clock", serialize_message(clock), log_time_ns=log0_ns + k * 1_000_000)
            bag.write("/step", serialize_message(String(data=str(k))), log_time_ns=log0_ns + k * 1_000_000 + 10)
    node = ros_graph.add(Node, "sim_time_test_node")
    events = []
    node.create_subscription(String, "/step", lambda m: events.append(("step", m.data)), DEEP_QOS)
    node.create_subscription(
        Clock, "/clock", lambda m: events.append(("clock", m.clock.sec * 1_000_000_000 + m.clock.nanosec)), DEEP_QOS)
    replay = ros_graph.add(Replay, bag=str(tmp_path / "run"), rate=10.0, clock=True, start_paused=True)
    assert replay.sim_clock
    assert ros_graph.spin_until(lambda: all(n >= 1 for n in replay.subscription_counts().values()), 10.0)
    t_resume = time.monotonic()
    replay.resume()
    assert replay.wait_done(60.0)
    took_s = time.monotonic() - t_resume
    assert ros_graph.spin_until(lambda: len(events) == 20, 30.0), events
    assert took_s >= 0.45, f"4.5 simulated s at rate 10 took {took_s:.3f} s"
    assert [t for kind, t in events if kind == "clock"] == sim_ns          # the recorded sim times, no others
    assert [d for kind, d in events if kind == "step"] == [str(k) for k in range(10)]
    ros_graph.remove(replay)


def test_unknown_types_and_malformed_payloads_do_not_stop_the_recorder(ros_graph, tmp_path):
    from std_msgs.msg import String
    from std_srvs.srv import Empty_Event

    source = ros_graph.add(Node, "bad_source")
    good = source.create_publisher(String, "/good", DEEP_QOS)
    garbage = source.create_publisher(String, "/garbage", DEEP_QOS)
    no_definition = source.create_publisher(Empty_Event, "/no_definition", DEEP_QOS)
    recorder = ros_graph.add(Recorder, output=str(tmp_path / "bag"),
                             topics=["/good", "/garbage", "/no_definition", "/fake/*"])
    real = recorder.get_topic_names_and_types
    recorder.get_topic_names_and_types = lambda: real() + [
        ("/fake/unknown_pkg", ["nonexistent_msgs/msg/Nothing"]),
        ("/fake/not_a_type", ["this is not a type"]),
        ("/fake/two_types", ["std_msgs/msg/String", "std_msgs/msg/Bool"]),
    ]
    assert ros_graph.spin_until(
        lambda: {"/good", "/garbage"} <= recorder.subscribed_topics
        and {"/no_definition", "/fake/unknown_pkg", "/fake/not_a_type", "/fake/two_types"}
        <= set(recorder.skipped_topics)
        and good.get_subscription_count() >= 1 and garbage.get_subscription_count() >= 1,
        15.0), recorder.skipped_topics
    junk = [b"\x00\x01\x00\x00\xff\xff\xff\x7fjunk", b"\x00\x01\x00\x00", b"\xde\xad\xbe\xef" * 9]
    for payload in junk:
        garbage.publish(payload)  # serialized publish of bytes that are no valid String
    no_definition.publish(Empty_Event())
    for i in range(5):
        good.publish(String(data=f"ok {i}"))
    assert ros_graph.spin_until(lambda: recorder.counts.get("/good") == 5
                                and recorder.counts.get("/garbage") == 3, 10.0)
    ros_graph.remove(recorder)
    recorded = recorded_by_topic(tmp_path / "bag")
    assert recorded["/garbage"] == junk
    assert set(recorded) == {"/good", "/garbage"}
