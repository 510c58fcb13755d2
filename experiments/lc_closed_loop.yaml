# The calibrated lane-change model in closed loop on the evaluation seeds 1-20
# (ecolc_eval.studies.lc_closed_loop): per-event in-front recall and precision and the paired
# eco-lc vs eco-nolc energy, written into results/lc_calibration.json under
# closed_loop.runs.final. Nothing is fitted here.
name: lc_closed_loop
description: "the fitted lc2013 model vs eco-nolc in closed loop, seeds 1-20"
study:
  kind: lc_closed_loop
  order: 131
  title: "The fitted lane-change model in closed loop, seeds 1-20"
  output: lc_calibration.json
  arguments: {variants: [lc2013, eco-nolc], label: final, runs_dir: runs/lc_eval}
