# The ceiling of lane-change prediction by record and replay (ecolc_eval.studies.oracle_replay):
# eco-oracle's predictor is told the true lane changes of the next 6 s from the previous
# lockstep run of the same seed, pass after pass until told = lived.
# Shipped controller, evaluation seeds 1-20, series from eco-nolc's and eco-lc's runs,
# every told lane change fed to the cells (oracle mode full).
name: oracle
description: "oracle ceiling, shipped controller, seeds 1-20"
study:
  kind: oracle
  order: 140
  title: "The oracle ceiling of lane-change prediction, shipped controller, seeds 1-20"
