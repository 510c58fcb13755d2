# The paper's lane-change model (threshold 2.5) in closed loop on the evaluation seeds 1-20
# (ecolc_eval.studies.lc_closed_loop), written into results/lc_calibration.json under
# closed_loop.runs.merged_controller_paper; the eco-nolc baseline is lc_closed_loop's.
name: lc_closed_loop_paper
description: "the paper's lane-change model in closed loop, seeds 1-20"
study:
  kind: lc_closed_loop
  order: 132
  title: "The paper's lane-change model in closed loop, seeds 1-20"
  output: lc_calibration.json
  arguments: {variants: [paper], label: merged_controller_paper, runs_dir: runs/lc_eval}
