# Parameters of the sumo_bridge node; defaults are the code's (the paper's values).
#   tools/run sumo_bridge bridge --ros-args --params-file config/bridge.yaml
# Regenerate after changing a default: python tools/gen_config.py
sumo_bridge:
  ros__parameters:
    auth_key_file: ''
    cav_mode: external
    clock_mode: lockstep
    controller_node: ecolc_controller
    gate.accel_max_mps2: 3.0
    gate.accel_min_mps2: -6.0
    gate.command_timeout_s: 1.0
    gate.future_tolerance_s: 1.0e-06
    gate.hold_limit_s: 1.0
    gate.jerk_max_mps3: 15.0
    gate.safe_decel_mps2: 2.0
    lockstep_timeout_s: 1.0
    oracle_events_file: ''
    oracle_horizon_s: 0.0
    overrides:
    - ''
    peer_wait_s: 0.0
    prediction_period_s: 1.0
    publish_ground_truth: true
    realtime_factor: 1.0
    run_dir: ''
    scenario: ''
    start_delay_s: 0.0
    start_paused: false
    wait_for_estimate: false
    wait_for_prediction: false
