# The ceiling of lane-change prediction by record and replay (ecolc_eval.studies.oracle_replay):
# eco-oracle's predictor is told the true lane changes of the next 6 s from the previous
# lockstep run of the same seed, pass after pass until told = lived.
# The paper's controller and LC model (--setting paper), evaluation seeds 1-20, from
# eco-nolc's runs.
name: oracle_paper
description: "oracle ceiling, the paper's controller, seeds 1-20"
study:
  kind: oracle
  order: 142
  title: "The oracle ceiling of lane-change prediction, the paper's controller, seeds 1-20"
  arguments: {setting: paper, starts: [eco-nolc]}
