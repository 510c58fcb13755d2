# Experiment (i), paper "Energy benefit of speed control with no LC prediction":
# the MPC with standard-PW prediction (eco-nolc, the paper's baseline) against SUMO's
# Krauss car following driving the CAV, 70 % MPR, 20 seeds. Paper: -10.6 % energy.
# Beyond the paper: SUMO's GLOSA device on the CAV as a peer.
name: speed_control_vs_krauss
description: "(i) speed control without LC prediction vs Krauss (+ GLOSA), 70 % MPR"
study:
  kind: pair
  roman: i
  order: 1
  title: "Speed control without LC prediction vs Krauss, 70 % MPR, 1300 veh/h/lane"
  comparisons:
    - {treatment: eco-nolc, baseline: krauss}
    - {treatment: glosa, baseline: krauss, paper: false}
    - {treatment: eco-nolc, baseline: glosa, paper: false}
scenario: default
controllers: [eco-nolc, krauss, glosa]
seeds: 20
mprs: [0.7]
volumes_vphpl: [1300]
# Controller: the paper's MPC, stated explicitly (signed road-load power objective, a predicted
# cut-in replaces the leader, no pace term); the shipped defaults differ (traction objective,
# probabilistic cut-in, pace weight 10): experiments/energy_objective.yaml and
# experiments/combined_default.yaml.
node_params: {ControllerNode: {mpc.energy_objective: paper, mpc.cut_in_mode: replace, mpc.pace_weight: 0.0, mpc.queue_aware_arrival: false}}
# The headline comparison, eco-nolc vs Krauss, on 100 seed pairs: its paired spread
# (sd 16 pp over 20 pairs) gives a 95 % CI of about +-3.2 pp at 100 pairs, +-7.5 at 20
# (`python -m ecolc_eval.stats.power`). GLOSA stays at 20 seeds. Not under QUICK.
more_seeds:
  - {seeds: 100, controllers: [eco-nolc, krauss]}
quick:
  seeds: 3
