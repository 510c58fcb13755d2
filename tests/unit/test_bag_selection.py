"""Recorder/replay helpers without a ROS graph: topic selection, types, QoS adaptation."""
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from ecolc_bag import qos_yaml
from ecolc_bag.node_args import string_list, topic_selected
from ecolc_bag.ros_types import (import_message_type, offer_qos_for_recorded,
                                 profile_to_dict, request_qos_for_offers)


def test_topic_selection_names_patterns_and_excludes():
    assert topic_selected("/v2v", [], [])
    assert topic_selected("/v2v", ["v2v"], [])  # relative names are made absolute
    assert topic_selected("/ego/state", ["/ego/*"], [])
    assert not topic_selected("/spat", ["/ego/*"], [])
    assert not topic_selected("/rosout", [], ["/rosout"])
    assert not topic_selected("/ego/state", ["/ego/*"], ["/ego/state"])


def test_string_list_parameter_values():
    assert string_list(None) == [] and string_list(b"") == [] and string_list([]) == []
    assert string_list("/a") == ["/a"]
    assert string_list(["/a", " ", "/b"]) == ["/a", "/b"]


def test_import_message_type():
    from std_msgs.msg import String

    assert import_message_type("std_msgs/msg/String") is String
    assert import_message_type("std_msgs/String") is String
    assert import_message_type("nonexistent_msgs/msg/X") is None
    assert import_message_type("std_msgs/msg/NoSuchType") is None
    assert import_message_type("garbage") is None


def test_qos_adaptation_follows_rosbag2():
    reliable = QoSProfile(depth=10)
    best_effort = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    assert request_qos_for_offers([reliable], 50).reliability == ReliabilityPolicy.RELIABLE
    mixed = request_qos_for_offers([reliable, best_effort], 50)
    assert mixed.reliability == ReliabilityPolicy.BEST_EFFORT and mixed.depth == 50
    assert request_qos_for_offers([latched], 5).durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert request_qos_for_offers([latched, reliable], 5).durability == \
        DurabilityPolicy.VOLATILE
    recorded = [profile_to_dict(best_effort)]
    assert recorded[0]["reliability"] == "best_effort"
    assert offer_qos_for_recorded(recorded, 100).reliability == ReliabilityPolicy.BEST_EFFORT
    both = [profile_to_dict(reliable), profile_to_dict(best_effort)]
    assert offer_qos_for_recorded(both, 100).reliability == ReliabilityPolicy.RELIABLE
    latched_dict = profile_to_dict(latched)
    assert qos_yaml.load_profiles(qos_yaml.dump_profiles([latched_dict])) == [latched_dict]
    assert offer_qos_for_recorded([latched_dict], 1).durability == \
        DurabilityPolicy.TRANSIENT_LOCAL
