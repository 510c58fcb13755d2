"""An experiment's results document: the content of ``results/<experiment>.json``.

Layout (plain JSON)::

    experiment, roman, title, kind, grid_file, quick, x_key, x_label, x_scale
    n_runs, n_ok, n_valid, failed: [{label, error, out_dir}]
    points: [{controller, x, label, n_runs, n_ok, n_valid, seeds,
              metrics: {name: {mean, std, n, seeds, values}}}]
    comparisons: [{x, treatment, baseline, paper, n_pairs_expected,
                   metrics: {name: {mean, std, n, seeds, change_pct, treatment, baseline}}}]
    runs: [...]   # trajectory experiment only: per recorded run, its track and cut-ins

``std`` is the sample standard deviation over the seeds (the paper's error bars);
``change_pct`` is per identical-seed pair ``100 (treatment / baseline - 1)``.
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

from ecolc_eval.stats.analysis import paired_changes, point_stats
from ecolc_eval.studies.experiments import Experiment, normalise
from ecolc_eval.runner.metrics import read_document

#: Where the bridge's summary lists the lane changes in front of the CAV.
CUT_INS_KEY = "cut_ins"


def build_document(experiment: Experiment, outcomes: Sequence, quick: bool) -> dict:
    """Statistics and paired comparisons of one experiment's outcomes."""
    points = point_stats(outcomes, experiment.x_key)
    comparisons = []
    for comparison in experiment.comparisons:
        for row in paired_changes(outcomes, comparison.treatment, comparison.baseline,
                                  experiment.x_key, normalise):
            comparisons.append({**row, "paper": comparison.paper})
    document = {
        "experiment": experiment.name, "roman": experiment.roman, "title": experiment.title,
        "kind": experiment.kind, "grid_file": experiment.grid_file, "quick": quick,
        "x_key": experiment.x_key, "x_label": experiment.x_label, "x_scale": experiment.x_scale,
        "n_runs": len(outcomes), "n_ok": sum(o.ok for o in outcomes),
        "n_valid": sum(p["n_valid"] for p in points),
        "failed": [{"label": o.config.label(), "error": o.error, "out_dir": str(o.out_dir)}
                   for o in outcomes if not o.ok],
        "points": points, "comparisons": comparisons,
    }
    if experiment.kind == "trajectory":
        document["plot_seed"] = experiment.plot_seed
        document["runs"] = [trajectory_run(o, keep_track=o.config.seed == experiment.plot_seed)
                            for o in outcomes if o.ok]
        document["cut_in_prediction"] = cut_in_totals(document["runs"])
    return document


def cut_in_totals(runs: Sequence[dict]) -> dict:
    """Sums of the per-run cut-in prediction scores, per controller."""
    totals: dict[str, dict] = {}
    for run in runs:
        scores = run.get("cut_in_scores") or {}
        entry = totals.setdefault(run["controller"], {"runs": 0})
        entry["runs"] += 1
        for key, value in scores.items():
            entry[key] = entry.get(key, 0) + value
    return totals


def trajectory_run(outcome, keep_track: bool = True) -> dict:
    """One recorded run: cut-ins, main metrics, cut-in prediction scores and (if
    ``keep_track``) the CAV's track from the bag."""
    from ecolc_eval.report.trajectory import cut_in_scores, read_track

    summary = (read_document(outcome.out_dir) or {}).get("summary") or {}
    bag = Path(outcome.out_dir) / "bag"
    run = {"controller": outcome.config.controller, "seed": outcome.config.seed,
           "label": outcome.config.label(), "cut_ins": list(summary.get(CUT_INS_KEY) or []),
           "segment_m": summary.get("segment_m"),
           **{k: outcome.metrics.get(k) for k in ("energy_road_load_J", "energy_battery_consumed_J",
                                                   "travel_time_s", "stops",
                                                   "lane_changes_in_front")}}
    try:
        track = read_track(bag)
    except (OSError, ValueError) as exc:
        track, run["track_error"] = {}, f"{type(exc).__name__}: {exc}"
    run["cut_in_scores"] = cut_in_scores(track.get("prediction") or {}, run["cut_ins"]) \
        if track else None
    run["solve_time_s"] = track.get("solve_time_s", [])
    run["track"] = track if keep_track else {}
    if keep_track:
        run["out_dir"] = str(outcome.out_dir)     # its bag: the time-space figure
    return run
