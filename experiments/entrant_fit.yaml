# How SUMO's drivers enter a lane, and the ramped entrant model fitted to it
# (ecolc_eval.studies.entrant_fit): eco-nolc runs with their ground truth on the calibration
# seeds 601-640 (the command refuses the evaluation seeds and 401-500).
name: entrant_fit
description: "lane entries of SUMO's drivers and the ramped entrant fit, seeds 601-640"
study:
  kind: entrant_fit
  order: 134
  title: "The ramped entrant model, fitted on seeds 601-640"
  arguments: {runs_dir: runs/entrant_fit}
