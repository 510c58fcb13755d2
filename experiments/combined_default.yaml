# The shipped defaults together (traction objective, pace weight 10, probabilistic cut-in,
# lc2013 lane-change model with its calibrated probabilities) on the evaluation seeds:
# eco-lc vs eco-nolc, Krauss and GLOSA as references. Nothing is chosen from this grid.
name: combined_default
description: "shipped defaults, eco-lc vs eco-nolc, seeds 1-20"
study:
  kind: pareto
  command: >-
    python -m ecolc_eval.sweep experiments/combined_default.yaml --workers 2 --output results/combined_default_runs.json &&
    python -m ecolc_eval.studies.pareto results/combined_default_runs.json --out results/combined_default
scenario: default
controllers: [eco-nolc, eco-lc, krauss, glosa]
seeds: 20
mprs: [0.7]
volumes_vphpl: [1300]
quick:
  seeds: 3
