"""The ``sumo_bridge`` node's own parameters (no rclpy import); the command gate's
``gate.*`` parameters are :class:`sumo_bridge.command_gate.GateParams`.

The node declares one ROS parameter per field with the field's default
(:func:`ecolc_common.node_util.declare_dataclass_params`), ``tools/gen_config.py`` writes
them to ``config/bridge.yaml``, and ``config/schema/bridge.yaml`` gives each its range.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import List

from sumo_bridge.lockstep import CLOCK_MODES
from sumo_bridge.sim import CAV_MODES


@dataclass(frozen=True)
class BridgeParams:
    """What the bridge runs and how it clocks it (README "Running nodes by hand")."""

    scenario: str = ""                     # scenario YAML; "" = the shipped scenarios/default.yaml
    run_dir: str = ""                      # "" = runs/<UTC time>-<scenario>-<cav_mode>
    overrides: List[str] = field(default_factory=lambda: [""])   # "key=value" items; "" ignored
    cav_mode: str = "external"             # external (the ecolc controller) | krauss | glosa
    clock_mode: str = "lockstep"           # lockstep | realtime (sumo_bridge.lockstep)
    lockstep_timeout_s: float = 1.0        # wall time a lockstep step waits for its answers [s]
    realtime_factor: float = 1.0           # realtime: simulated seconds per wall second
    publish_ground_truth: bool = True      # /sim/ground_truth (evaluation and recording only)
    # wall time before the first step [s], so that subscribers (a recorder) have
    # discovered the topics and miss nothing
    start_delay_s: float = 0.0
    # as its own process: then wait at most this long [s] for the answering nodes to be
    # matched before the first step (sumo_bridge.peer_wait; 0 = do not wait)
    peer_wait_s: float = 0.0
    # no step before start() is called, e.g. by an in-process caller once every peer is
    # matched (ecolc_system.graph.start_when_matched)
    start_paused: bool = False
    # lockstep with the estimator running: also wait for each step's /traffic/estimate
    # (with SUMO driving the CAV: instead of a command; accuracy runs) ...
    wait_for_estimate: bool = False
    # ... and, on the predictor's grid, for its /traffic/prediction, so that a slow
    # predictor cannot fall behind the steps (full lockstep determinism)
    wait_for_prediction: bool = False
    prediction_period_s: float = 1.0       # grid of the predictions waited for [s]
    controller_node: str = "ecolc_controller"   # the only publisher of /ego/accel_cmd ("" = no graph detection)
    auth_key_file: str = ""                # per-launch HMAC key file; "" = no authentication
    # evaluation only (eco-oracle): publish the true lane changes of the next
    # oracle_horizon_s seconds on /eval/future_lane_changes (0 = off), read from a
    # previous lockstep run's lane_changes.json (ecolc_eval.studies.oracle_replay)
    oracle_horizon_s: float = 0.0
    oracle_events_file: str = ""

    def __post_init__(self) -> None:
        for name, allowed in (("cav_mode", CAV_MODES), ("clock_mode", CLOCK_MODES)):
            value = getattr(self, name)
            if value not in allowed:
                raise ValueError(f"parameter {name}: '{value}' is not one of {', '.join(allowed)}")

    @property
    def lockstep(self) -> bool:
        return self.clock_mode == "lockstep"
