# Dense vs banded (localized) traffic UKF against SUMO truth (ecolc_eval.studies.filter_study,
# docs/method.md "Localized filtering"): one estimation-only accuracy run per seed, every
# filter configuration on the same SUMO run; pooled RMSEs and the paired per-seed change.
# Calibration seeds 301-320 with the spread variants (kappa = 100, a rotated square root).
name: filter_calibration_spread
description: "banded vs dense UKF and the spread variants, calibration seeds 301-320"
study:
  kind: filter
  order: 121
  title: "The UKF's sigma-point spread, calibration seeds 301-320"
  arguments: {seeds: "301-320", spread: true}
