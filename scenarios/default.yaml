# ecolc default scenario: the paper's two-lane signalized corridor
# (Zamanpour et al., arXiv:2407.15004, "Numerical results": Network, Demand, tables tabledemand,
# tableparams, tableparameters).  Units are SI; lane indices are SUMO's
# (0 = rightmost = the paper's slow "lane 1"; 1 = the fast target "lane 2").
# Every field is listed; a partial file takes the paper's values for the others.
version: 1
name: paper_two_lane
seed: 1                         # numpy demand streams and SUMO --seed

simulation:
  step_s: 0.5                   # SUMO step = estimator period (docs/method.md)
  end_s: 300.0                  # hard stop; the CAV normally finishes by ~150 s
  done_margin_m: 10.0           # done once the CAV is this far past segment end (850 m)
  collision_check_junctions: true
  eager_insert: true            # a blocked insertion in one lane does not delay the other

geometry:                       # 150 m approach + 350 m to the signal + 350 m after
  approach_m: 150.0             # before the V2I range; segment starts here
  before_signal_m: 350.0        # inside V2I range, up to the stop line (signal at 500 m)
  after_signal_m: 350.0         # segment ends 350 m after the signal (850 m)
  runout_m: 50.0                # exit road beyond the evaluated segment
  lanes: 2
  lane_width_m: 3.2
  speed_limit_mps: 15.0

signal:                         # fixed time: green -> yellow -> red, cycle 42 s
  intersection_id: tls
  green_s: 20.0
  yellow_s: 2.0
  red_s: 20.0
  offset_s: 0.0                 # SUMO tlLogic offset

v2i:
  range_m: 350.0                # SPaT received within 350 m before the stop line

v2v:
  sensing_range_m: 150.0        # a CV's own sensor sees its leader up to this distance
  comm_range_m: null            # null: every CV on the corridor is received

demand:
  window_s: 50.0                # all vehicles depart at random times over 50 s
  volumes_vphpl: [1300.0, 1300.0]   # veh/h per lane (paper sweeps 800..2000; 1300 = best case)
  mpr: 0.7                      # expected connected share per lane (CAV counts as connected)
  slow_share: [0.15, 0.0]       # slow vehicles (buses) only in lane 0
  depart_speed: max

controlled_cav:                 # the last connected vehicle of lane 1 becomes the CAV
  vehicle_id: cav
  lane: 1
  rule: last_connected
  index_from_end: 0             # 0 = last connected vehicle in departure order
  allow_lane_change: false

vehicle_types:                  # Krauss + LC2013 (speed gain); SUMO defaults otherwise
  hv:
    length_m: 5.0
    min_gap_m: 2.5
    accel_mps2: 2.6
    decel_mps2: 4.5
    emergency_decel_mps2: 9.0
    tau_s: 1.0
    sigma: 0.5
    max_speed_mps: 15.0
    speed_factor: 1.0
    speed_dev: 0.1
    lc_model: LC2013
    lc_speed_gain: 1.0
    lc_keep_right: 0.0          # only speed-gain lane changes (paper, LC model)
    lc_cooperative: 1.0
    lc_strategic: 1.0          # eagerness for mandatory lane changes (-1: none)
    lc_assertive: 1.0          # > 1 accepts smaller gaps in the target lane
    color: "1,1,0"
  cv:                           # headway 0.9 s; table's "imperfection 1" read as
    length_m: 5.0               # perfection 1 -> sigma 0 (text: CVs less imperfect)
    min_gap_m: 2.5
    accel_mps2: 2.6
    decel_mps2: 4.5
    emergency_decel_mps2: 9.0
    tau_s: 0.9
    sigma: 0.0
    max_speed_mps: 15.0
    speed_factor: 1.0
    speed_dev: 0.1
    lc_model: LC2013
    lc_speed_gain: 1.0
    lc_keep_right: 0.0
    lc_cooperative: 1.0
    lc_strategic: 1.0          # eagerness for mandatory lane changes (-1: none)
    lc_assertive: 1.0          # > 1 accepts smaller gaps in the target lane
    color: "0,0.6,1"
  slow:                         # the paper's "bus" row: decel 3 m/s^2, slower top speed
    length_m: 5.0
    min_gap_m: 2.5
    accel_mps2: 2.6
    decel_mps2: 3.0
    emergency_decel_mps2: 9.0
    tau_s: 1.0
    sigma: 0.5
    max_speed_mps: 8.0
    speed_factor: 1.0
    speed_dev: 0.0
    lc_model: LC2013
    lc_speed_gain: 1.0
    lc_keep_right: 0.0
    lc_cooperative: 1.0
    lc_strategic: 1.0          # eagerness for mandatory lane changes (-1: none)
    lc_assertive: 1.0          # > 1 accepts smaller gaps in the target lane
    color: "0.5,0.5,0.5"
  cav:                          # automated: no dawdling, keeps its lane
    length_m: 5.0
    min_gap_m: 2.5
    accel_mps2: 2.6
    decel_mps2: 4.5
    emergency_decel_mps2: 9.0
    tau_s: 1.0
    sigma: 0.0
    max_speed_mps: 15.0
    speed_factor: 1.0
    speed_dev: 0.0
    lc_model: LC2013
    lc_speed_gain: 0.0
    lc_keep_right: 0.0
    lc_cooperative: 0.0
    lc_strategic: 1.0          # eagerness for mandatory lane changes (-1: none)
    lc_assertive: 1.0          # > 1 accepts smaller gaps in the target lane
    color: "1,0,0"

cav_energy:                     # SUMO battery device + road-load model of the summary
  emission_class: Energy/unknown
  mass_kg: 1550.0               # m (paper table)
  rotating_mass_factor: 1.1     # k_m
  rolling_resistance: 0.008     # C_RR = 0.8 %
  drag_coefficient: 0.30        # C_D (our choice: compact EV)
  frontal_area_m2: 2.3          # A_f (our choice)
  air_density_kgpm3: 1.2041     # SUMO's value
  propulsion_efficiency: 0.9
  recuperation_efficiency: 0.6
  auxiliary_power_W: 0.0        # traction only, comparable with the road-load model
  battery_capacity_Wh: 60000.0
  initial_charge_Wh: 30000.0

glosa:                          # SUMO GLOSA device (cav_mode 'glosa')
  range_m: 350.0
  min_speed_mps: 5.0
  max_speedfactor: 1.0          # never exceed the speed limit

# worlds with mandatory lane changes (scenarios/README.md); null = none, the paper's world
lane_drop: null                 # {lane, end_m}: a lane that ends before the signal
bus_stop: null                  # {lane, start_m, length_m, dwell_s, vehicle_type}
on_ramp: null                   # {merge_m, length_m, volume_vph, slow_share, speed_limit_mps}
