# Dense vs banded (localized) traffic UKF against SUMO truth (ecolc_eval.studies.filter_study,
# docs/method.md "Localized filtering"): one estimation-only accuracy run per seed, every
# filter configuration on the same SUMO run; pooled RMSEs and the paired per-seed change.
# Calibration seeds 301-320 with the localization grid (band, group and halo cells) the
# banded filter's defaults were chosen from; never the evaluation seeds.
name: filter_calibration
description: "banded vs dense UKF and the localization grid, calibration seeds 301-320"
study:
  kind: filter
  order: 120
  title: "The localized UKF's grid, calibration seeds 301-320"
  arguments: {seeds: "301-320", grid: true}
