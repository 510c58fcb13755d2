"""ecolc_bag.msgdefs: rosbag2-style concatenated definitions decode with mcap_ros2/rosbags."""
import pytest

from ecolc_bag.msgdefs import (DELIMITER, DefinitionNotFoundError, full_definition,
                               msg_dependencies, split_type_name)


def test_split_type_name_forms():
    assert split_type_name("ecolc_msgs/msg/V2VArray") == ("ecolc_msgs", "msg", "V2VArray")
    assert split_type_name("std_msgs/Header") == ("std_msgs", "msg", "Header")
    for bad in ("V2VArray", "a/b/c/d", "pkg/msg/", "1pkg/msg/X", ""):
        with pytest.raises(ValueError):
            split_type_name(bad)


def test_dependencies_ignore_comments_constants_and_bounds():
    text = ("# comment: std_msgs/Fake x\n"
            "uint8 MODE = 1   # constant\n"
            "std_msgs/Header header\n"
            "Local[] many\n"
            "Local[<=3] few\n"
            "string<=10 short_name\n"
            "builtin_interfaces/Time[2] pair\n")
    assert msg_dependencies(text, "pkg") == ["builtin_interfaces/Time", "pkg/Local",
                                             "std_msgs/Header"]


def test_v2varray_definition_has_every_nested_type_once():
    definition = full_definition("ecolc_msgs/msg/V2VArray")
    assert definition.encoding == "ros2msg"
    blocks = definition.text.split("\n" + DELIMITER + "\n")
    names = [b.splitlines()[0] for b in blocks[1:]]
    assert sorted(names) == ["MSG: builtin_interfaces/Time", "MSG: ecolc_msgs/V2VReport",
                             "MSG: std_msgs/Header"]
    assert "V2VReport[] reports" in blocks[0]


@pytest.mark.parametrize("type_name", [
    "ecolc_msgs/msg/V2VArray", "ecolc_msgs/msg/SPaT", "ecolc_msgs/msg/TrafficPrediction",
    "ecolc_msgs/msg/GroundTruth", "ecolc_msgs/msg/AccelCommand", "std_msgs/msg/String",
    "rosgraph_msgs/msg/Clock", "diagnostic_msgs/msg/DiagnosticArray",
    "rcl_interfaces/msg/Log", "builtin_interfaces/msg/Duration",
])
def test_definitions_parse_with_independent_decoders(type_name):
    from mcap_ros2._dynamic import generate_dynamic
    from rosbags.typesys import get_types_from_msg

    definition = full_definition(type_name)
    decoders = generate_dynamic(type_name, definition.text)
    assert type_name in decoders
    types = get_types_from_msg(definition.text, type_name)
    assert type_name in types


def test_unknown_types_raise_lookup_errors():
    with pytest.raises(DefinitionNotFoundError):
        full_definition("nonexistent_pkg/msg/Nothing")
    with pytest.raises(DefinitionNotFoundError):
        full_definition("std_msgs/msg/NoSuchMessage")
    with pytest.raises(ValueError):
        full_definition("not a type")


def test_missing_nested_definition_is_reported(tmp_path):
    share = tmp_path / "share" / "demo_msgs" / "msg"
    share.mkdir(parents=True)
    (share / "Outer.msg").write_text("demo_msgs/Missing inner\nfloat64 x_m\n")
    with pytest.raises(DefinitionNotFoundError, match="Missing"):
        full_definition("demo_msgs/msg/Outer", prefixes=[str(tmp_path)])
