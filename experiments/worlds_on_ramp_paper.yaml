# PRE-DECLARED (fixed before its first run; results in results/worlds/, REPORT "Worlds with
# mandatory lane changes"): the ceiling of cut-in foresight in a world with mandatory
# lane changes (an on-ramp joining the slow lane 200 m before the signal; scenarios/on_ramp.yaml), with
#   the paper's controller (signed objective, a predicted cut-in replaces the leader, no pace
#   term) and its LC model at the paper's threshold (oracle_replay --setting paper).
# Fixed before any run of this file: 70 % MPR, the world's own volumes, fresh seeds 401-500
# that no other shipped grid uses; calibration of the predictor for this world, if any, on
# seeds 601-640 only, and the power check (`python -m ecolc_eval.stats.power` on those seeds) decides
# whether 100 pairs resolve a 2 % change of either energy measure (raw segment traction and
# the energy at equal boundary states); if not, seeds from 501 on are added before the runs.
# Power check, made before any run of this file (eco-lc vs eco-nolc, shipped controller,
# calibration seeds 601-620, 70 % MPR): paired sd 11.64 pp of the raw segment traction and
# 9.47 pp at equal boundary states, so 133 and 89 pairs resolve a 2 pp half-width;
# the sweep below therefore runs seeds 401-533 (133 pairs). The ceiling (eco-oracle vs eco-nolc)
# varies far less (paired sd 4.0 pp in the paper's world, seeds 1-20: 18 pairs for 2 pp), so
# the oracle runs seeds 401-500.
# Compared on identical seeds: eco-nolc vs krauss, eco-lc vs eco-nolc; the ceiling (eco-oracle
# vs eco-nolc) and the capture ratio come from the oracle on its seeds 401-500 (with its own
# eco-nolc and eco-lc runs there):
name: worlds_on_ramp_paper
description: "pre-declared: an on-ramp joining the slow lane 200 m before the signal, paper controller, 70 % MPR, seeds 401-533"
study:
  kind: pre_declared
  command: >-
    python -m ecolc_eval.studies.oracle_replay --starts eco-nolc --scenario scenarios/on_ramp.yaml --setting paper --oracle-mode cut_ins --seeds $(seq 401 500) --workers 2 --out results/worlds/on_ramp_paper_oracle.json --report '' &&
    python -m ecolc_eval.sweep experiments/worlds_on_ramp_paper.yaml --workers 2 --output results/worlds/on_ramp_paper_runs.json
scenario: scenarios/on_ramp.yaml
controllers: [krauss, eco-nolc, eco-lc]
seeds: [401, 402, 403, 404, 405, 406, 407, 408, 409, 410, 411, 412, 413, 414, 415, 416, 417, 418, 419, 420,
        421, 422, 423, 424, 425, 426, 427, 428, 429, 430, 431, 432, 433, 434, 435, 436, 437, 438, 439, 440,
        441, 442, 443, 444, 445, 446, 447, 448, 449, 450, 451, 452, 453, 454, 455, 456, 457, 458, 459, 460,
        461, 462, 463, 464, 465, 466, 467, 468, 469, 470, 471, 472, 473, 474, 475, 476, 477, 478, 479, 480,
        481, 482, 483, 484, 485, 486, 487, 488, 489, 490, 491, 492, 493, 494, 495, 496, 497, 498, 499, 500,
        501, 502, 503, 504, 505, 506, 507, 508, 509, 510, 511, 512, 513, 514, 515, 516, 517, 518, 519, 520,
        521, 522, 523, 524, 525, 526, 527, 528, 529, 530, 531, 532, 533]
mprs: [0.7]
record: true                  # bags: the braking after each cut-in comes from the CAV's track
node_params: {ControllerNode: {mpc.energy_objective: paper, mpc.cut_in_mode: replace, mpc.pace_weight: 0.0, mpc.queue_aware_arrival: false}, PredictorNode: {lane_change.variant: paper, lane_change.threshold: 2.5}}
quick:
  seeds: 3
