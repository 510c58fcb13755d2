# PRE-DECLARED (fixed before its first run; results in results/worlds/, REPORT "Worlds with
# mandatory lane changes"): the ceiling of cut-in foresight in a world with mandatory
# lane changes (a bus stop in the slow lane; scenarios/bus_stop.yaml), with
#   the shipped controller and LC model (the code's defaults).
# Fixed before any run of this file: 70 % MPR, the world's own volumes, fresh seeds 401-500
# that no other shipped grid uses; calibration of the predictor for this world, if any, on
# seeds 601-640 only, and the power check (`python -m ecolc_eval.stats.power` on those seeds) decides
# whether 100 pairs resolve a 2 % change of either energy measure (raw segment traction and
# the energy at equal boundary states); if not, seeds from 501 on are added before the runs.
# Power check, made before any run of this file (eco-lc vs eco-nolc, shipped controller,
# calibration seeds 601-620, 70 % MPR): paired sd 14.15 pp of the raw segment traction and
# 11.91 pp at equal boundary states, so 195 and 139 pairs resolve a 2 pp half-width;
# the sweep below therefore runs seeds 401-595 (195 pairs). The ceiling (eco-oracle vs eco-nolc)
# varies far less (paired sd 4.0 pp in the paper's world, seeds 1-20: 18 pairs for 2 pp), so
# the oracle runs seeds 401-500.
# Compared on identical seeds: eco-nolc vs krauss, eco-lc vs eco-nolc; the ceiling (eco-oracle
# vs eco-nolc) and the capture ratio come from the oracle on its seeds 401-500 (with its own
# eco-nolc and eco-lc runs there):
name: worlds_bus_stop_shipped
description: "pre-declared: a bus stop in the slow lane, shipped controller, 70 % MPR, seeds 401-595"
study:
  kind: pre_declared
  command: >-
    python -m ecolc_eval.studies.oracle_replay --starts eco-nolc --scenario scenarios/bus_stop.yaml --oracle-mode cut_ins --seeds $(seq 401 500) --workers 2 --out results/worlds/bus_stop_shipped_oracle.json --report '' &&
    python -m ecolc_eval.sweep experiments/worlds_bus_stop_shipped.yaml --workers 2 --output results/worlds/bus_stop_shipped_runs.json
scenario: scenarios/bus_stop.yaml
controllers: [krauss, eco-nolc, eco-lc]
seeds: [401, 402, 403, 404, 405, 406, 407, 408, 409, 410, 411, 412, 413, 414, 415, 416, 417, 418, 419, 420,
        421, 422, 423, 424, 425, 426, 427, 428, 429, 430, 431, 432, 433, 434, 435, 436, 437, 438, 439, 440,
        441, 442, 443, 444, 445, 446, 447, 448, 449, 450, 451, 452, 453, 454, 455, 456, 457, 458, 459, 460,
        461, 462, 463, 464, 465, 466, 467, 468, 469, 470, 471, 472, 473, 474, 475, 476, 477, 478, 479, 480,
        481, 482, 483, 484, 485, 486, 487, 488, 489, 490, 491, 492, 493, 494, 495, 496, 497, 498, 499, 500,
        501, 502, 503, 504, 505, 506, 507, 508, 509, 510, 511, 512, 513, 514, 515, 516, 517, 518, 519, 520,
        521, 522, 523, 524, 525, 526, 527, 528, 529, 530, 531, 532, 533, 534, 535, 536, 537, 538, 539, 540,
        541, 542, 543, 544, 545, 546, 547, 548, 549, 550, 551, 552, 553, 554, 555, 556, 557, 558, 559, 560,
        561, 562, 563, 564, 565, 566, 567, 568, 569, 570, 571, 572, 573, 574, 575, 576, 577, 578, 579, 580,
        581, 582, 583, 584, 585, 586, 587, 588, 589, 590, 591, 592, 593, 594, 595]
mprs: [0.7]
record: true                  # bags: the braking after each cut-in comes from the CAV's track
quick:
  seeds: 3
