# Experiment (ii), paper "LC model performance": energy benefit of eco-lc (modified PW
# + LC prediction) over eco-nolc (standard PW) against the LC model's benefit-memory
# threshold; steps of 0.5, 0.25 near the peak (2-2.75). 70 % MPR, 1300 veh/h/lane
# (the paper's best volume). eco-nolc does not read the threshold: `reproduce` drops
# the parameter from its runs, so one baseline (shared with (i), (iii), (iv)) serves
# every threshold.
name: lc_threshold_sweep
description: "(ii) LC threshold sweep, eco-lc vs eco-nolc, 70 % MPR, 1300 veh/h/lane"
study:
  kind: sweep
  roman: ii
  order: 2
  title: "Energy benefit of LC prediction vs LC threshold, 70 % MPR, 1300 veh/h/lane"
  x: {key: node_params.PredictorNode.lane_change.threshold, label: "LC model threshold"}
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
              PredictorNode: {lane_change.variant: paper}}   # the paper's LC model (its threshold)
axes:
  node_params.PredictorNode.lane_change.threshold: [0.5, 1.0, 1.5, 2.0, 2.25, 2.5, 2.75, 3.0, 3.5]
quick:
  seeds: 3
  axes:
    node_params.PredictorNode.lane_change.threshold: [1.0, 2.5, 3.5]
