# Schema of the parameters of the ecolc_estimator node (config/estimator.yaml and the launch file's
# values for it): ROS type, unit (1: dimensionless), allowed range [min, max].
# tests/unit/test_config_schema.py checks every parameter file and the launch file against it.
ecolc_estimator:
  cell.c0_sq_m2_per_s2:
    type: double
    unit: m^2/s^2
    min: 0
    max: 2500
    description: traffic pressure c0^2 of eq. (eqmodifyv)
  cell.c_mps:
    type: double
    unit: m/s
    min: 0.1
    max: 50
    description: slope c of eq. (eqVe)
  cell.cell_length_m:
    type: double
    unit: m
    min: 1
    max: 200
    description: cell length (Delta x)
  cell.epsilon_veh_per_m:
    type: double
    unit: veh/m
    min: 0
    max: 0.1
    description: epsilon of the denominators of eq. (eqmodifyv)
  cell.red_light_cells:
    type: integer
    unit: '1'
    min: 0
    max: 100
    description: cells before the stop line shaped by a red signal
  cell.rho_jam_veh_per_m:
    type: double
    unit: veh/m
    min: 0.01
    max: 1.0
    description: jam density
  cell.tau_s:
    type: double
    unit: s
    min: 0.01
    max: 100
    description: relaxation time tau
  cell.v0_mps:
    type: double
    unit: m/s
    min: 0.1
    max: 70
    description: free-flow speed v0
  corridor_length_m:
    type: double
    unit: m
    min: 1
    max: 100000
    description: length of the estimated corridor
  ego_tolerance_s:
    type: double
    unit: s
    min: 0
    max: 10
    description: the ego state may be this much older than the /v2v array
  ego_wait_s:
    type: double
    unit: s
    min: 0
    max: 60
    description: wall time to hold an array for its ego state
  limits.accel_abs_max_mps2:
    type: double
    unit: m/s^2
    min: 0
    max: 100
    description: reports with a larger |acceleration| are dropped
  limits.future_tolerance_s:
    type: double
    unit: s
    min: 0
    max: 10
    description: reports stamped this far in the future are accepted
  limits.jump_margin_m:
    type: double
    unit: m
    min: 0
    max: 1000
    description: position jump tolerance of a report
  limits.max_age_s:
    type: double
    unit: s
    min: 0
    max: 60
    description: older reports are dropped
  limits.speed_max_mps:
    type: double
    unit: m/s
    min: 0
    max: 100
    description: faster reports are dropped
  n_lanes:
    type: integer
    unit: '1'
    min: 1
    max: 6
    description: lanes
  origin_m:
    type: double
    unit: m
    min: -100000
    max: 100000
    description: corridor position of the first cell
  period_s:
    type: double
    unit: s
    min: 0.01
    max: 60
    description: estimation period
  ukf.alpha:
    type: double
    unit: '1'
    min: 0.0001
    max: 1
    description: sigma-point spread alpha
  ukf.analysis_cells:
    type: integer
    unit: '1'
    min: 1
    max: 1000
    description: banded filter, cells updated together in one local analysis
  ukf.analysis_halo_cells:
    type: integer
    unit: '1'
    min: 1
    max: 1000
    description: banded filter, measurements within this many cells of a group are used (>= band_cells)
  ukf.band_cells:
    type: integer
    unit: '1'
    min: 1
    max: 1000
    description: banded filter, P keeps the covariances of cells at most this far apart
  ukf.filter_form:
    type: string
    choices:
    - dense
    - banded
    description: dense (full P per lane, the reference) or banded (localized, cost linear in cells)
  ukf.max_spacing_m:
    type: double
    unit: m
    min: 1
    max: 10000
    description: longer spacings are clipped
  ukf.p0_density_std:
    type: double
    unit: veh/m
    min: 0
    max: 1
    description: initial density standard deviation
  ukf.p0_speed_std:
    type: double
    unit: m/s
    min: 0
    max: 100
    description: initial speed standard deviation
  ukf.q_density_per_s:
    type: double
    unit: (veh/m)^2/s
    min: 0
    max: 1
    description: 'process noise: density variance rate'
  ukf.q_speed_per_s:
    type: double
    unit: (m/s)^2/s
    min: 0
    max: 1000
    description: 'process noise: speed variance rate'
  ukf.sigma_spacing_min_m:
    type: double
    unit: m
    min: 0
    max: 1000
    description: minimum spacing measurement standard deviation
  ukf.sigma_spacing_rel:
    type: double
    unit: '1'
    min: 0
    max: 10
    description: spacing measurement standard deviation per metre of spacing
  ukf.sigma_speed_mps:
    type: double
    unit: m/s
    min: 0
    max: 100
    description: speed measurement standard deviation
  use_sim_time:
    type: bool
    description: follow /clock
  auth_key_file:
    type: string
    description: 'per-launch HMAC key file (mode 0600; tools/run ecolc_common keygen FILE); empty: no authentication'
  v2v_source_node:
    type: string
    description: 'the only node trusted to publish /v2v (sumo_bridge; v2v_relay on a vehicle); empty: no graph detection'
