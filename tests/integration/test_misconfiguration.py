"""A run is never silently not what was asked: each easy mistake of a by-hand user is
one ``error:`` line naming it and exit status 2, before anything runs.

One cheap subprocess per mistake (``tools/run`` and ``tools/launch``, as a user types
them); none starts SUMO. Key mismatches and SUMO driving an external-mode CAV are
runs, in tests/integration/test_who_drove.py.
"""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
RUN = str(ROOT / "tools" / "run")
LAUNCH = str(ROOT / "tools" / "launch")


def run(args, cwd, timeout=120):
    env = {k: v for k, v in os.environ.items() if k != "ECOLC_DEBUG"}
    return subprocess.run(args, cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env)


def one_error(proc, expected: str) -> str:
    """Exit 2, no traceback, exactly one ``error:`` line, which is ``expected``."""
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout, proc.stderr
    errors = [line for line in proc.stderr.splitlines() if line.startswith("error: ")]
    assert errors == [f"error: {expected}"], proc.stderr
    return errors[0]


def bridge(tmp_path, *ros_args):
    return run([RUN, "sumo_bridge", "bridge", "--ros-args", "-p", f"run_dir:={tmp_path / 'run'}", *ros_args], tmp_path)


def test_a_misspelt_p_name_names_the_closest_valid_one(tmp_path):
    one_error(bridge(tmp_path, "-p", "cav_mod:=krauss"),
              "sumo_bridge: cav_mod: unknown parameter; closest valid name: cav_mode")
    assert not (tmp_path / "run" / "summary.json").exists()     # nothing ran


def test_a_misspelt_key_in_a_params_file_for_the_node_or_all_nodes(tmp_path):
    own = tmp_path / "controller.yaml"
    own.write_text("ecolc_controller:\n  ros__parameters:\n    mpc.w_jerkk: 300.0\n")
    one_error(run([RUN, "ecolc_controller", "controller", "--ros-args", "--params-file", str(own)], tmp_path),
              "ecolc_controller: mpc.w_jerkk: unknown parameter; closest valid name: mpc.w_jerk")
    every = tmp_path / "all.yaml"
    every.write_text("/**:\n  ros__parameters:\n    perod_s: 0.5\n")
    one_error(run([RUN, "ecolc_estimator", "estimator", "--ros-args", "--params-file", str(every)], tmp_path),
              "ecolc_estimator: perod_s: unknown parameter; closest valid name: period_s")


def test_a_value_outside_its_schema_range(tmp_path):
    one_error(bridge(tmp_path, "-p", "realtime_factor:=-2.0"),
              "sumo_bridge: realtime_factor: -2.0 is out of range [0.01, 1000]")
    one_error(run([RUN, "ecolc_predictor", "predictor", "--ros-args", "-p", "horizon_s:=0.0"], tmp_path),
              "ecolc_predictor: horizon_s: 0.0 is out of range [0.5, 120]")


@pytest.mark.parametrize("content, expected", [
    (None, "{path}: params file: No such file or directory"),
    ("sumo_bridge: {ros__parameters: [\n", "{path}: line 2: params file does not parse: "),
    ("sumo_bridge:\n  cav_mode: krauss\n",
     "{path}: sumo_bridge: no ros__parameters (expected sumo_bridge: {{ros__parameters: {{name: value}}}})"),
], ids=["missing", "unparseable", "no_ros__parameters"])
def test_a_params_file_missing_unparseable_or_wrongly_shaped(tmp_path, content, expected):
    path = tmp_path / "bridge.yaml"
    if content is not None:
        path.write_text(content)
    proc = bridge(tmp_path, "--params-file", str(path))
    text = expected.format(path=path)
    if text.endswith(": "):     # the parser's own words follow
        assert proc.returncode == 2 and sum(line.startswith(f"error: {text}") for line in
                                            proc.stderr.splitlines()) == 1, proc.stderr
        assert "Traceback" not in proc.stderr
    else:
        one_error(proc, text)


def test_an_empty_p_value_says_how_to_quote_it(tmp_path):
    one_error(bridge(tmp_path, "-p", "auth_key_file:="),
              "-p auth_key_file:= has no value (bash drops the quotes of \"\"): write -p 'auth_key_file:=\"\"' "
              "for an empty string")


def test_an_empty_scenario_file_is_an_error(tmp_path):
    empty = tmp_path / "empty.yaml"
    empty.write_text("")
    proc = run([sys.executable, "-m", "ecolc_system.demo", "--scenario", str(empty), "--controller", "krauss",
                "--no-record", "--compare", "none"], tmp_path)
    line = one_error(proc, f"{empty}: scenario file is empty (no key given; the shipped default is "
                           f"{ROOT / 'scenarios' / 'default.yaml'})")
    assert line and not (tmp_path / "runs").exists()
    one_error(bridge(tmp_path, "-p", f"scenario:={empty}"),
              f"{empty}: scenario file is empty (no key given; the shipped default is "
              f"{ROOT / 'scenarios' / 'default.yaml'})")


@pytest.mark.parametrize("argument, expected", [
    ("horizon_s:=abc", "ecolc_predictor, ecolc_controller: horizon_s: 'abc' is not a double"),
    ("lane_change_model:=maybe", "ecolc_predictor: lane_change_model: 'maybe' is not a bool"),
    ("auth_key_file:={tmp}/no.key", "ecolc_estimator, ecolc_predictor, ecolc_controller, sumo_bridge: "
                                    "auth_key_file: key file {tmp}/no.key: No such file or directory"),
    ("realtime_factor:=-2.0", "sumo_bridge: realtime_factor: -2.0 is out of range [0.01, 1000]"),
])
@pytest.mark.parametrize("dry_run", [True, False], ids=["dry_run", "launch"])
def test_bad_launch_arguments_start_no_node(tmp_path, argument, expected, dry_run):
    args = [LAUNCH, argument.format(tmp=tmp_path), f"run_dir:={tmp_path / 'run'}"] + (["--dry-run"] if dry_run else [])
    proc = run(args, tmp_path)
    one_error(proc, expected.format(tmp=tmp_path))
    assert "started" not in proc.stdout and not (tmp_path / "run").exists()


def test_dry_run_lines_paste_into_bash(tmp_path):
    proc = run([LAUNCH, "--dry-run", f"run_dir:={tmp_path / 'run'}", "auth_key_file:="], tmp_path)
    assert proc.returncode == 0, proc.stderr
    commands = proc.stdout.splitlines()[1::2]
    bridge_line = next(c for c in commands if " sumo_bridge bridge " in c)
    assert "'auth_key_file:=\"\"'" in bridge_line
    # bash gives the node the argument rcl needs (an empty YAML string), not an empty value
    echoed = run(["bash", "-c", "printf '%s\\n' " + bridge_line.split(" ", 1)[1]], tmp_path).stdout.splitlines()
    assert 'auth_key_file:=""' in echoed


def test_a_malformed_lane_end_item(tmp_path):
    one_error(run([RUN, "ecolc_predictor", "predictor", "--ros-args", "-p", "road.lane_ends:=['0-350']"], tmp_path),
              "ecolc_predictor: road.lane_ends: '0-350' is not '<lane>:<end_m>' (e.g. '0:350.0')")
