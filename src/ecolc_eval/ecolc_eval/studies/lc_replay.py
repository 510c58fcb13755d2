"""Open-loop replay of the predictor over a recorded run, and per-event cut-in scores.

:func:`load_run` reads a recorded closed-loop run (MCAP bag + bridge summary): per
``/traffic/estimate`` the predictor's inputs as the predictor node had them (the latest
``/v2v``, ``/ego/state`` and ``/spat`` before it, in bag order), the true cut-ins in front
of the CAV (bridge summary ``cut_ins``) and what the recorded predictor said.
:func:`replay` re-runs only :class:`ecolc_predictor.predictor_cycle.PredictorCycle` (the node's own
code path) with other lane-change parameters over those inputs; this is cheap, so the
calibration can try many parameter sets on runs recorded once. (The CAV's trajectory is
the recorded one: a different predictor would have moved the CAV differently; the
calibration is open loop, the closed-loop check is ``closed_loop`` in
``results/lc_calibration.json``.)

Scores (:func:`in_front_scores`): a true cut-in at ``t`` (position ``x``) is
*anticipated* when a prediction issued between ``t - lead_max_s`` and ``t - lead_min_s``
(2-6 s before) had a lane change in front of the CAV predicted within ``tol_s`` (2 s) of
``t`` and within ``tol_cells`` (1) cells of ``x``; a predicted in-front change is
*confirmed* when a true cut-in lies within those tolerances of it (all cycles count, a
change repeated over cycles counts each time). recall = anticipated / true, precision =
confirmed / predicted, F1 their harmonic mean, ``median_lead_s`` the median over
anticipated cut-ins of the earliest qualifying prediction's lead.
"""
from __future__ import annotations

import json
import math
import statistics
from dataclasses import dataclass, field
from pathlib import Path
from typing import List, Optional, Sequence

from ecolc_model.grid import CellGrid
from ecolc_model.params import CellModelParams, LaneChangeParams
from ecolc_common.ego_conv import ego_state
from ecolc_model.ego import EgoState
from ecolc_predictor.predictor_cycle import EstimateInput, PredictorCycle
from ecolc_model.preceding import SOURCE_PREDICTED_CUT_IN
from ecolc_predictor.predictor_core import PredictorSettings
from ecolc_model.road_layout import RoadLayout

LEAD_MIN_S, TOL_S, TOL_CELLS = 2.0, 2.0, 1
LEAD_MAX_S = LaneChangeParams().horizon_s       # a prediction reaches up to the lane-change horizon
NEAR_S = 3.0    # lead split of the event probability (precision near / far)


@dataclass
class CycleInputs:
    est: EstimateInput
    v2v: list
    v2v_stamp_s: Optional[float]
    ego: Optional[EgoState]
    spat: object


@dataclass
class RecordedRun:
    name: str
    seed: int
    cycles: List[CycleInputs]
    cut_ins: List[dict]
    recorded_predictions: List[tuple] = field(default_factory=list)   # (stamp, n events, n in front)
    cell_length_m: float = 15.0
    metrics: dict = field(default_factory=dict)
    lane_changes: List[dict] = field(default_factory=list)   # every true lane change (lane_changes.json)


@dataclass
class Predicted:
    """What one replay produced: per cycle the in-front events and the planned cut-in."""
    in_front: List[tuple]            # (stamp, predicted time, position, probability, by a CV, mandatory)
    n_cycles: int = 0
    n_events: int = 0
    cut_in_cycles: int = 0
    into_lane_past_end: int = 0      # predicted changes into a lane at or past its end (the world's)
    mandatory: List[tuple] = field(default_factory=list)   # every predicted mandatory change, as in_front


def _stamp(header) -> float:
    return header.stamp.sec + header.stamp.nanosec * 1e-9


