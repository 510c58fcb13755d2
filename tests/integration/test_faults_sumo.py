"""Fault injection: SUMO failing mid-run (docs/fault_injection.md).

``SumoSession.step`` is patched to fail at step N, once as SUMO's own errors surface
(the session closes and raises ``SimulationError``) in an in-process eco-lc run with
the recorder, once with an exception the session does not wrap, in the bridge
executable run as its own process. The bridge must end the run with a clear error
(summary ``error``, exit code 2), the recorder must close the bag, and the bag must
hold every message of the steps before the failure.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.serialization import deserialize_message

from ecolc_bag.bag_reader import BagReader
from ecolc_common.timeconv import to_seconds
from ecolc_system.domain_lease import lease_domain
from ecolc_msgs.msg import GroundTruth
from ecolc_system.run_graph import run_scenario
from sumo_bridge.sim import SimulationError, SumoSession

pytestmark = [pytest.mark.sumo, pytest.mark.dds]

FAIL_AT_STEP = 40          # t = 20 s; steps 1..39 (t = 0.5 .. 19.5 s) succeed
SHORT = {"simulation.end_s": 60.0, "demand.window_s": 10.0}


def fail_at(n: int, exc_factory):
    """A SumoSession.step that raises on its n-th call (per session)."""
    original = SumoSession.step

    def step(self):
        self._fault_calls = getattr(self, "_fault_calls", 0) + 1
        if self._fault_calls == n:
            raise exc_factory(self)
        return original(self)
    return step


def sumo_died(session):
    """What SumoSession.step does on a TraCI/libsumo error: close, then raise."""
    t = session.time_s
    session.close()
    return SimulationError(f"SUMO error at t = {t:.2f} s: injected: connection to SUMO lost")


@pytest.fixture(scope="module")
def failed_run(tmp_path_factory):
    mp = pytest.MonkeyPatch()
    mp.setattr(SumoSession, "step", fail_at(FAIL_AT_STEP, sumo_died))
    try:
        with lease_domain(hint=71) as lease:
            return run_scenario(None, "eco-lc", tmp_path_factory.mktemp("sumo_fails"), record=True,
                                overrides=SHORT, domain_id=lease.domain_id, timeout_s=120.0)
    finally:
        mp.undo()


def test_bridge_ends_the_run_with_a_clear_error(failed_run):
    s = failed_run.summary
    assert failed_run.exit_code == 2
    assert s["error"].startswith("SUMO error at t=19.5 s:") and "connection to SUMO lost" in s["error"]
    assert s["bridge"]["steps"] == FAIL_AT_STEP - 1 and not s["interrupted"]
    on_disk = json.loads((failed_run.run_dir / "summary.json").read_text())
    assert on_disk["error"] == s["error"]


def test_recorder_closed_the_bag_and_nothing_recorded_is_lost(failed_run):
    reader = BagReader(failed_run.bag_path)
    info = reader.info()
    assert info.complete and (failed_run.bag_path / "metadata.yaml").exists()
    assert failed_run.topic_counts == {t: i.message_count for t, i in info.topics.items()}
    stamps = [to_seconds(deserialize_message(m.data, GroundTruth).header.stamp)
              for m in reader.messages(topics=["/sim/ground_truth"])]
    expected = [0.5 * k for k in range(1, FAIL_AT_STEP)]
    assert stamps == pytest.approx(expected)                  # every step before the failure
    counts = {t: i.message_count for t, i in info.topics.items()}
    assert counts["/v2v"] == counts["/traffic/estimate"] == FAIL_AT_STEP - 1
    assert counts["/ego/accel_cmd"] == counts["/ego/state"] > 0   # every ego state was answered
    # the bridge's last word on /diagnostics is the error
    bridge_status = [st for m in reader.messages(topics=["/diagnostics"])
                     for st in deserialize_message(m.data, DiagnosticArray).status if st.name == "sumo_bridge"]
    assert bridge_status[-1].level == b"\x02" and bridge_status[-1].message == failed_run.summary["error"]


def test_bridge_executable_exits_with_code_2_on_an_unexpected_backend_error(tmp_path):
    script = textwrap.dedent(f"""
        import sys
        from sumo_bridge.sim import SumoSession
        from sumo_bridge import node
        original, calls = SumoSession.step, []
        def step(self):
            calls.append(1)
            if len(calls) == 20:
                raise RuntimeError("libsumo: segment lost")
            return original(self)
        SumoSession.step = step
        sys.exit(node.main(["bridge", "--ros-args", "-p", "cav_mode:=krauss",
                            "-p", "run_dir:={tmp_path}", "-p", "overrides:=[simulation.end_s=60, demand.window_s=10]"]))
    """)
    with lease_domain(hint=77) as lease:
        env = dict(os.environ, ROS_DOMAIN_ID=str(lease.domain_id))
        proc = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert "SUMO failed at t=9.5 s: RuntimeError: libsumo: segment lost" in proc.stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["error"] == "SUMO failed at t=9.5 s: RuntimeError: libsumo: segment lost"
    assert summary["bridge"]["steps"] == 19
