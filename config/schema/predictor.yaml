# Schema of the parameters of the ecolc_predictor node (config/predictor.yaml and the launch file's
# values for it): ROS type, unit (1: dimensionless), allowed range [min, max].
# tests/unit/test_config_schema.py checks every parameter file and the launch file against it.
ecolc_predictor:
  input_wait_s:
    type: double
    unit: s
    min: 0
    max: 60
    description: wall time a due estimate waits for the /ego/state and /v2v of its step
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
  dt_s:
    type: double
    unit: s
    min: 0.01
    max: 60
    description: prediction step
  horizon_s:
    type: double
    unit: s
    min: 0.5
    max: 120
    description: prediction horizon, shared with the controller
  lane_change.decel_mps2:
    type: double
    unit: m/s^2
    min: 0.1
    max: 15
    description: b of eq. (eqsafespeed)
  lane_change.horizon_s:
    type: double
    unit: s
    min: 0
    max: 120
    description: lane changes are predicted this far ahead
  lane_change.leader_range_m:
    type: double
    unit: m
    min: 0
    max: 10000
    description: a leader farther than this does not limit the safe speed
  lane_change.min_gap_m:
    type: double
    unit: m
    min: 0
    max: 100
    description: minimum gap of the gap check
  lane_change.reaction_time_s:
    type: double
    unit: s
    min: 0
    max: 10
    description: tau of eq. (eqsafespeed)
  lane_change.threshold:
    type: double
    unit: '1'
    min: 0
    max: 100
    description: benefit-memory threshold
  lane_change.vehicle_length_m:
    type: double
    unit: m
    min: 0.1
    max: 50
    description: vehicle length of the gap check
  lane_change_model:
    type: bool
    description: 'true: modified PW with lane changes (eco-lc); false: standard PW'
  period_s:
    type: double
    unit: s
    min: 0.01
    max: 60
    description: prediction period
  use_sim_time:
    type: bool
    description: follow /clock
  auth_key_file:
    type: string
    description: 'per-launch HMAC key file (mode 0600; tools/run ecolc_common keygen FILE); empty: no authentication'
  v2v_source_node:
    type: string
    description: 'the only node trusted to publish /v2v (sumo_bridge; v2v_relay on a vehicle); empty: no graph detection'
  lane_change.variant:
    type: string
    choices: [paper, lc2013]
    description: LC model (paper as printed, or the time-consistent LC2013 mirror; default lc2013 by the held-out calibration)
  lane_change.speed_gain:
    type: double
    unit: '1'
    min: 0.01
    max: 100
    description: LC2013 lcSpeedGain (left threshold 0.2 / speed_gain s)
  lane_change.speed_gain_right:
    type: double
    unit: '1'
    min: 0.001
    max: 100
    description: LC2013 lcSpeedGainRight
  lane_change.follower_reaction_time_s:
    type: double
    unit: s
    min: 0.01
    max: 10
    description: reaction time of a target-lane follower in the secure-gap test
  lane_change.cav_reaction_time_s:
    type: double
    unit: s
    min: 0.01
    max: 10
    description: the CAV's reaction time (its SUMO vType tau) as a target-lane follower
  lane_change.assertive:
    type: double
    unit: '1'
    min: 0.01
    max: 100
    description: LC2013 lcAssertive (secure gaps divided by it)
  lane_change.blocked_holdoff_s:
    type: double
    unit: s
    min: 0
    max: 60
    description: no repeated change-now within this time for a vehicle SUMO kept blocked
  lane_change.probability_gating:
    type: bool
    description: 'lc2013: a predicted change enters rho_LC weighted by its probability (expected lane-change density)'
  lane_change.particle_motion:
    type: string
    choices: [cell, krauss]
    description: 'lc2013: vehicles over the LC horizon move with the cell speeds or follow their leaders (Krauss safe speed)'
  lane_change.accel_mps2:
    type: double
    unit: m/s^2
    min: 0
    max: 10
    description: maximum acceleration of krauss particles
  lane_change.assertive_first_step:
    type: double
    unit: '1'
    min: 0.01
    max: 100
    description: 'lc2013 lcAssertive at the first (measured) step; SUMO: 1'
  lane_change.probability_located_factor:
    type: double
    unit: '1'
    min: 0
    max: 10
    description: probability of a located (non-CV) vehicle's change relative to a CV's (lc2013)
  lane_change.min_probability:
    type: double
    unit: '1'
    min: 0
    max: 1
    description: decision threshold; changes less probable are not predicted (lc2013)
  lane_change.probability_near:
    type: double
    unit: '1'
    min: 0
    max: 1
    description: probability of a predicted change now (lc2013)
  lane_change.probability_far:
    type: double
    unit: '1'
    min: 0
    max: 1
    description: probability of a predicted change at the LC horizon (lc2013)
  oracle:
    type: bool
    description: 'evaluation only (eco-oracle): use the true future lane changes of /eval/future_lane_changes'
  oracle_mode:
    type: string
    choices: [full, cut_ins]
    description: 'evaluation only (eco-oracle): full = every told lane change acts on the cells (rho_LC), entrants with the cell-position sigma; cut_ins = only the told cut-ins in front of the CAV, standard PW cells, entrants with the measured sigma'
  road.lane_ends:
    type: string_array
    description: 'lanes that end (map data): "<lane>:<end_m>" items, e.g. ["0:350.0"]; [""]: no lane ends (the paper''s road). The evaluation runner sets them from the scenario'
  lane_change.mandatory_strategic:
    type: double
    unit: '1'
    min: 0.01
    max: 100
    description: LC2013 lcStrategic, the scale of the strategic lookahead distance before a lane's end
  lane_change.lookahead_left:
    type: double
    unit: '1'
    min: 0.01
    max: 100
    description: LC2013 lcLookaheadLeft, the lookahead of a change to the left relative to one to the right
  lane_change.mandatory_gap_relief:
    type: double
    unit: '1'
    min: 0
    max: 100
    description: 'secure gaps of a mandatory change divided by assertive (1 + relief * urgency) (lc2013)'
  lane_change.closed_lane_lookahead_m:
    type: double
    unit: m
    min: 0
    max: 10000
    description: no change into a lane that ends less than this far ahead (LC2013 TURN_LANE_DIST)
  lane_change.mandatory_probability:
    type: double
    unit: '1'
    min: 0
    max: 1
    description: probability of a predicted mandatory change of a CV (lc2013)
  lane_change.mandatory_probability_located:
    type: double
    unit: '1'
    min: 0
    max: 1
    description: probability of a predicted mandatory change of a located (non-CV) vehicle (lc2013)
  lane_change.mandatory_min_lookahead_speed_mps:
    type: double
    unit: m/s
    min: 0
    max: 70
    description: the strategic lookahead's speed is at least this (SUMO remembers a vehicle's lookahead speed)
