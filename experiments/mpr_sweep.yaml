# Experiment (iv), paper "Energy benefit for various MPRs": MPR 10-100 % at the best
# volume (1300 veh/h/lane), threshold 2.5. Paper: up to -13 %, beyond -10 % for every
# MPR >= 60 %, about 0 near 10 %. Beyond the paper: GLOSA (and Krauss) as peers, and
# the LC prediction's precision/recall per MPR where the runs report them.
name: mpr_sweep
description: "(iv) MPR sweep 10-100 %, threshold 2.5, 1300 veh/h/lane"
study:
  kind: sweep
  roman: iv
  order: 4
  title: "Energy benefit of LC prediction vs MPR, threshold 2.5, 1300 veh/h/lane"
  x: {key: mpr, label: "MPR [%]", scale: 100.0}
  comparisons:
    - {treatment: eco-lc, baseline: eco-nolc}
    - {treatment: eco-lc, baseline: krauss, paper: false}
    - {treatment: eco-nolc, baseline: krauss, paper: false}
    - {treatment: glosa, baseline: krauss, paper: false}
scenario: default
controllers: [eco-lc, eco-nolc, glosa, krauss]
seeds: 20
mprs: [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
volumes_vphpl: [1300]
# Controller: the paper's MPC, stated explicitly (signed road-load power objective, a predicted
# cut-in replaces the leader, no pace term); the shipped defaults differ (traction objective,
# probabilistic cut-in, pace weight 10): experiments/energy_objective.yaml and
# experiments/combined_default.yaml.
node_params: {ControllerNode: {mpc.energy_objective: paper, mpc.cut_in_mode: replace, mpc.pace_weight: 0.0, mpc.queue_aware_arrival: false},
              PredictorNode: {lane_change.variant: paper, lane_change.threshold: 2.5}}   # the paper's LC model
quick:
  seeds: 3
  mprs: [0.3, 0.7, 1.0]
