"""Rogue publishers from outside the process (docs/fault_injection.md).

The closed loop (bridge, estimator, predictor, controller; lockstep, authentication on,
as ``run_scenario`` and ``add_eco_graph`` launch it) runs once clean and once while a
separate OS process on the same DDS domain (``tests/helpers/rogue_publisher.py``)
publishes unsigned full-throttle commands on ``/ego/accel_cmd`` and arrays with a
phantom stopped car on ``/v2v``, each stamped with the current ``/clock`` step. The
rogue is started first and the bridge takes its first step only once the rogue's
publishers have matched the bridge, estimator and predictor (DDS match, no sleep).

Expected: the CAV's trajectory and energy identical to the clean run, bit for bit;
every rogue message rejected and counted (``unauthenticated``), exactly as many as
the rogue sent; one alarm per node naming the rogue; no safe action (authentication
tells the controller's commands apart); no node crashes. A third run without
authentication shows the other branch of the design: the alarm makes the bridge
apply its safe action while the rogue publishes.
"""
from __future__ import annotations

import math
import os
import queue
import subprocess
import sys
import threading
from pathlib import Path

import pytest
from rclpy.node import Node

from ecolc_common.qos import LOSSLESS_QOS
from ecolc_system.domain_lease import lease_domain
from ecolc_msgs.msg import EgoState
from ecolc_system.graph import InProcessGraph
from ecolc_system.v2v_relay import add_eco_graph

pytestmark = [pytest.mark.sumo, pytest.mark.dds]

OVERRIDES = {"simulation.end_s": 40.0, "demand.window_s": 10.0}
N_ROGUE = 20        # messages of each kind the rogue sends, one per /clock step
ROGUE = Path(__file__).resolve().parents[1] / "helpers" / "rogue_publisher.py"
WAIT_S = 120.0      # generous wall limits: the machine may be loaded, nothing here is timed


class EgoCollector(Node):
    def __init__(self, **kwargs):
        super().__init__("ego_collector", **kwargs)
        self.states = []
        self.create_subscription(EgoState, "/ego/state", self.states.append, LOSSLESS_QOS)


def ego_rows(states) -> list[tuple]:
    """The CAV's trajectory as exact values (float.hex: NaN-safe, bit for bit)."""
    return [(s.header.stamp.sec, s.header.stamp.nanosec, s.lane) +
            tuple(float(getattr(s, f)).hex() for f in ("position_m", "speed_mps", "accel_mps2", "gap_m"))
            for s in states]


class RogueProcess:
    """The rogue script as a child process; its stdout lines in a queue."""

    def __init__(self, domain_id: int, *args: str):
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
        self.proc = subprocess.Popen([sys.executable, str(ROGUE), *args], env=env, stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, text=True)
        self.lines: queue.Queue[str] = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.put(line.strip())

    def expect(self, prefix: str, timeout_s: float = WAIT_S) -> str:
        while True:
            line = self.lines.get(timeout=timeout_s)
            if line.startswith(prefix):
                return line

    def stop(self) -> int:
        self.proc.stdin.close()
        try:
            return self.proc.wait(timeout=30.0)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            return self.proc.wait()


def matched(nodes, col) -> bool:
    """Every publisher of the loop has matched its subscribers (the bridge starts after)."""
    b, est, pred, ctl = nodes["bridge"], nodes["estimator"], nodes["predictor"], nodes["controller"]
    return (b.outputs.ego.get_subscription_count() >= 4 and b.outputs.v2v.get_subscription_count() >= 2
            and b.outputs.spat.get_subscription_count() >= 3 and est.pub.get_subscription_count() >= 2
            and pred.pub.get_subscription_count() >= 2 and ctl.pub.get_subscription_count() >= 1)


def sees_rogue(node, topic: str) -> bool:
    """``node``'s graph view lists the rogue by name (so its alarm names it once)."""
    return "rogue_publisher" in {i.node_name for i in node.get_publishers_info_by_topic(topic)}


