# Schema of the parameters of the sumo_bridge node (config/bridge.yaml and the launch file's
# values for it): ROS type, unit (1: dimensionless), allowed range [min, max].
# tests/unit/test_config_schema.py checks every parameter file and the launch file against it.
sumo_bridge:
  scenario:
    type: string
    description: 'scenario YAML; empty: the shipped default'
  run_dir:
    type: string
    description: 'run folder; empty: runs/<UTC time>-<scenario>-<cav_mode>'
  overrides:
    type: string_array
    description: KEY=VALUE scenario overrides
  cav_mode:
    type: string
    choices:
    - external
    - krauss
    - glosa
    description: who drives the CAV
  clock_mode:
    type: string
    choices:
    - lockstep
    - realtime
    description: lockstep or realtime
  lockstep_timeout_s:
    type: double
    unit: s
    min: 0.001
    max: 3600
    description: wall time to wait for a step's answers
  realtime_factor:
    type: double
    unit: '1'
    min: 0.01
    max: 1000
    description: 'realtime: simulated seconds per wall second'
  publish_ground_truth:
    type: bool
    description: publish /sim/ground_truth
  start_delay_s:
    type: double
    unit: s
    min: 0
    max: 3600
    description: wall time before the first step
  peer_wait_s:
    type: double
    unit: s
    min: 0
    max: 3600
    description: then at most this wall time until the answering nodes are matched (0 = no wait)
  start_paused:
    type: bool
    description: 'no step until start() is called (in-process callers that wait for the DDS match)'
  wait_for_estimate:
    type: bool
    description: 'lockstep: also wait for each step''s estimate'
  wait_for_prediction:
    type: bool
    description: 'lockstep: also wait for the prediction on its grid'
  prediction_period_s:
    type: double
    unit: s
    min: 0.01
    max: 60
    description: grid of the predictions waited for
  auth_key_file:
    type: string
    description: 'per-launch HMAC key file (mode 0600; tools/run ecolc_common keygen FILE); empty: no authentication'
  controller_node:
    type: string
    description: 'the only node trusted to publish /ego/accel_cmd; empty: no graph detection'
  gate.accel_min_mps2:
    type: double
    unit: m/s^2
    min: -15
    max: -0.01
    description: command gate, hardest braking accepted
  gate.accel_max_mps2:
    type: double
    unit: m/s^2
    min: 0.01
    max: 10
    description: command gate, strongest acceleration accepted
  gate.jerk_max_mps3:
    type: double
    unit: m/s^3
    min: 0.01
    max: 1000
    description: command gate, largest rise of the acceleration between commands
  gate.hold_limit_s:
    type: double
    unit: s
    min: 0
    max: 60
    description: command gate, oldest command stamp accepted behind the bridge's time
  gate.future_tolerance_s:
    type: double
    unit: s
    min: 0
    max: 1
    description: command gate, newest command stamp accepted ahead of the bridge's time
  gate.command_timeout_s:
    type: double
    unit: s
    min: 0.01
    max: 60
    description: command gate, no valid command newer than this -> safe deceleration
  gate.safe_decel_mps2:
    type: double
    unit: m/s^2
    min: 0.01
    max: 15
    description: command gate, deceleration of the safe action
  oracle_horizon_s:
    type: double
    unit: s
    min: 0
    max: 60
    description: 'evaluation only (eco-oracle): publish the true lane changes of the next this many seconds (0 = off)'
  oracle_events_file:
    type: string
    description: 'evaluation only (eco-oracle): the lane_changes.json of a previous lockstep run the oracle answers from (needed when oracle_horizon_s > 0; ecolc_eval.studies.oracle_replay)'
