# The mandatory lane-change model per world (ecolc_eval.studies.calibrate_mandatory): eco-lc
# runs on the calibration seeds 601-640 of the lane-drop and on-ramp worlds, replayed
# before and after the fit; fit seeds 601-630, held-out 631-640, never the evaluation seeds
# nor the world study's 401-500.
name: mandatory_calibration
description: "mandatory lane-change model per world, seeds 601-640"
study:
  kind: mandatory_calibration
  order: 133
  title: "Calibration of the mandatory lane-change model, lane drop and on-ramp, seeds 601-640"
  arguments: {worlds: [lane_drop, on_ramp], runs_dir: runs/mandatory_calibration}
