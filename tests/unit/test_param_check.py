"""ecolc_common.param_check: unknown names, schema ranges, params files, -p values."""
from ecolc_common.param_check import (closest_name, node_problems, params_file_problems, ros_args_problems,
                                      unknown_name_problems)

SCHEMA = {"sumo_bridge": {"cav_mode": {"type": "string", "choices": ["external", "krauss"], "description": "d"},
                          "realtime_factor": {"type": "double", "unit": "1", "min": 0.01, "max": 1000,
                                              "description": "d"}}}
DECLARED = {"cav_mode": "external", "realtime_factor": 1.0, "use_sim_time": False}


def test_an_unknown_override_names_itself_and_its_closest_valid_name():
    assert unknown_name_problems("sumo_bridge", ["cav_mod", "cav_mode", "use_sim_time"], DECLARED) == [
        "sumo_bridge.cav_mod: unknown parameter; closest valid name: cav_mode"]
    assert closest_name("mpc.w_jerkk", ["mpc.w_jerk", "mpc.w_accel", "horizon_s"]) == "mpc.w_jerk"
    assert unknown_name_problems("x", ["qos_overrides./clock.publisher.depth"], DECLARED) == []


def test_every_declared_value_is_held_to_its_schema():
    bad = dict(DECLARED, realtime_factor=-2.0, cav_mode="maybe")
    assert node_problems("sumo_bridge", bad, ["realtime_factor"], SCHEMA) == [
        "sumo_bridge.cav_mode: 'maybe' is not one of ['external', 'krauss']",
        "sumo_bridge.realtime_factor: -2.0 is out of range [0.01, 1000]"]
    assert node_problems("sumo_bridge", DECLARED, [], SCHEMA) == []
    assert node_problems("recorder", {"x": 1}, ["y"], SCHEMA) == ["recorder.y: unknown parameter; closest valid name: x"]


def test_params_file_missing_unparseable_or_misshapen(tmp_path):
    assert params_file_problems(tmp_path / "nope.yaml")[0].endswith("nope.yaml: params file: No such file or directory")
    (tmp_path / "a.yaml").write_text("sumo_bridge: {ros__parameters: {cav_mode: [}\n")
    assert "params file does not parse" in params_file_problems(tmp_path / "a.yaml")[0]
    (tmp_path / "b.yaml").write_text("sumo_bridge:\n  cav_mode: krauss\n")
    assert params_file_problems(tmp_path / "b.yaml") == [
        f"{tmp_path / 'b.yaml'}: sumo_bridge: no ros__parameters "
        "(expected sumo_bridge: {ros__parameters: {name: value}})"]
    (tmp_path / "c.yaml").write_text("")
    assert "expected a mapping of node names" in params_file_problems(tmp_path / "c.yaml")[0]
    (tmp_path / "d.yaml").write_text("/**:\n  ros__parameters: {use_sim_time: true}\n"
                                     "/car1:\n  ecolc_controller:\n    ros__parameters: {horizon_s: 10.0}\n")
    assert params_file_problems(tmp_path / "d.yaml") == []


def test_a_p_value_that_bash_emptied_is_named_with_the_quoting_that_works(tmp_path):
    assert ros_args_problems(["bridge", "--ros-args", "-p", "auth_key_file:="]) == [
        "-p auth_key_file:= has no value (bash drops the quotes of \"\"): write -p 'auth_key_file:=\"\"' "
        "for an empty string"]
    assert ros_args_problems(["bridge", "--ros-args", "-p", 'auth_key_file:=""', "-p", "x:=1"]) == []
    assert ros_args_problems(["bridge", "-p", "x:="]) == []          # not a ROS argument
    assert len(ros_args_problems(["b", "--ros-args", "--params-file", str(tmp_path / "z.yaml")])) == 1
