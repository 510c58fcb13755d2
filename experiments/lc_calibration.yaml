# The lane-change model's calibration (ecolc_eval.studies.calibrate_lc) on seeds 101-140,
# disjoint from the evaluation seeds: 40 recorded eco-lc runs, then open-loop replays of
# the predictor; fit seeds 101-130, the default chosen on the held-out seeds 131-140. Its
# results file keeps the closed-loop readings the lc_closed_loop studies add to it.
name: lc_calibration
description: "lane-change model calibration, seeds 101-140"
study:
  kind: lc_calibration
  order: 130
  title: "Calibration of the lane-change model, seeds 101-140"
  arguments: {runs_dir: runs/lc_calibration}
