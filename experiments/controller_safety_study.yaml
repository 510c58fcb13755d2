# The controller's safety study on the shipped controller's 100 seed pairs: interventions by
# cause, the share of runs without any among the runs without a cut-in in front, paired
# energy and travel time, stops and minimum speed (ecolc_eval.studies.safety_study). It runs
# no simulation: it reads the runs file of experiments/shipped_default_100.yaml, which the
# same make reproduce writes before it (not under QUICK: that study is not run then).
name: controller_safety_study
description: "safety interventions and paired energy/time of the shipped controller, seeds 1-100"
study:
  kind: safety
  order: 111
  title: "The controller's safety study, shipped controller, 100 seed pairs"
  arguments:
    runs: "{results}/shipped_default_100_runs.json"
