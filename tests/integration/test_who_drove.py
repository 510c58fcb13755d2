"""Who drove the CAV is a fact in summary.json, and a key mismatch is a configuration
error: one ERROR line that names it, the safe action, the summary's ``error``.

Each case is a short eco-nolc run (default scenario, 400 veh/h/lane for 10 s, end at
120 s) in a subprocess (``tests/helpers/configured_run.py``), whose stderr holds the
nodes' log lines. Without a controller, SUMO driving an external-mode CAV is an error
(a bridge alone, lockstep timeouts of 10 ms).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.sumo, pytest.mark.dds]

ROOT = Path(__file__).resolve().parents[2]
HELPER = ROOT / "tests" / "helpers" / "configured_run.py"
NO_KEY = {"auth_key_file": ""}


def configured_run(tmp_path: Path, name: str, params: dict) -> tuple[subprocess.CompletedProcess, dict]:
    run_dir = tmp_path / name
    env = {k: v for k, v in os.environ.items() if k != "ECOLC_DEBUG"}
    proc = subprocess.run([sys.executable, str(HELPER), str(run_dir), json.dumps(params)], capture_output=True,
                          text=True, timeout=240, env=env, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc, json.loads((run_dir / "summary.json").read_text())


def error_lines(stderr: str, node: str) -> list[str]:
    return [line for line in stderr.splitlines() if line.startswith("[ERROR]") and f"[{node}]" in line]


def test_a_clean_run_was_driven_by_the_controller_alone(tmp_path):
    proc, summary = configured_run(tmp_path, "clean", {})
    driven = summary["driven_by"]
    assert summary["error"] is None and not error_lines(proc.stderr, "sumo_bridge")
    assert driven["controller_steps"] > 100 and driven["sumo_steps"] == 0 and driven["safe_action_steps"] == 0
    assert driven["controller_steps"] == summary["bridge"]["ego_states"]   # every step with the CAV on the road


@pytest.mark.parametrize("case, params, why", [
    ("bridge_other_key", {"SumoBridge": {"auth_key_file": "@other"}}, "fail authentication"),
    ("bridge_without_key", {"SumoBridge": NO_KEY}, "this bridge has no auth_key_file"),
    ("vehicle_nodes_without_key", {"ControllerNode": NO_KEY, "EstimatorNode": NO_KEY, "PredictorNode": NO_KEY},
     "fail authentication"),
])
def test_a_key_mismatch_is_one_error_the_safe_action_and_the_summary_error(tmp_path, case, params, why):
    proc, summary = configured_run(tmp_path, case, params)
    bridge_errors = error_lines(proc.stderr, "sumo_bridge")
    assert len(bridge_errors) == 1 and "key mismatch on /ego/accel_cmd" in bridge_errors[0], bridge_errors
    assert why in bridge_errors[0] and "ALARM" not in proc.stderr          # not reported as a rogue
    assert summary["error"].startswith("key mismatch on /ego/accel_cmd")
    gate, driven = summary["gate"], summary["driven_by"]
    # from the first command on (detected within one step): the safe action, never SUMO
    assert set(gate["commands_rejected"]) == {"key_mismatch"} and gate["foreign_publisher_alarms"] == 0
    assert driven["controller_steps"] == 0 and driven["sumo_steps"] == 0
    assert driven["safe_action_steps"] >= summary["bridge"]["ego_states"] - 1 > 0   # the last ego state has no next step
    if case == "bridge_without_key":   # the vehicle nodes have the key: unsigned arrays are a mismatch too
        estimator = error_lines(proc.stderr, "ecolc_estimator")
        assert len(estimator) == 1 and "key mismatch on /v2v" in estimator[0], estimator


def test_sumo_driving_an_external_cav_is_an_error(tmp_path):
    run_dir = tmp_path / "alone"
    env = {k: v for k, v in os.environ.items() if k != "ECOLC_DEBUG"}
    proc = subprocess.run(
        [str(ROOT / "tools" / "run"), "sumo_bridge", "bridge", "--ros-args", "-p", f"run_dir:={run_dir}",
         "-p", "lockstep_timeout_s:=0.01", "-p", "overrides:=[simulation.end_s=120, demand.window_s=10]"],
        capture_output=True, text=True, timeout=240, env=env, cwd=tmp_path)
    summary = json.loads((run_dir / "summary.json").read_text())
    errors = error_lines(proc.stderr, "sumo_bridge")
    assert proc.returncode == 1, proc.stderr[-2000:]
    assert len(errors) == 1 and "SUMO drove the CAV" in errors[0], errors
    assert summary["error"].startswith("cav_mode external, but SUMO drove the CAV for ")
    driven = summary["driven_by"]
    assert driven["controller_steps"] == 0 and driven["sumo_steps"] == driven["sumo_steps_after_engagement"] > 0
