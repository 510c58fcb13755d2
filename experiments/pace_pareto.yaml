# Keeping pace: road-load energy vs travel time over the MPC's pace weight
# (mpc.pace_weight; traction objective, probabilistic cut-in, the shipped lane-change model)
# for eco-nolc and eco-lc, Krauss and GLOSA as points; evaluation seeds 1-20,
# 1300 veh/h/lane, 70 % MPR. The default weight (10) was chosen on seeds 201-210
# (experiments/pace_tuning.yaml), not here; nothing is chosen from this grid.
# The main grid is the shipped defaults (pace weight 10, no node parameter set), the same
# runs as experiments/combined_default.yaml (one cache entry each); more_seeds adds the
# other weights for the two MPC controllers only (Krauss and GLOSA do not read it).
# ecolc_eval.studies.pareto reads a run without mpc.pace_weight as the shipped default.
name: pace_pareto
description: "energy vs travel time over the pace weight, seeds 1-20"
study:
  kind: pareto
  command: >-
    python -m ecolc_eval.sweep experiments/pace_pareto.yaml --workers 2 --output results/pace_pareto_runs.json &&
    python -m ecolc_eval.studies.pareto results/pace_pareto_runs.json --out results/pace_pareto
scenario: default
controllers: [eco-nolc, eco-lc, krauss, glosa]
seeds: 20
mprs: [0.7]
volumes_vphpl: [1300]
more_seeds:
  - seeds: 20
    controllers: [eco-nolc, eco-lc]
    axes:
      node_params.ControllerNode.mpc.pace_weight: [5.0, 20.0, 0.0, 2.5]
quick:
  seeds: 3
  more_seeds:
    - seeds: 3
      controllers: [eco-nolc, eco-lc]
      axes:
        node_params.ControllerNode.mpc.pace_weight: [0.0]
