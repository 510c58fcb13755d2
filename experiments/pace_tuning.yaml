# Choosing the default of the MPC's pace term (mpc.pace_weight) on seeds disjoint from the
# evaluation seeds 1-20: 201-210. eco-nolc (traction objective) over the weight, Krauss as
# the reference; 1300 veh/h/lane, 70 % MPR. Chosen on eco-nolc (no LC-prediction
# confound; CPU did not allow eco-lc at every weight: eco-lc ran at 0 and 20 only, with
# controllers: [eco-lc] and weights [0.0, 20.0]). experiments/pace_pareto.yaml reports on
# seeds 1-20.
name: pace_tuning
description: "pace weight on tuning seeds 201-210 (not the evaluation seeds)"
study:
  kind: tuning
  command: >-
    python -m ecolc_eval.sweep experiments/pace_tuning.yaml --workers 2 --output results/pace_tuning_runs.json &&
    python -m ecolc_eval.studies.pareto results/pace_tuning_runs.json --out results/pace_tuning
scenario: default
controllers: [eco-nolc, krauss]
seeds: [201, 202, 203, 204, 205, 206, 207, 208, 209, 210]
mprs: [0.7]
volumes_vphpl: [1300]
node_params: {PredictorNode: {lane_change.threshold: 2.5}}
axes:
  node_params.ControllerNode.mpc.pace_weight: [0.0, 5.0, 10.0, 20.0]
quick:
  seeds: [201, 202]
