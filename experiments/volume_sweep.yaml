# Experiment (iii), paper "Energy benefits for various traffic volumes": 6 flow sets
# 800-2000 veh/h/lane, LC threshold 2.5, 70 % MPR. Paper: -9.2 % energy (eco-lc vs
# eco-nolc) at 1300 veh/h/lane, the best volume. Beyond the paper: GLOSA (and Krauss,
# cheap) as peers.
name: volume_sweep
description: "(iii) volume sweep 800-2000 veh/h/lane, threshold 2.5, 70 % MPR"
study:
  kind: sweep
  roman: iii
  order: 3
  title: "Energy benefit of LC prediction vs traffic volume, threshold 2.5, 70 % MPR"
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
