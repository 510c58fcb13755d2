# Experiment (vii), the paper's Table tablestateperf and beyond: the accuracy of the
# estimator (UKF) and of the prediction (standard vs modified PW with SUMO's true lane
# changes, and with the LC model's own) against SUMO truth; seeds 1-10 with the six flow
# sets in turn (ecolc_eval.studies.accuracy says what is measured). Not a node-graph run:
# SUMO drives every vehicle and the cores the nodes wrap are called directly. make reproduce
# runs it after the sweep (QUICK: its own --quick variant); REPORT.md's table (vii) is read
# from results/accuracy.json. Nothing is chosen here.
name: accuracy
description: "(vii) estimation and prediction accuracy against SUMO"
study:
  kind: accuracy
  order: 110
  title: "Estimation and prediction accuracy against SUMO (vii)"