def load_run(run_dir: Path) -> RecordedRun:
    """The predictor's inputs per estimate, the true cut-ins and the recorded predictions."""
    from rclpy.serialization import deserialize_message

    from ecolc_bag.bag_reader import BagReader
    from ecolc_common.spat_conv import spat_intervals
    from ecolc_model.reports import V2VReport
    from ecolc_msgs.msg import EgoState, SPaT, TrafficPrediction, TrafficState, V2VArray

    run_dir = Path(run_dir)
    summary = json.loads((run_dir / "summary.json").read_text())
    metrics = json.loads((run_dir / "metrics.json").read_text()).get("metrics", {})
    types = {"/traffic/estimate": TrafficState, "/v2v": V2VArray, "/ego/state": EgoState, "/spat": SPaT,
             "/traffic/prediction": TrafficPrediction}
    v2v, v2v_stamp, ego, spat = [], None, None, None
    cycles: List[CycleInputs] = []
    recorded = []
    dx = 15.0
    for m in BagReader(run_dir / "bag").messages(topics=list(types)):
        try:
            msg = deserialize_message(m.data, types[m.topic])
        except Exception:  # noqa: BLE001 - a bag recorded with an older message definition
            if m.topic == "/traffic/prediction":
                continue      # informational only (the recorded predictor's output)
            raise
        if m.topic == "/v2v":
            v2v_stamp = _stamp(msg.header)
            v2v = [V2VReport.from_msg(r, r.stamp.sec + r.stamp.nanosec * 1e-9) for r in msg.reports]
        elif m.topic == "/ego/state":
            ego = ego_state(msg)      # the predictor node's own conversion
        elif m.topic == "/spat":
            parsed = spat_intervals(msg, _stamp(msg.header))
            if parsed is not None:
                spat = parsed
        elif m.topic == "/traffic/estimate":
            dx = float(msg.cell_length_m)
            grid = CellGrid(int(msg.n_lanes), int(msg.n_cells), dx, float(msg.origin_m))
            est = EstimateInput(_stamp(msg.header), grid, list(msg.density_veh_per_m), list(msg.speed_mps),
                                list(msg.speed_var))
            cycles.append(CycleInputs(est, v2v, v2v_stamp, ego, spat))
        elif m.topic == "/traffic/prediction":
            recorded.append((_stamp(msg.header), len(msg.lane_changes),
                             sum(bool(e.in_front_of_ego) for e in msg.lane_changes)))
    changes_file = run_dir / "lane_changes.json"
    changes = json.loads(changes_file.read_text()) if changes_file.is_file() else []
    return RecordedRun(run_dir.name, int(summary.get("seed", -1)), cycles, list(summary.get("cut_ins", [])),
                       recorded, dx, metrics, list(changes))


#: The replay starts this long before the CAV's first state (only predictions while the
#: CAV drives are scored; earlier cycles only carry the benefit memory, which LC2013
#: builds within about a second). CPU: it roughly halves the cost of a replay.
WARMUP_S = 10.0


def replay(run: RecordedRun, lc: LaneChangeParams, cell: CellModelParams = CellModelParams(),
           settings: PredictorSettings = PredictorSettings(), period_s: float = 1.0,
           warmup_s: Optional[float] = WARMUP_S, road: RoadLayout = RoadLayout(),
           world_road: Optional[RoadLayout] = None) -> Predicted:
    """Re-run the predictor node's cycle over the recorded inputs (from ``warmup_s``
    before the CAV's first state; None: from the first estimate, as the node did), the
    predictor told the lanes that end ``road``; ``world_road`` (default ``road``): the
    world's own, against which ``into_lane_past_end`` is counted."""
    cycle = PredictorCycle(cell, lc, settings, period_s, road)
    world_road = road if world_road is None else world_road
    out = Predicted([])
    t_start = -math.inf
    if warmup_s is not None:
        t_ego = [c.ego.time_s for c in run.cycles if c.ego is not None]
        t_start = (min(t_ego) - warmup_s) if t_ego else math.inf
    for c in run.cycles:
        if c.est.t_s < t_start - 1e-9:
            continue
        res = cycle.run(c.est, c.v2v, c.v2v_stamp_s, c.ego, spat=c.spat)
        pred = res.prediction
        if pred is None:
            continue
        out.n_cycles += 1
        out.n_events += len(pred.events)
        out.in_front += [(pred.t0_s, ev.time_s, ev.position_m, ev.probability, bool(ev.vehicle_id),
                          bool(ev.mandatory)) for ev, f in zip(pred.events, pred.in_front_of_ego) if f]
        if not world_road.empty:
            out.into_lane_past_end += sum(ev.position_m >= world_road.end_m(ev.to_lane) for ev in pred.events)
        out.mandatory += [(pred.t0_s, ev.time_s, ev.position_m, ev.probability, bool(ev.vehicle_id), True)
                          for ev in pred.events if ev.mandatory]
        cut_in = getattr(pred, "cut_in", None)
        if ((pred.preceding is not None and (pred.preceding.source == SOURCE_PREDICTED_CUT_IN).any())
                or (cut_in is not None and (cut_in.source == SOURCE_PREDICTED_CUT_IN).any())):
            out.cut_in_cycles += 1
    return out


