# Parameters of the ecolc_estimator node; defaults are the code's (the paper's values).
#   tools/run ecolc_estimator estimator --ros-args --params-file config/estimator.yaml
# Regenerate after changing a default: python tools/gen_config.py
ecolc_estimator:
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
    corridor_length_m: 850.0
    ego_tolerance_s: 0.25
    ego_wait_s: 0.05
    limits.accel_abs_max_mps2: 10.0
    limits.future_tolerance_s: 0.05
    limits.jump_margin_m: 5.0
    limits.max_age_s: 1.5
    limits.speed_max_mps: 25.0
    n_lanes: 2
    origin_m: 0.0
    period_s: 0.5
    ukf.alpha: 1.0
    ukf.analysis_cells: 8
    ukf.analysis_halo_cells: 4
    ukf.band_cells: 4
    ukf.filter_form: banded
    ukf.max_spacing_m: 60.0
    ukf.p0_density_std: 0.03
    ukf.p0_speed_std: 4.0
    ukf.q_density_per_s: 0.0001
    ukf.q_speed_per_s: 0.6400000000000001
    ukf.sigma_spacing_min_m: 1.5
    ukf.sigma_spacing_rel: 0.25
    ukf.sigma_speed_mps: 0.5
    v2v_source_node: sumo_bridge
    use_sim_time: true
