# Schema of the parameters of the ecolc_controller node (config/controller.yaml and the launch file's
# values for it): ROS type, unit (1: dimensionless), allowed range [min, max].
# tests/unit/test_config_schema.py checks every parameter file and the launch file against it.
ecolc_controller:
  horizon_s:
    type: double
    unit: s
    min: 0.5
    max: 120
    description: MPC horizon, shared with the predictor (a whole number of MPC steps)
  map_stop_line_m:
    type: double
    unit: m
    min: -100000
    max: 100000
    nan_allowed: true
    description: 'stop line known from the map; .nan: none'
  mpc.accel_max_mps2:
    type: double
    unit: m/s^2
    min: 0.01
    max: 10
    description: a_max of eq. (eqaccbound)
  mpc.accel_min_mps2:
    type: double
    unit: m/s^2
    min: -15
    max: -0.01
    description: a_min of eq. (eqaccbound)
  mpc.confidence_beta:
    type: double
    unit: '1'
    min: 0
    max: 10
    description: beta of eqs. (eqdmax), (eqdmin)
  mpc.gap_min_m:
    type: double
    unit: m
    min: 0
    max: 100
    description: d_min of eq. (eqdmin)
  mpc.spat_range_m:
    type: double
    unit: m
    min: 0
    max: 10000
    description: V2I range of eq. (eqcons)
  mpc.speed_max_mps:
    type: double
    unit: m/s
    min: 0.1
    max: 70
    description: v_max of eq. (eqspdbound)
  mpc.time_headway_min_s:
    type: double
    unit: s
    min: 0
    max: 10
    description: h_min of eq. (eqdmin)
  mpc.timeout_s:
    type: double
    unit: s
    min: 0.001
    max: 3600
    description: wall-time limit of one solve
  mpc.w_accel:
    type: double
    unit: '1'
    min: 0
    max: 100000000.0
    description: w1 of eq. (eqobjective2)
  mpc.w_jerk:
    type: double
    unit: '1'
    min: 0
    max: 100000000.0
    description: w2 of eq. (eqobjective2)
  prediction_wait_s:
    type: double
    unit: s
    min: 0
    max: 3600
    description: wall time to wait for a step's prediction
  replan_period_s:
    type: double
    unit: s
    min: 0.01
    max: 60
    description: re-plan period
  use_sim_time:
    type: bool
    description: follow /clock
  mpc.energy_objective:
    type: string
    choices:
    - paper
    - traction
    description: "energy the MPC counts: eq. (eqobjective2)'s signed power, or traction (positive, braking recovers recuperation_efficiency)"
  mpc.recuperation_efficiency:
    type: double
    unit: '1'
    min: 0
    max: 1
    description: share of braking power recovered in the traction objective (0 = none, the evaluated road load)
  mpc.pace_weight:
    type: double
    unit: 1/m^2
    min: 0
    max: 100000000.0
    description: weight of the gap-closing term (0 = off, the paper)
  mpc.pace_headway_s:
    type: double
    unit: s
    min: 0
    max: 10
    description: time headway above which the gap-closing term acts
  mpc.cut_in_mode:
    type: string
    choices:
    - replace
    - probabilistic
    description: "predicted cut-in: replaces the leader from its time (the paper) or adds its own soft min gap weighted by its probability"
  mpc.entrant_model:
    type: string
    choices:
    - paper
    - ramped
    description: "a predicted cut-in's entrant: moves as predicted and asks the full min gap at entry (the paper), or its own speed and acceleration with a time headway ramping up after entry, as its own soft constraint"
  mpc.entrant_headway_ramp_s:
    type: double
    unit: s
    min: 0
    max: 30
    description: "ramped entrant: time after entry over which the headway requirement rises from 0 to the full headway"
  mpc.entrant_accel_mps2:
    type: double
    unit: m/s^2
    min: -4.5
    max: 2.6
    description: "ramped entrant: its constant acceleration after entry"
  mpc.solver:
    type: string
    choices:
    - slsqp
    - sqp
    description: "MPC solver: scipy's SLSQP (the reference) or the exact-Hessian SQP with the dense active-set QP DAQP (ecolc_controller.sqp)"
  mpc.pace_while_gliding:
    type: bool
    description: "keep the pace term on while gliding to a queue or a green ahead (false: a stronger glide, more cut-ins, +3 % travel time)"
  mpc.queue_aware_arrival:
    type: bool
    description: "aim the arrival at the moment the queue in front has cleared the line (glide to it); false: at green onset"
  auth_key_file:
    type: string
    description: 'per-launch HMAC key file (mode 0600; tools/run ecolc_common keygen FILE); empty: no authentication'
