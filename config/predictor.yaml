# Parameters of the ecolc_predictor node; defaults are the code's (the paper's values).
#   tools/run ecolc_predictor predictor --ros-args --params-file config/predictor.yaml
# Regenerate after changing a default: python tools/gen_config.py
ecolc_predictor:
  ros__parameters:
    auth_key_file: ''
    cell.c0_sq_m2_per_s2: 100.0
    cell.c_mps: 10.14
    cell.cell_length_m: 15.0
    cell.epsilon_veh_per_m: 0.005
    cell.red_light_cells: 6
    cell.rho_jam_veh_per_m: 0.13
    cell.tau_s: 1.0
    cell.v0_mps: 15.0
    dt_s: 1.0
    horizon_s: 10.0
    input_wait_s: 0.05
    lane_change.accel_mps2: 2.6
    lane_change.assertive: 3.0
    lane_change.assertive_first_step: 1.0
    lane_change.blocked_holdoff_s: 2.0
    lane_change.cav_reaction_time_s: 1.0
    lane_change.closed_lane_lookahead_m: 200.0
    lane_change.decel_mps2: 4.5
    lane_change.follower_reaction_time_s: 1.0
    lane_change.horizon_s: 6.0
    lane_change.leader_range_m: 100.0
    lane_change.lookahead_left: 2.0
    lane_change.mandatory_gap_relief: 2.0
    lane_change.mandatory_min_lookahead_speed_mps: 0.0
    lane_change.mandatory_probability: 0.13
    lane_change.mandatory_probability_located: 0.346
    lane_change.mandatory_strategic: 1.0
    lane_change.min_gap_m: 2.5
    lane_change.min_probability: 0.3
    lane_change.particle_motion: krauss
    lane_change.probability_far: 0.385
    lane_change.probability_gating: true
    lane_change.probability_located_factor: 0.521
    lane_change.probability_near: 0.458
    lane_change.reaction_time_s: 0.9
    lane_change.speed_gain: 1.0
    lane_change.speed_gain_right: 0.1
    lane_change.threshold: 2.5
    lane_change.variant: lc2013
    lane_change.vehicle_length_m: 5.0
    lane_change_model: true
    oracle: false
    oracle_mode: full
    period_s: 1.0
    road.lane_ends:
    - ''
    v2v_source_node: sumo_bridge
    use_sim_time: true
