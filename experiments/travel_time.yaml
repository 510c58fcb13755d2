# Experiment (v), paper "Travel time assessment": the CAV's travel time over the 700 m
# segment per volume, eco-lc vs eco-nolc, 70 % MPR. Paper: +1.2 % on average. The same
# runs as (iii) (same grid: the shared cache runs them once).
name: travel_time
description: "(v) travel time per volume, eco-lc vs eco-nolc, 70 % MPR (the (iii) runs)"
study:
  kind: travel_time
  roman: v
  order: 5
  title: "Travel time per volume, eco-lc vs eco-nolc, 70 % MPR"
  x: {key: volume_vphpl, label: "traffic volume [veh/h/lane]"}
  comparisons:
    - {treatment: eco-lc, baseline: eco-nolc}
    - {treatment: eco-lc, baseline: krauss, paper: false}
    - {treatment: eco-nolc, baseline: krauss, paper: false}
    - {treatment: glosa, baseline: krauss, paper: false}
scenario: default
controllers: [eco-lc, eco-nolc, glosa, krauss]
seeds: 20
mprs: [0.7]
volumes_vphpl: [800, 1000, 1300, 1500, 1800, 2000]
# Controller: the paper's MPC, stated explicitly (signed road-load power objective, a predicted
# cut-in replaces the leader, no pace term); the shipped defaults differ (traction objective,
# probabilistic cut-in, pace weight 10): experiments/energy_objective.yaml and
# experiments/combined_default.yaml.
node_params: {ControllerNode: {mpc.energy_objective: paper, mpc.cut_in_mode: replace, mpc.pace_weight: 0.0, mpc.queue_aware_arrival: false},
              PredictorNode: {lane_change.variant: paper, lane_change.threshold: 2.5}}   # the paper's LC model
# The headline comparison, eco-lc vs eco-nolc at 1300 veh/h/lane, on 100 seed pairs:
# its paired spread (sd 12.5 pp over 20 pairs) gives a 95 % CI of about +-2.5 pp at
# 100 pairs, +-5.9 at 20 (`python -m ecolc_eval.stats.power`). Not under QUICK.
more_seeds:
  - {seeds: 100, controllers: [eco-lc, eco-nolc], volumes_vphpl: [1300]}
quick:
  seeds: 3
  volumes_vphpl: [800, 1300, 2000]
