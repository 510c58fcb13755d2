# Pre-declared sensitivity, not tuned: the paper's "target lane intentionally less congested"
# (its scenario section). The CAV's lane (SUMO lane 1, the paper's target "lane 2") carries
# 60 % of the other lane's volume: 780 veh/h vs 1300 veh/h in lane 0. Everything else is the
# shipped default scenario and controllers (traction objective, pace weight 10, probabilistic
# cut-in, the shipped lane-change model); 70 % MPR; evaluation seeds 1-20. The 60 % and every
# other value were fixed before any run of this file; nothing is chosen from it.
# Per-lane volumes are the sweep's own form: a list in volumes_vphpl is one value per lane.
name: target_lane_less_congested
description: "CAV's lane at 60 % of the other lane's volume (1300 / 780 veh/h), seeds 1-20"
study:
  kind: pareto
  command: >-
    python -m ecolc_eval.sweep experiments/target_lane_less_congested.yaml --workers 2 --output results/target_lane_less_congested_runs.json &&
    python -m ecolc_eval.studies.pareto results/target_lane_less_congested_runs.json --out results/target_lane_less_congested
scenario: default
controllers: [krauss, glosa, eco-nolc, eco-lc]
seeds: 20
mprs: [0.7]
volumes_vphpl: [[1300, 780]]
quick:
  seeds: 3
