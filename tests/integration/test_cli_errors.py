"""User errors read as errors: every command-line entry point prints ``error: ...``
lines on stderr (no traceback) and exits 2; ``--debug`` / ``ECOLC_DEBUG=1`` give the
traceback (``ecolc_common.cli``).

Each case is one cheap subprocess that fails before any simulation starts.
"""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def run(args, tmp_path, env=None, timeout=120):
    full_env = {k: v for k, v in os.environ.items() if k != "ECOLC_DEBUG"}
    full_env.update(env or {})
    return subprocess.run(args, cwd=tmp_path, capture_output=True, text=True, timeout=timeout, env=full_env)


def py(module, *args):
    return [sys.executable, "-m", module, *args]


def assert_user_error(proc, *expected):
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr, proc.stderr
    errors = [line for line in lines if line.startswith("error: ")]
    assert errors, proc.stderr
    for text in expected:
        assert any(text in line for line in errors), (text, proc.stderr)
    return errors


@pytest.fixture
def bad_scenario(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("seed: x\ngeometry:\n  lenght_m: 3\n  lanes: two\ndemand:\n  mpr: 1.7\n")
    return path


def test_scenario_reports_every_invalid_field_at_once(tmp_path, bad_scenario):
    proc = run(py("ecolc_system.demo", "--scenario", str(bad_scenario), "--no-record", "--compare", "none"),
               tmp_path)
    errors = assert_user_error(proc, f"error: {bad_scenario}: seed: expected an integer",
                               f"{bad_scenario}: geometry.lenght_m: unknown key",
                               f"{bad_scenario}: geometry.lanes: expected an integer",
                               f"{bad_scenario}: demand.mpr: 1.7 is out of range [0, 1]")
    assert len(errors) == 4
    assert not (tmp_path / "runs").exists()      # nothing started


def test_demo_set_errors(tmp_path):
    proc = run(py("ecolc_system.demo", "--set", "demand.mpr=1.7", "--set", "demand.mrp=0.5", "--set", "seed",
                  "--no-record", "--compare", "none"), tmp_path)
    assert_user_error(proc, "demand.mpr: 1.7 is out of range", "demand.mrp: unknown key",
                      "--set seed: expected KEY=VALUE")


def test_debug_flag_and_environment_show_the_traceback(tmp_path, bad_scenario):
    args = ("--scenario", str(bad_scenario), "--no-record", "--compare", "none")
    proc = run(py("ecolc_system.demo", "--debug", *args), tmp_path)
    assert proc.returncode != 0 and "Traceback" in proc.stderr and "UserError" in proc.stderr
    proc = run(py("ecolc_system.demo", *args), tmp_path, env={"ECOLC_DEBUG": "1"})
    assert proc.returncode != 0 and "Traceback" in proc.stderr


def test_broken_yaml_file(tmp_path):
    path = tmp_path / "broken.yaml"
    path.write_text("demand: [1, 2\n")
    proc = run(py("ecolc_system.demo", "--scenario", str(path), "--no-record", "--compare", "none"), tmp_path)
    assert_user_error(proc, f"error: {path}: not valid YAML")


def test_sweep(tmp_path):
    grid = tmp_path / "grid.yaml"
    grid.write_text("name: x\ncontrolers: [krauss]\n")
    assert_user_error(run(py("ecolc_eval.sweep", str(grid)), tmp_path), f"error: {grid}: controlers: unknown key")


def test_reproduce(tmp_path):
    assert_user_error(run(py("ecolc_eval.reproduce", "--only", "nonsense", "--results", str(tmp_path)), tmp_path),
                      "unknown experiment(s) ['nonsense']")


def test_accuracy(tmp_path):
    proc = run(py("ecolc_eval.studies.accuracy", "--skip-table", "--mprs", "1.5", "--quiet", "--out", str(tmp_path / "a.json")),
               tmp_path)
    assert_user_error(proc, "demand.mpr: 1.5 is out of range [0, 1]")
    assert not (tmp_path / "a.json").exists()


def test_single_run(tmp_path):
    proc = run(py("ecolc_eval.runner.single_run", '{"seed": 1}', str(tmp_path / "out"), "--no-log-file"), tmp_path)
    assert_user_error(proc, "error: config: ")


def test_open_loop_and_compare(tmp_path):
    missing = tmp_path / "nobag"
    assert_user_error(run(py("ecolc_system.open_loop", str(missing), str(tmp_path / "out")), tmp_path),
                      f"error: {missing}: no bag there")
    assert_user_error(run(py("ecolc_system.compare", str(missing), str(missing)), tmp_path),
                      f"error: {missing}: no bag there")


def test_open_loop_misspelt_set_key(tmp_path):
    params = tmp_path / "params.yaml"
    params.write_text("ecolc_predictor:\n  ros__parameters: [1]\n")
    proc = run(py("ecolc_system.open_loop", str(tmp_path / "nobag"), str(tmp_path / "out"), "--no-recorded-params",
                  "--set", "predicter.threshold=3"), tmp_path)
    assert_user_error(proc, "unknown node 'predicter'")
    proc = run(py("ecolc_system.open_loop", str(tmp_path / "nobag"), str(tmp_path / "out"), "--no-recorded-params",
                  "--params-file", str(params)), tmp_path)
    assert_user_error(proc, f"error: {params}: 'ecolc_predictor' has no ros__parameters mapping")


@pytest.mark.parametrize("module", ["ecolc_bag.inspect", "ecolc_bag.recover", "ecolc_bag.replay_node"])
def test_bag_tools_missing_bag(tmp_path, module):
    missing = tmp_path / "nobag"
    assert_user_error(run(py(module, str(missing)), tmp_path), f"error: {missing}: no bag there")


def test_recorder_refuses_a_full_folder(tmp_path):
    out = tmp_path / "full"
    out.mkdir()
    (out / "x").write_text("")
    assert_user_error(run(py("ecolc_bag.recorder_node", "--output", str(out)), tmp_path),
                      f"output bag {out} exists")


def test_node_executables(tmp_path):
    tools_run = str(ROOT / "tools" / "run")
    proc = run([tools_run, "sumo_bridge", "bridge", "--ros-args", "-p", f"scenario:={tmp_path / 'none.yaml'}"],
               tmp_path)
    assert_user_error(proc, f"error: {tmp_path / 'none.yaml'}: cannot read scenario file")
    for pkg, exe, name in (("ecolc_estimator", "estimator", "period_s"), ("ecolc_predictor", "predictor", "period_s"),
                           ("ecolc_controller", "controller", "replan_period_s")):
        proc = run([tools_run, pkg, exe, "--ros-args", "-p", f"{name}:=abc"], tmp_path)
        assert_user_error(proc, f"error: parameters: {name}: Trying to set parameter '{name}' to 'abc'")
