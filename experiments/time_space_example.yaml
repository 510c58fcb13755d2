# Recorded runs for the time-space figures in results/REPORT.md (experiment (vi)'s seed 1,
# not picked for its result): eco-lc and eco-nolc with the shipped controller, stated
# explicitly (traction objective, probabilistic cut-in, pace weight 10) and the shipped
# lane-change model.
name: time_space_example
description: "eco-lc and eco-nolc seed 1, shipped controller, recorded, for the time-space diagram"
study:
  kind: runs
  time_space: true    # results/time_space_eco_lc_seed1.png, time_space_eco_nolc_seed1.png
scenario: default
controllers: [eco-lc, eco-nolc]
seeds: [1]
mprs: [0.7]
volumes_vphpl: [1300]
node_params: {ControllerNode: {mpc.energy_objective: traction, mpc.cut_in_mode: probabilistic,
                               mpc.pace_weight: 10.0}}
record: true
