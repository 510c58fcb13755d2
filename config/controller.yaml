# Parameters of the ecolc_controller node; defaults are the code's (the paper's values).
#   tools/run ecolc_controller controller --ros-args --params-file config/controller.yaml
# Regenerate after changing a default: python tools/gen_config.py
ecolc_controller:
  ros__parameters:
    auth_key_file: ''
    horizon_s: 10.0
    map_stop_line_m: .nan
    mpc.accel_max_mps2: 2.6
    mpc.accel_min_mps2: -4.5
    mpc.confidence_beta: 1.0
    mpc.cut_in_mode: probabilistic
    mpc.energy_objective: traction
    mpc.entrant_accel_mps2: 0.76
    mpc.entrant_headway_ramp_s: 11.1
    mpc.entrant_model: paper
    mpc.gap_min_m: 2.5
    mpc.pace_headway_s: 2.0
    mpc.pace_weight: 10.0
    mpc.pace_while_gliding: true
    mpc.queue_aware_arrival: true
    mpc.recuperation_efficiency: 0.0
    mpc.solver: sqp
    mpc.spat_range_m: 350.0
    mpc.speed_max_mps: 15.0
    mpc.time_headway_min_s: 1.5
    mpc.timeout_s: 0.5
    mpc.w_accel: 3000.0
    mpc.w_jerk: 150.0
    prediction_wait_s: 0.5
    replan_period_s: 1.0
    use_sim_time: true
