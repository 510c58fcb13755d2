# Dense vs banded (localized) traffic UKF against SUMO truth (ecolc_eval.studies.filter_study,
# docs/method.md "Localized filtering"): one estimation-only accuracy run per seed, every
# filter configuration on the same SUMO run; pooled RMSEs and the paired per-seed change.
# The evaluation seeds 1-20 with the chosen defaults and the spread variants; nothing is
# chosen here.
name: filter_evaluation
description: "banded vs dense UKF, evaluation seeds 1-20"
study:
  kind: filter
  order: 122
  title: "Banded vs dense UKF, evaluation seeds 1-20"
  arguments: {seeds: "1-20", spread: true}
