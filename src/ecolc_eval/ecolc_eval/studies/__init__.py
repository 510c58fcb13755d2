"""The registry of studies and every study beyond a plain sweep.

* :mod:`ecolc_eval.studies.experiments` — the registry (``experiments/*.yaml`` and their ``study:``);
* :mod:`ecolc_eval.studies.pareto` — energy vs travel time over a controller parameter;
* :mod:`ecolc_eval.studies.accuracy` — estimation and prediction accuracy against SUMO,
  experiment (vii); with :mod:`ecolc_eval.studies.accuracy_run` (one run) and
  :mod:`ecolc_eval.studies.accuracy_metrics` (its pure measures);
* :mod:`ecolc_eval.studies.filter_study` — the dense vs the banded UKF against SUMO truth;
* :mod:`ecolc_eval.studies.calibrate_lc` — the lane-change model's calibration, on seeds
  disjoint from the evaluation seeds; with :mod:`ecolc_eval.studies.lc_runs` (its recorded
  runs), :mod:`ecolc_eval.studies.lc_replay` (open-loop replay and per-event scores),
  :mod:`ecolc_eval.studies.lc_diagnose` (why in-front predictions are false) and
  :mod:`ecolc_eval.studies.lc_closed_loop` (per-event scores on the evaluation seeds);
* :mod:`ecolc_eval.studies.calibrate_mandatory` — the mandatory lane-change model per world;
* :mod:`ecolc_eval.studies.entrant_fit` — how SUMO's drivers enter a lane, the ramped entrant;
* :mod:`ecolc_eval.studies.oracle_replay` — the ceiling of lane-change prediction (told the truth);
* :mod:`ecolc_eval.studies.world_study` — the worlds with mandatory lane changes: the oracle's
  ceiling and eco-lc's gain per world, from the pre-declared ``worlds_*`` studies' results;
  with :mod:`ecolc_eval.studies.cut_in_braking` (the CAV's braking energy after each cut-in);
* :mod:`ecolc_eval.studies.safety_study` — the controller's safety interventions;
* :mod:`ecolc_eval.studies.reference_change` — the same runs made by two versions of the code;
* :mod:`ecolc_eval.studies.command_studies` — the registry's studies that run one of the commands
  above, and their command lines.

A module above with a command line of its own is run as a study of the registry
(``python -m ecolc_eval.reproduce --only NAME``, the arguments in ``experiments/NAME.yaml``);
its ``python -m`` line is what the registry calls.
"""
