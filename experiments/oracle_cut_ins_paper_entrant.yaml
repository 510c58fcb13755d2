# The ceiling of lane-change prediction by record and replay (ecolc_eval.studies.oracle_replay):
# eco-oracle's predictor is told the true lane changes of the next 6 s from the previous
# lockstep run of the same seed, pass after pass until told = lived.
# The entrant model's reading on the calibration seeds 601-620 (results/entrant_reading/),
# which chose the ramped entrant; its documents stay out of REPORT.md's oracle section.
# Oracle mode cut_ins, mpc.entrant_model paper.
name: oracle_cut_ins_paper_entrant
description: "entrant reading: oracle mode cut_ins, paper entrant, seeds 601-620"
study:
  kind: oracle
  order: 150
  title: "Entrant reading: oracle mode cut_ins with the paper entrant, seeds 601-620"
  output: entrant_reading/oracle_cut_ins_paper_entrant.json
  report_section: false
  arguments:
    seeds: [601, 602, 603, 604, 605, 606, 607, 608, 609, 610, 611, 612, 613, 614, 615, 616, 617, 618, 619, 620]
    passes: 4
    starts: [eco-nolc]
    oracle_mode: cut_ins
    entrant_model: paper
    workers: 1
    runs_dir: runs/oracle_cal_paper_entrant
