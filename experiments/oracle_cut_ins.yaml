# The ceiling of lane-change prediction by record and replay (ecolc_eval.studies.oracle_replay):
# eco-oracle's predictor is told the true lane changes of the next 6 s from the previous
# lockstep run of the same seed, pass after pass until told = lived.
# The clean ceiling of cut-in foresight (oracle mode cut_ins: only the told cut-ins in front
# of the CAV), shipped controller, evaluation seeds 1-20, from eco-nolc's runs, two passes.
name: oracle_cut_ins
description: "oracle ceiling of cut-in foresight, shipped controller, seeds 1-20"
study:
  kind: oracle
  order: 141
  title: "The oracle ceiling of cut-in foresight, shipped controller, seeds 1-20"
  arguments:
    seeds: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20]
    passes: 2
    starts: [eco-nolc]
    oracle_mode: cut_ins
