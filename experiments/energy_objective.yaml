# Beyond the paper: eco-lc vs eco-nolc under both MPC energy objectives
# (mpc.energy_objective: paper = signed road-load power + terminal kinetic energy, the
# paper's; traction = the positive road-load power the evaluation counts, recuperation
# efficiency 0). Everything else is the paper's setting of experiment (iii) at its best
# volume: a predicted cut-in replaces the leader, no pace term, the paper's LC model at
# threshold 2.5; 70 % MPR, 1300 veh/h/lane, seeds 1-20. The "paper" point is the same runs
# as (iii) at 1300 veh/h/lane (one cache entry each); only the objective differs between
# the two points. The shipped controller (traction objective, probabilistic cut-in, pace
# weight 10, shipped LC model) is experiments/combined_default.yaml.
name: energy_objective
description: "eco-lc vs eco-nolc under the paper's and the traction objective, 70 % MPR, 1300 veh/h/lane"
study:
  kind: sweep
  roman: iii-b
  order: 7
  title: "eco-lc vs eco-nolc under both energy objectives (beyond the paper), 70 % MPR, 1300 veh/h/lane"
  x: {key: node_params.ControllerNode.mpc.energy_objective, label: "MPC energy objective"}
  comparisons:
    - {treatment: eco-lc, baseline: eco-nolc, paper: false}
    - {treatment: eco-lc, baseline: krauss, paper: false}
    - {treatment: eco-nolc, baseline: krauss, paper: false}
    - {treatment: glosa, baseline: krauss, paper: false}
scenario: default
controllers: [eco-lc, eco-nolc, glosa, krauss]
seeds: 20
mprs: [0.7]
volumes_vphpl: [1300]
node_params: {ControllerNode: {mpc.cut_in_mode: replace, mpc.pace_weight: 0.0, mpc.queue_aware_arrival: false},
              PredictorNode: {lane_change.variant: paper, lane_change.threshold: 2.5}}   # the paper's LC model
axes:
  node_params.ControllerNode.mpc.energy_objective: [paper, traction]
quick:
  seeds: 3
