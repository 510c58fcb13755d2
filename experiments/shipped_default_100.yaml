# The shipped defaults (traction objective, pace weight 10, probabilistic cut-in, lc2013
# lane-change model with its calibrated probabilities) on 100 evaluation seeds: the
# combined_default grid with the seed count the power analysis asks for (a 95 % CI of
# about +-2 pp for eco-lc vs eco-nolc at the measured spread). Seeds 1-20 are
# combined_default's runs. Nothing is chosen from this grid.
name: shipped_default_100
description: "shipped defaults, eco-lc vs eco-nolc, Krauss and GLOSA, seeds 1-100"
study:
  kind: pair
  roman: S
  runs_file: true     # results/shipped_default_100_runs.json, which the safety study reads
  order: 8
  title: "The shipped controller, eco-lc vs eco-nolc, Krauss and GLOSA (beyond the paper), 70 % MPR, 1300 veh/h/lane, 100 seed pairs"
  comparisons:
    - {treatment: eco-lc, baseline: eco-nolc, paper: false}
    - {treatment: eco-lc, baseline: krauss, paper: false}
    - {treatment: eco-nolc, baseline: krauss, paper: false}
    - {treatment: glosa, baseline: krauss, paper: false}
scenario: default
controllers: [eco-nolc, eco-lc, krauss, glosa]
seeds: 100
mprs: [0.7]
volumes_vphpl: [1300]
quick:
  seeds: 3
