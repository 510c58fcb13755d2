# The world study (ecolc_eval.studies.world_study): the ceiling of cut-in foresight and
# eco-lc's capture of it in the worlds with mandatory lane changes (lane drop, bus stop,
# on-ramp), with the shipped controller and the paper's. It runs the command of every
# pre-declared file experiments/worlds_<world>_<setting>.yaml (the clean oracle on seeds
# 401-500 from eco-nolc, then the sweep with bags), then writes results/worlds.json and
# REPORT.md's section "Worlds with mandatory lane changes". Hours of CPU: not run by
# make reproduce; `python -m ecolc_eval.reproduce --only worlds` or `--all` runs it.
name: worlds
description: "the ceiling of cut-in foresight per world with mandatory lane changes, 70 % MPR, seeds from 401"
study:
  kind: world
  order: 150
  title: "Worlds with mandatory lane changes: the ceiling and the capture per world"
  output: worlds.json
  arguments:
    run: true
    results: "{results}"