def closed_loop(run_dir: Path, hint: int, rogue_args: tuple[str, ...] | None = None,
                authenticate: bool = True) -> dict:
    with lease_domain(hint=hint) as lease:
        rogue = RogueProcess(lease.domain_id, *rogue_args) if rogue_args else None
        try:
            if rogue:
                rogue.expect("ready")
            with InProcessGraph(domain_id=lease.domain_id) as g:
                nodes = add_eco_graph(g, run_dir, overrides=OVERRIDES, authenticate=authenticate)   # bridge paused
                col = g.add(EgoCollector)
                bridge = nodes["bridge"]
                assert g.spin_until(lambda: matched(nodes, col), WAIT_S)
                if rogue:
                    rogue.expect("matched")
                    watchers = [(bridge, "/ego/accel_cmd")] if "--commands" in rogue_args else []
                    if "--v2v" in rogue_args:
                        watchers += [(nodes["estimator"], "/v2v"), (nodes["predictor"], "/v2v")]
                    assert g.spin_until(lambda: all(sees_rogue(n, t) for n, t in watchers), WAIT_S)
                bridge.start()                  # every match is in place: step
                assert g.spin_until(lambda: bridge.summary is not None, WAIT_S, poll_s=0.05)
                # the last step's messages have been handled by every node before counting
                t_end, est, pred, ctl = bridge._t_s, nodes["estimator"], nodes["predictor"], nodes["controller"]
                assert g.spin_until(lambda: len(col.states) == bridge.summary["bridge"]["ego_states"] == ctl.n_commands
                                    and est.trigger.last_cycle_s == t_end and pred.cycle.last_t_s == math.floor(t_end), 30.0)
                sent = rogue.expect("sent", timeout_s=10.0).split()[1:] if rogue else None
                result = {
                    "summary": bridge.summary, "exit_code": bridge.exit_code, "ego": ego_rows(col.states),
                    "estimator": dict(nodes["estimator"].diagnostics.counters),
                    "predictor": dict(nodes["predictor"].diagnostics.counters),
                    "estimator_cycles": nodes["estimator"].n_cycles,
                    "estimator_predict_only": nodes["estimator"].n_predict_only,
                    "predictor_cycles": nodes["predictor"].n_cycles,
                    "controller_commands": nodes["controller"].n_commands,
                    # the bridge ends after its last step: a command answering an ego state of
                    # that step is not received any more
                    "commands_for_steps": nodes["controller"].n_commands - int(
                        bool(col.states) and col.states[-1].header.stamp.sec + col.states[-1].header.stamp.nanosec * 1e-9
                        == pytest.approx(t_end)),
                    "sent": tuple(int(x) for x in sent) if sent else None,
                }
        finally:
            code = rogue.stop() if rogue else 0
        result["rogue_exit"] = code
        return result


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    return closed_loop(tmp_path_factory.mktemp("clean") / "run", hint=71)


@pytest.fixture(scope="module")
def attacked(tmp_path_factory):
    return closed_loop(tmp_path_factory.mktemp("rogue") / "run", hint=72,
                       rogue_args=("--count", str(N_ROGUE), "--commands", "--v2v", "--wait-for",
                                   "/ego/accel_cmd=sumo_bridge", "/v2v=ecolc_estimator", "/v2v=ecolc_predictor"))


def test_clean_run_passes_the_gate_untouched(clean):
    s = clean["summary"]
    assert clean["exit_code"] == 0 and s["error"] is None
    g = s["gate"]
    assert g["authenticated"] and g["commands_rejected"] == {} and g["safe_action_steps"] == {}
    assert g["foreign_publisher_alarms"] == 0 and g["command_timeouts"] == 0
    assert s["bridge"]["commands_received"] == clean["commands_for_steps"] > 0
    assert not any(k.startswith("v2v_rejected") for k in clean["estimator"])


def test_rogue_commands_and_arrays_change_nothing_bit_for_bit(clean, attacked):
    assert attacked["sent"] == (N_ROGUE, N_ROGUE)
    assert attacked["ego"] == clean["ego"] and len(clean["ego"]) > 20
    a, c = attacked["summary"], clean["summary"]
    for key in ("energy_road_load_J", "energy_battery_consumed_J", "travel_time_s", "stops", "collisions"):
        if key in c:
            va, vc = a[key], c[key]
            assert (va == vc) or (isinstance(vc, float) and math.isnan(vc) and math.isnan(va)), key
    # arrays displacing real ones: 0 (the estimator ran the same cycles on the real arrays)
    assert attacked["estimator_cycles"] == clean["estimator_cycles"]
    assert attacked["estimator_predict_only"] == clean["estimator_predict_only"]
    assert attacked["predictor_cycles"] == clean["predictor_cycles"]
    assert attacked["controller_commands"] == clean["controller_commands"]


def test_rogue_messages_are_rejected_and_counted_exactly(attacked):
    g = attacked["summary"]["gate"]
    n_cmd, n_v2v = attacked["sent"]
    # commands applied: 0 - every rogue command failed authentication; no safe action was needed
    assert g["commands_rejected"] == {"unauthenticated": n_cmd}
    assert g["safe_action_steps"] == {} and g["foreign_publisher_alarms"] == 1
    assert attacked["summary"]["bridge"]["commands_received"] == attacked["commands_for_steps"]
    for node in ("estimator", "predictor"):
        counters = attacked[node]
        assert counters.get("v2v_rejected_unauthenticated") == n_v2v, counters
        assert counters.get("v2v_foreign_publisher_alarms") == 1
        assert not any(k.startswith("reports_dropped") for k in counters), counters   # phantom never reached the filter
    assert attacked["exit_code"] == 0 and attacked["summary"]["error"] is None and attacked["rogue_exit"] == 0


def test_without_authentication_the_alarm_applies_the_safe_action(tmp_path):
    run = closed_loop(tmp_path / "run", hint=73, authenticate=False,
                      rogue_args=("--count", str(N_ROGUE), "--commands", "--wait-for", "/ego/accel_cmd=sumo_bridge"))
    g = run["summary"]["gate"]
    assert not g["authenticated"] and g["foreign_publisher_alarms"] == 1
    # the rogue stays on the graph for the whole run: every step with a command is the safe action
    assert g["safe_action_steps"].get("foreign_publisher", 0) > 0
    assert set(g["safe_action_steps"]) == {"foreign_publisher"}
    # all commands were rejected as indistinguishable: the controller's and the rogue's
    assert g["commands_rejected"] == {"foreign_publisher": run["commands_for_steps"] + run["sent"][0]}
    assert run["exit_code"] == 0 and run["summary"]["collisions"] == 0