@dataclass
class Counts:
    true: int = 0
    anticipated: int = 0
    predicted: int = 0
    confirmed: int = 0
    runs: int = 0
    cut_in_cycles: int = 0
    cycles: int = 0
    leads_s: List[float] = field(default_factory=list)
    # predicted / confirmed in-front changes with lead < NEAR_S and >= NEAR_S
    near: List[int] = field(default_factory=lambda: [0, 0])
    far: List[int] = field(default_factory=lambda: [0, 0])
    # the same for CVs' changes only, and predicted / confirmed of located vehicles
    near_cv: List[int] = field(default_factory=lambda: [0, 0])
    far_cv: List[int] = field(default_factory=lambda: [0, 0])
    located: List[int] = field(default_factory=lambda: [0, 0])
    # predicted / confirmed in-front mandatory changes of CVs and of located vehicles
    mandatory_cv: List[int] = field(default_factory=lambda: [0, 0])
    mandatory_located: List[int] = field(default_factory=lambda: [0, 0])
    into_lane_past_end: int = 0

    def add(self, other: "Counts") -> None:
        for name in ("near", "far", "near_cv", "far_cv", "located", "mandatory_cv", "mandatory_located"):
            setattr(self, name, [a + b for a, b in zip(getattr(self, name), getattr(other, name))])
        for name in ("true", "anticipated", "predicted", "confirmed", "runs", "cut_in_cycles", "cycles",
                     "into_lane_past_end"):
            setattr(self, name, getattr(self, name) + getattr(other, name))
        self.leads_s += other.leads_s

    def as_dict(self) -> dict:
        recall = self.anticipated / self.true if self.true else 0.0
        precision = self.confirmed / self.predicted if self.predicted else 0.0
        f1 = 2 * recall * precision / (recall + precision) if recall + precision > 0 else 0.0
        return {"in_front_recall": recall, "in_front_precision": precision, "in_front_f1": f1,
                "median_lead_s": statistics.median(self.leads_s) if self.leads_s else None,
                "false_in_front_per_run": (self.predicted - self.confirmed) / self.runs if self.runs else 0.0,
                "cycles_with_cut_in_leader": self.cut_in_cycles, "prediction_cycles": self.cycles,
                "true_cut_ins": self.true, "anticipated": self.anticipated,
                "predicted_in_front": self.predicted, "confirmed": self.confirmed, "runs": self.runs,
                "precision_lead_below_3s": self.near[1] / self.near[0] if self.near[0] else None,
                "precision_lead_3s_plus": self.far[1] / self.far[0] if self.far[0] else None,
                "precision_cv_lead_below_3s": self.near_cv[1] / self.near_cv[0] if self.near_cv[0] else None,
                "precision_cv_lead_3s_plus": self.far_cv[1] / self.far_cv[0] if self.far_cv[0] else None,
                "precision_located": self.located[1] / self.located[0] if self.located[0] else None,
                "predicted_located": self.located[0],
                "predicted_mandatory_cv": self.mandatory_cv[0], "confirmed_mandatory_cv": self.mandatory_cv[1],
                "predicted_mandatory_located": self.mandatory_located[0],
                "confirmed_mandatory_located": self.mandatory_located[1],
                "predicted_into_lane_past_end": self.into_lane_past_end}


def _near(t_pred: float, x_pred: float, t_true: float, x_true: float, dx: float, tol_s: float,
          tol_cells: int) -> bool:
    return (abs(t_pred - t_true) <= tol_s + 1e-9
            and abs(math.floor(x_pred / dx) - math.floor(x_true / dx)) <= tol_cells)


def in_front_scores(in_front: Sequence[tuple], cut_ins: Sequence[dict], dx: float = 15.0, *,
                    lead_min_s: float = LEAD_MIN_S, lead_max_s: float = LEAD_MAX_S, tol_s: float = TOL_S,
                    tol_cells: int = TOL_CELLS, min_probability: float = 0.0,
                    vehicle_length_m: float = 5.0) -> Counts:
    """Counts of one run (module docstring). ``in_front``: (stamp, time, front-bumper
    position[, p]); a true cut-in's ``position_m`` (the bridge's CAV position + gap, the
    entrant's rear bumper) is moved by ``vehicle_length_m`` to its front bumper."""
    preds = [p for p in in_front if (p[3] if len(p) > 3 else 1.0) >= min_probability]
    c = Counts(true=len(cut_ins), predicted=len(preds), runs=1)
    for ci in cut_ins:
        t, x = float(ci["time_s"]), float(ci["position_m"]) + vehicle_length_m
        leads = [t - p[0] for p in preds
                 if lead_min_s - 1e-9 <= t - p[0] <= lead_max_s + 1e-9
                 and _near(p[1], p[2], t, x, dx, tol_s, tol_cells)]
        if leads:
            c.anticipated += 1
            c.leads_s.append(max(leads))
    for p in preds:
        hit = any(_near(p[1], p[2], float(ci["time_s"]), float(ci["position_m"]) + vehicle_length_m,
                        dx, tol_s, tol_cells) for ci in cut_ins)
        c.confirmed += hit
        near = p[1] - p[0] < NEAR_S
        measured = p[4] if len(p) > 4 else True
        buckets = [c.near if near else c.far, (c.near_cv if near else c.far_cv) if measured else c.located]
        if len(p) > 5 and p[5]:
            buckets.append(c.mandatory_cv if measured else c.mandatory_located)
        for bucket in buckets:
            bucket[0] += 1
            bucket[1] += hit
    return c


def score_runs(runs: Sequence[RecordedRun], lc: LaneChangeParams, *, road: RoadLayout = RoadLayout(),
               world_road: Optional[RoadLayout] = None, **kw) -> Counts:
    """Replay every run (the predictor told the lanes that end ``road``; ``world_road``:
    the world's, for ``into_lane_past_end``) and add up its in-front counts."""
    total = Counts()
    for run in runs:
        pred = replay(run, lc, road=road, world_road=world_road)
        c = in_front_scores(pred.in_front, run.cut_ins, run.cell_length_m, **kw)
        c.cut_in_cycles, c.cycles = pred.cut_in_cycles, pred.n_cycles
        c.into_lane_past_end = pred.into_lane_past_end
        total.add(c)
    return total
