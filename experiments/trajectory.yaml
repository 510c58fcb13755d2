# Experiment (vi), paper "Trajectory comparison": eco-lc vs eco-nolc at 70 % MPR and
# 1300 veh/h/lane, recorded (MCAP bag). The figure shows the CAV's trajectory and speed
# of one scenario (seed 1, not picked for its result) with the lane changes in front of
# the CAV (ground truth, bridge summary `cut_ins`) and the predicted ones marked; every
# recorded seed adds to the count of true cut-ins the LC prediction anticipated.
name: trajectory
description: "(vi) trajectory and speed of the CAV (seed 1), eco-lc vs eco-nolc; cut-in prediction counts"
study:
  kind: trajectory
  roman: vi
  order: 6
  title: "Trajectory and speed of the CAV, eco-lc vs eco-nolc, 70 % MPR, 1300 veh/h/lane"
  plot_seed: 1
  comparisons:
    - {treatment: eco-lc, baseline: eco-nolc}
scenario: default
controllers: [eco-lc, eco-nolc]
seeds: 20
mprs: [0.7]
volumes_vphpl: [1300]
# Controller: the paper's MPC, stated explicitly (signed road-load power objective, a predicted
# cut-in replaces the leader, no pace term); the shipped defaults differ (traction objective,
# probabilistic cut-in, pace weight 10): experiments/energy_objective.yaml and
# experiments/combined_default.yaml.
node_params: {ControllerNode: {mpc.energy_objective: paper, mpc.cut_in_mode: replace, mpc.pace_weight: 0.0, mpc.queue_aware_arrival: false},
              PredictorNode: {lane_change.variant: paper, lane_change.threshold: 2.5}}   # the paper's LC model
record: true
quick:
  seeds: [1, 2, 3]
