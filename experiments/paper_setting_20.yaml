# The paper's controller setting on the evaluation seeds 1-20 with the controller inside its
# safe set: the signed objective, a predicted cut-in replaces the leader, no pace term, the
# paper's lane-change model, queue-aware arrival off. Nothing is chosen from this grid.
name: paper_setting_20
description: "the paper's controller setting, seeds 1-20, 1300 veh/h/lane, 70 % MPR"
study:
  kind: runs
  command: >-
    python -m ecolc_eval.sweep experiments/paper_setting_20.yaml --workers 2 --output results/paper_setting_20_runs.json
scenario: default
controllers: [eco-nolc, eco-lc, krauss]
seeds: 20
mprs: [0.7]
volumes_vphpl: [1300]
node_params: {ControllerNode: {mpc.energy_objective: paper, mpc.cut_in_mode: replace, mpc.pace_weight: 0.0, mpc.queue_aware_arrival: false},
              PredictorNode: {lane_change.variant: paper, lane_change.threshold: 2.5}}
quick:
  seeds: 3
