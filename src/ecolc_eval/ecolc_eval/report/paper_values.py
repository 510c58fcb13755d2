"""The paper's published numbers ("Numerical results" of the paper, arXiv:2407.15004), as data.

Each value carries the sentence it comes from, so the report can quote its source.
Energy changes follow the paper's sign: negative = the method uses less energy than
its reference (the paper writes "-10.6 %" and calls 9.2 % a "benefit"); travel-time
changes are positive when the method is slower.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PaperValue:
    """One number (or short statement) of the paper and where it is stated."""
    value: float | None
    text: str          # how the paper states it, e.g. "-10.6 %"
    source: str        # section / figure of the paper


SPEED_CONTROL_VS_KRAUSS_PCT = PaperValue(
    -10.6, "-10.6 %", "Energy benefit of speed control with no LC prediction (Fig. picspeedcontrol)")
BEST_THRESHOLD = PaperValue(
    2.25, "2-2.5 (peak)", "LC model performance (Fig. picthreshold): 'values between 2 and 2.5 result "
    "in more energy efficiency'")
LOW_THRESHOLD = PaperValue(
    0.0, ">= 0 % (disadvantage possible)", "LC model performance: 'for threshold values of 0.5 and 1, "
    "the modified platform could result in disadvantage'")
VOLUME_1300_PCT = PaperValue(
    -9.2, "-9.2 %", "Energy benefits for various traffic volumes (Fig. picvarious_flows)")
BEST_VOLUME_VPHPL = PaperValue(
    1300.0, "1300 veh/h/lane", "Fig. picvarious_flows: '1300 ... has the highest energy benefit'")
BEST_MPR_PCT = PaperValue(
    -13.0, "-13 % (largest)", "Energy benefit for various MPRs (Fig. picMPR_benefit)")
MPR_AT_LEAST_60_PCT = PaperValue(
    -10.0, "< -10 % for every MPR >= 60 %", "Fig. picMPR_benefit: 'more than 10% energy benefits for "
    "all MPRs over 60%'")
MPR_10_PCT = PaperValue(
    0.0, "about 0 % (minor)", "Fig. picMPR_benefit: 'minor energy benefit for MPRs close to 10%'")
TRAVEL_TIME_PCT = PaperValue(
    1.2, "+1.2 % (mean over volumes)", "Travel time assessment (Fig. traveltflows)")
TRAJECTORY_EXAMPLE_PCT = PaperValue(
    -22.0, "-22 % (a favourable scenario)", "Trajectory comparison (Fig. trajectory)")
TRAJECTORY_ARRIVAL_S = PaperValue(
    -0.5, "0.5 s earlier", "Trajectory comparison: 'arrives at the end ... 0.5 seconds earlier'")
COMPUTE_PER_STEP_S = PaperValue(
    0.14, "0.14 s per 0.5 s step", "Method implementation process: 'average processing time is "
    "0.14 seconds per time step'")
#: 150 Wh/km of an EV over the 700 m segment (the paper's plausibility check, traction
#: estimate "slightly lower" than this).
EV_SEGMENT_ENERGY_J = PaperValue(
    150.0 * 3600.0 * 0.7, "<= 378 kJ (150 Wh/km x 0.7 km)", "Energy benefit for various MPRs: "
    "'EV's approximate energy consumption is about 150 Wh/km'")

#: Prediction RMSE table (docs/method.md, Evaluation protocol): (quantity, cells, unit, standard PW, modified PW).
RMSE_TABLE = (
    ("density", "all cells", "veh/cell", 0.49, 0.465),
    ("density", "LC cells", "veh/cell", 0.76, 0.61),
    ("speed", "all cells", "m/s", 3.89, 3.82),
    ("speed", "LC cells", "m/s", 3.06, 2.93),
)
