"""The ceiling of lane-change prediction: an oracle by record and replay.

    python -m ecolc_eval.studies.oracle_replay [--seeds 1 2 ... 20] [--passes 4] [--workers 2]
                                       [--starts eco-nolc eco-lc] [--setting shipped|paper]
                                       [--oracle-mode full|cut_ins|both] [--entrant-model paper|ramped]
                                       [--scenario scenarios/X.yaml]
                                       [--runs-dir runs/oracle] [--out results/oracle.json]
                                       [--report results/REPORT.md]

``--setting paper`` runs everything with the paper's controller and LC model
(:data:`SETTINGS`; into ``runs/oracle_paper`` and ``results/oracle_paper.json``).

``--oracle-mode`` says what eco-oracle's predictor does with what it is told
(``ecolc_predictor.predictor_core``, ``PredictorSettings.oracle_mode``): ``full`` (default)
feeds every told lane change into the modified PW cells (rho_LC) and starts a told
entrant with the cell-position sigma, the oracle of the paper's method; ``cut_ins`` is the
clean ceiling of cut-in foresight: only the told cut-ins in front of the CAV (found against
the CAV's own last plan, entering at their own 0.5 s step), the cells rolled out as
eco-nolc's (standard PW), the entrant with the measured position's sigma. Its passes go to
``oracle_from_<start>_cut_ins_p<k>`` beside the baselines, its document to
``results/oracle[_<setting>]_cut_ins.json``; ``both`` runs the two on the same baselines,
one document each (both readings are kept).
``--entrant-model`` sets every run's ``mpc.entrant_model`` (``ecolc_controller.cut_in_entry``;
default the paper's form; ``ramped`` adds ``_ramped`` to the runs folder and documents).
``--scenario`` runs every run in another world (``scenarios/lane_drop.yaml`` ...): into
``runs/oracle[_<setting>]_<world>`` and ``results/oracle[_<setting>]_<world>[_cut_ins].json``.

``eco-oracle`` is eco-lc whose predictor is given the true lane changes of the next lane-change
horizon, 6 s (``LaneChangeParams.horizon_s``, ``ecolc_system.run_graph.ORACLE_PARAMS``) instead of its lane-change model's; same MPC,
same constraints. Rolling SUMO ahead with ``saveState``/``loadState`` is not exact (the
restore loses per-lane random draws and the junction's approach state: 5 of 20 such runs
jammed at the signal), so the true future comes from a run that already happened:

1. ``eco-nolc`` and ``eco-lc`` run on each seed (lockstep, the shipped defaults); every
   run writes ``lane_changes.json`` (each lane change on the corridor: time, vehicle,
   lanes, position, speed; ``sumo_bridge.sim.SumoSession.lane_changes``).
2. A series' pass 1 runs ``eco-oracle`` answering its oracle from a baseline's
   ``lane_changes.json`` (``SumoBridge.oracle_events_file``); pass k from pass k-1's, until
   the seed's told and lived lane changes are identical (converged: pass k told it its own
   future) or ``--passes`` (4) have run; the passes to convergence are reported per seed
   (:func:`convergence`).
   The CAV's behaviour changes other drivers' decisions (a gap it opens invites a cut-in),
   so a pass's traffic can differ from the one it was told, and the future an oracle
   lives depends on what it was told: there can be more than one self-consistent one.
   Hence two series, told first by eco-nolc's run (the lane changes that happen without
   any anticipation) and by eco-lc's.
3. Per pass, how exact the foresight was (:func:`foresight`): of the pass's own lane
   changes, the share it had been told (recall), of those it had been told, the share that
   happened (precision), the same for the cut-ins in front of the CAV, and the seeds whose
   told and lived lane changes are identical (a fixed point: the oracle is exact there).

Two readings per series: ``last_pass`` (every seed's last pass: its converged one, else
its pass ``--passes``) and ``consistent`` (per
seed the first pass whose foresight of the cut-ins in front of the CAV was exact: every
cut-in it lived had been told and every told cut-in happened (:func:`in_front_exact`);
seeds without one are left out and counted). The choice looks at foresight only, never at
energy. Per reading and identical seed pair, ``results/oracle.json`` holds the change of
eco-oracle and of eco-lc against eco-nolc (road-load energy, travel time, SUMO's MMPEVEM
energy): values, mean, std, 95 % CI, n, and ``capture_ratio`` = eco-lc's energy gain /
eco-oracle's energy gain. Evaluation seeds only; nothing is fitted here.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Iterable, Mapping, Sequence

from ecolc_common.cli import entry_point
from ecolc_eval.stats.analysis import paired_change
from ecolc_eval.stats.ci import mean_std
from ecolc_eval.studies.calibrate_lc import EVALUATION_SEEDS
from ecolc_eval.studies.lc_closed_loop import MPR, VOLUME_VPHPL
from ecolc_controller.mpc_params import ENTRANT_MODELS
from ecolc_model.params import LaneChangeParams
#: a told lane change and a lived one are the same if vehicle and target lane agree and
#: their times differ by at most this (SUMO steps are 0.5 s; a change is dated to its step)
MATCH_TOL_S = 0.5
#: a cut-in is dated to the step in which the CAV's leader changed, up to a step after
#: the lane change itself
CUT_IN_TOL_S = 1.0
COMPARED = ("energy_road_load_J", "energy_road_load_dissipated_J", "travel_time_s", "energy_mmpevem_J")
EVENTS_FILE = "lane_changes.json"

#: How far ahead the oracle tells the true lane changes: the predictor's lane-change
#: horizon (``ecolc_system.run_graph.ORACLE_PARAMS`` passes the same value to the bridge).
LC_HORIZON_S = LaneChangeParams().horizon_s
#: the runs that can tell a series' first pass: the baseline's lane changes happen without any
#: anticipation, eco-lc's with the predictor's (its opened gaps invite some of them)
STARTS = ("eco-nolc", "eco-lc")
#: node parameters of every run of a setting: the shipped defaults, or the paper's controller
#: (signed road-load objective, a predicted cut-in replaces the leader, no pace term) and
#: its lane-change model at the paper's threshold
SETTINGS = {
    "shipped": {},
    "paper": {"ControllerNode": {"mpc.energy_objective": "paper", "mpc.cut_in_mode": "replace", "mpc.pace_weight": 0.0,
                               "mpc.queue_aware_arrival": False},
              "PredictorNode": {"lane_change.variant": "paper", "lane_change.threshold": 2.5}},
}


def _same(a: Mapping, b: Mapping, tol_s: float) -> bool:
    return (a["vehicle_id"] == b["vehicle_id"] and int(a["to_lane"]) == int(b["to_lane"])
            and abs(float(a["time_s"]) - float(b["time_s"])) <= tol_s + 1e-9)


def matched(events: Sequence[Mapping], others: Sequence[Mapping], tol_s: float = MATCH_TOL_S) -> int:
    """How many of ``events`` have a counterpart in ``others`` (same vehicle, same target
    lane, time within ``tol_s``)."""
    return sum(any(_same(e, o, tol_s) for o in others) for e in events)


def _share(k: int, n: int) -> float | None:
    return k / n if n else None


def foresight(told: Sequence[Mapping], lived: Sequence[Mapping], told_cut_ins: Sequence[Mapping],
              lived_cut_ins: Sequence[Mapping]) -> dict:
    """How exact one oracle run's foresight was.

    ``told``: the lane changes the run was given; ``lived``: the ones that happened in it;
    ``*_cut_ins``: the run summaries' cut-ins in front of the CAV (the told run's and this
    one's). A cut-in counts as foreseen if the lane change that made it was told."""
    lived_told, told_lived = matched(lived, told), matched(told, lived)
    return {
        "told": len(told), "lived": len(lived),
        "recall": _share(lived_told, len(lived)),
        "precision": _share(told_lived, len(told)),
        "identical": len(told) == len(lived) == lived_told == told_lived,
        "cut_ins_lived": len(lived_cut_ins), "cut_ins_told": len(told_cut_ins),
        "cut_ins_foreseen": matched(lived_cut_ins, told, CUT_IN_TOL_S),
        "cut_ins_told_that_happened": matched(told_cut_ins, lived_cut_ins, CUT_IN_TOL_S),
    }


def in_front_exact(f: Mapping) -> bool:
    """The run lived exactly the cut-ins in front of the CAV it had been told."""
    return (f["cut_ins_foreseen"] == f["cut_ins_lived"]
            and f["cut_ins_told_that_happened"] == f["cut_ins_told"])


def pass_totals(per_seed: Iterable[Mapping]) -> dict:
    """Pooled foresight of one pass over its seeds."""
    rows = list(per_seed)
    s = {k: sum(r[k] for r in rows) for k in ("cut_ins_lived", "cut_ins_foreseen", "cut_ins_told",
                                              "cut_ins_told_that_happened")}
    recall = [r["recall"] for r in rows if r["recall"] is not None]
    precision = [r["precision"] for r in rows if r["precision"] is not None]
    return {"n_seeds": len(rows), "identical_seeds": sum(bool(r["identical"]) for r in rows),
            "lane_change_recall_mean": mean_std(recall)["mean"],
            "lane_change_precision_mean": mean_std(precision)["mean"],
            "cut_in_recall": _share(s["cut_ins_foreseen"], s["cut_ins_lived"]),
            "cut_in_precision": _share(s["cut_ins_told_that_happened"], s["cut_ins_told"]),
            "in_front_exact_seeds": sum(in_front_exact(r) for r in rows), **s}


def capture_ratio(lc: Mapping, oracle: Mapping) -> float | None:
    """eco-lc's energy gain over eco-oracle's (both against eco-nolc); None unless the
    oracle gains significantly (its 95 % CI below zero): a ratio to a gain that may be
    nothing means nothing."""
    ci = oracle.get("ci95")
    if lc["mean"] is None or oracle["mean"] is None or not ci or not ci[1] < 0.0:
        return None
    return lc["mean"] / oracle["mean"]


def first_exact_pass(passes: Sequence[Mapping]) -> dict:
    """Seed -> the first pass whose in-front foresight was exact (seeds without one absent)."""
    out: dict = {}
    for p in passes:
        for seed, f in p["per_seed"].items():
            if seed not in out and in_front_exact(f):
                out[seed] = p["pass"]
    return dict(sorted(out.items()))


def compare(oracle_runs: Mapping[int, Mapping], summaries: Mapping[str, Mapping[int, Mapping]]) -> dict:
    """eco-oracle and eco-lc against eco-nolc on the seeds all three completed."""
    seeds = set(oracle_runs) & set(summaries["eco-lc"]) & set(summaries["eco-nolc"])
    o_runs = {s: oracle_runs[s] for s in seeds}
    lc_runs = {s: summaries["eco-lc"][s] for s in seeds}
    nolc = {s: summaries["eco-nolc"][s] for s in seeds}
    out: dict = {"seeds": sorted(seeds)}
    for key in COMPARED:
        o, lc = paired_change(o_runs, nolc, key), paired_change(lc_runs, nolc, key)
        out[key] = {"eco-oracle_vs_eco-nolc": o, "eco-lc_vs_eco-nolc": lc,
                    "eco-oracle_vs_eco-lc": paired_change(o_runs, lc_runs, key),
                    "capture_ratio": capture_ratio(lc, o) if key.startswith("energy") else None}
    return out


def _run_summary(run_dir: Path) -> dict | None:
    try:
        m = json.loads((run_dir / "metrics.json").read_text())
    except (OSError, ValueError):
        return None
    if m.get("status") != "ok":
        return None
    s = m.get("summary") or {}
    if s.get("travel_time_s") is None or s.get("energy_road_load_J") is None:
        return None          # the CAV did not complete the segment
    return s


def run_wall_times(root: Path) -> list:
    """Wall time of every completed run under ``root`` (from its metrics.json)."""
    out = []
    for path in sorted(root.glob("*/s*/metrics.json")):
        try:
            m = json.loads(path.read_text())
        except (OSError, ValueError):
            continue
        if m.get("status") == "ok" and isinstance(m.get("wall_time_s"), (int, float)):
            out.append(float(m["wall_time_s"]))
    return out


def _events(run_dir: Path) -> list:
    return json.loads((run_dir / EVENTS_FILE).read_text())


def write_report_section(results_dir: Path, report: Path) -> None:
    """Replace (or append) only the oracle's section of REPORT.md (every oracle*.json in
    ``results_dir``)."""
    from ecolc_eval.report.oracle_report import ORACLE_SECTION_HEAD, load_docs, oracle_section
    from ecolc_eval.report.markdown import replace_section

    text = report.read_text() if report.is_file() else ""
    report.write_text(replace_section(text, ORACLE_SECTION_HEAD, oracle_section(load_docs(results_dir))))


#: what eco-oracle's predictor does with the told lane changes (PredictorSettings.oracle_mode)
ORACLE_MODES = ("full", "cut_ins")


def series_dir(start: str, k: int, oracle_mode: str = "full") -> str:
    """Run folder (under the runs root) of pass ``k`` of the series told first by ``start``."""
    return f"oracle_from_{start}{'' if oracle_mode == 'full' else '_' + oracle_mode}_p{k}"


def with_params(setting: Mapping, extra: Mapping) -> dict:
    """A setting's node parameters with ``extra`` merged in per node class."""
    out = {cls: dict(p) for cls, p in setting.items()}
    for cls, p in extra.items():
        out.setdefault(cls, {}).update(p)
    return out


def run_series(root: Path, start: str, seeds: Sequence[int], n_passes: int, workers: int,
               setting: Mapping = SETTINGS["shipped"], oracle_mode: str = "full",
               scenario_path: str | None = None) -> list:
    """The passes of one series (pass 1 told by ``start``'s runs), each scored by :func:`foresight`;
    a seed stops once a pass lived exactly what it was told (``identical``), the series after
    ``n_passes`` or when every seed has stopped."""
    from ecolc_eval.studies.lc_runs import RecordedRunSpec, run_all

    told_from = {s: root / start / f"s{s}" for s in seeds}
    active = list(seeds)
    passes = []
    for k in range(1, n_passes + 1):
        if not active:
            break
        ready = [s for s in active if (told_from[s] / EVENTS_FILE).is_file()]
        specs = [RecordedRunSpec(f"{series_dir(start, k, oracle_mode)}/s{s}", s, "eco-oracle", MPR, VOLUME_VPHPL,
                                 with_params(setting, {"SumoBridge": {
                                     "oracle_events_file": str((told_from[s] / EVENTS_FILE).resolve())},
                                     "PredictorNode": {"oracle_mode": oracle_mode}}),
                                 False) for s in ready]
        print(f"told first by {start}, pass {k}: {len(specs)} eco-oracle runs", flush=True)
        run_all(specs, root, workers=workers, scenario_path=scenario_path)
        per_seed = {}
        for s in ready:
            d = root / series_dir(start, k, oracle_mode) / f"s{s}"
            lived_summary = _run_summary(d)
            if lived_summary is None or not (d / EVENTS_FILE).is_file():
                continue
            told_summary = _run_summary(told_from[s]) or {}
            per_seed[s] = foresight(_events(told_from[s]), _events(d), told_summary.get("cut_ins", []),
                                    lived_summary.get("cut_ins", []))
            told_from[s] = d
        active = [s for s in active if not (s in per_seed and per_seed[s]["identical"])]
        passes.append({"pass": k, "told_by": start if k == 1 else f"pass {k - 1}",
                       **pass_totals(per_seed.values()), "per_seed": per_seed})
    return passes


def last_pass_per_seed(passes: Sequence[Mapping]) -> dict:
    """Seed -> the last pass that scored it (its converged pass, else the series' last)."""
    out: dict = {}
    for p in passes:
        for seed in p["per_seed"]:
            out[seed] = p["pass"]
    return dict(sorted(out.items()))


def convergence(passes: Sequence[Mapping], seeds: Sequence[int]) -> dict:
    """Passes until told = lived per seed (None: not within the passes run), and pooled."""
    per_seed: dict = {s: None for s in seeds}
    for p in passes:
        for seed, f in p["per_seed"].items():
            if per_seed.get(seed) is None and f["identical"]:
                per_seed[seed] = p["pass"]
    done = [k for k in per_seed.values() if k is not None]
    return {"passes_run": len(passes), "converged_seeds": len(done), "n_seeds": len(per_seed),
            "passes_to_convergence": mean_std(done), "per_seed": per_seed}


def series_readings(root: Path, start: str, seeds: Sequence[int], passes: Sequence[Mapping],
                    summaries: Mapping[str, Mapping[int, Mapping]], oracle_mode: str = "full") -> dict:
    """The series' two readings of the oracle (last pass; first in-front-exact pass)."""
    last = {s: v for s, k in last_pass_per_seed(passes).items()
            if (v := _run_summary(root / series_dir(start, k, oracle_mode) / f"s{s}")) is not None}
    chosen = first_exact_pass(passes)
    consistent = {s: v for s, k in chosen.items()
                  if (v := _run_summary(root / series_dir(start, k, oracle_mode) / f"s{s}")) is not None}
    readings = {"last_pass": compare(last, summaries), "consistent": compare(consistent, summaries)}
    readings["consistent"]["pass_per_seed"] = chosen
    for name, runs in (("last_pass", last), ("consistent", consistent)):
        readings[name]["cut_ins_in_front_per_run"] = mean_std([len(v.get("cut_ins", [])) for v in runs.values()])
    return readings


def out_path(out: str | None, suffix: str, oracle_mode: str) -> Path:
    """A mode's document: ``--out`` (for the clean mode its stem + ``_cut_ins`` unless the
    name says so already) or ``results/oracle<suffix>[_cut_ins].json``."""
    tail = "" if oracle_mode == "full" else "_" + oracle_mode
    if out is None:
        return Path(f"results/oracle{suffix}{tail}.json")
    p = Path(out)
    return p if not tail or tail in p.stem else p.with_name(p.stem + tail + p.suffix)


def _print_series(series: Mapping, mode: str) -> None:
    for start, ser in series.items():
        for p in ser["passes"]:
            print(f"[{mode}] from {start} pass {p['pass']}: identical {p['identical_seeds']}/{p['n_seeds']} seeds, "
                  f"in-front exact {p['in_front_exact_seeds']}; cut-ins foreseen "
                  f"{p['cut_ins_foreseen']}/{p['cut_ins_lived']}")
        conv = ser["convergence"]
        print(f"[{mode}] from {start}: told = lived on {conv['converged_seeds']}/{conv['n_seeds']} seeds within "
              f"{conv['passes_run']} passes, passes to convergence {conv['passes_to_convergence']}")
        for name, reading in ser["readings"].items():
            for key in COMPARED:
                c = reading[key]
                o, lc = c["eco-oracle_vs_eco-nolc"], c["eco-lc_vs_eco-nolc"]
                print(f"[{mode}] from {start} {name} {key}: eco-oracle vs eco-nolc {o['mean']} % CI {o['ci95']} "
                      f"n {o['n']}; eco-lc vs eco-nolc {lc['mean']} % CI {lc['ci95']} n {lc['n']}; "
                      f"capture {c['capture_ratio']}")


@entry_point
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m ecolc_eval.studies.oracle_replay", description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, nargs="*", default=list(EVALUATION_SEEDS))
    ap.add_argument("--passes", type=int, default=4,
                    help="at most this many passes per seed (fewer once told = lived)")
    ap.add_argument("--starts", nargs="*", default=list(STARTS), choices=STARTS,
                    help="whose runs tell pass 1 of a series (each its own series)")
    ap.add_argument("--setting", default="shipped", choices=sorted(SETTINGS),
                    help="the controller and LC model of every run (shipped defaults or the paper's)")
    ap.add_argument("--oracle-mode", default="full", choices=ORACLE_MODES + ("both",),
                    help="full: every told lane change feeds the cells (rho_LC); cut_ins: only the told cut-ins "
                         "in front of the CAV, standard PW cells, entrants with the measured sigma; both: the two")
    ap.add_argument("--entrant-model", default="paper", choices=ENTRANT_MODELS,
                    help="every run's mpc.entrant_model (the paper's form or the ramped entrant)")
    ap.add_argument("--scenario", default=None, help="the world of every run (default: the shipped default)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--runs-dir", help="default runs/oracle (shipped) or runs/oracle_<setting>")
    ap.add_argument("--out", help="default results/oracle.json (shipped) or results/oracle_<setting>.json")
    ap.add_argument("--report", default="results/REPORT.md",
                    help="whose oracle section is replaced ('' for none: a world study's oracle has its own)")
    args = ap.parse_args(argv)
    if args.passes < 1:
        ap.error("--passes must be >= 1")
    from ecolc_eval.studies.lc_runs import RecordedRunSpec, run_all

    suffix = ("" if args.setting == "shipped" else f"_{args.setting}") + \
        ("" if args.scenario in (None, "default") else f"_{Path(args.scenario).stem}") + \
        ("" if args.entrant_model == "paper" else f"_{args.entrant_model}")
    args.runs_dir = args.runs_dir or f"runs/oracle{suffix}"
    setting = SETTINGS[args.setting]
    if args.entrant_model != "paper":
        setting = with_params(setting, {"ControllerNode": {"mpc.entrant_model": args.entrant_model}})
    modes = ORACLE_MODES[::-1] if args.oracle_mode == "both" else (args.oracle_mode,)
    if args.scenario not in (None, "default"):
        args.scenario = str(Path(args.scenario).resolve())
    root = Path(args.runs_dir)
    wall0 = time.monotonic()
    base = [RecordedRunSpec(f"{c}/s{s}", s, c, MPR, VOLUME_VPHPL, with_params(setting, {}), False)
            for s in args.seeds for c in ("eco-nolc", "eco-lc")]
    print(f"{len(base)} baseline runs into {root}", flush=True)
    run_all(base, root, workers=args.workers, scenario_path=args.scenario)
    summaries = {name: {s: v for s in args.seeds if (v := _run_summary(root / name / f"s{s}")) is not None}
                 for name in ("eco-nolc", "eco-lc")}
    for mode in modes:
        series = {}
        for start in args.starts:
            passes = run_series(root, start, args.seeds, args.passes, args.workers, setting, mode, args.scenario)
            series[start] = {"passes": passes, "convergence": convergence(passes, args.seeds),
                             "readings": series_readings(root, start, args.seeds, passes, summaries, mode)}
        doc = {
            "command": "python -m ecolc_eval.studies.oracle_replay " + " ".join(argv if argv is not None else sys.argv[1:]),
            "method": f"record and replay: eco-oracle's predictor is given the true lane changes of the next "
                      f"{LC_HORIZON_S:g} s from the previous lockstep run of the same seed; a series starts from "
                      "eco-nolc's or eco-lc's run and iterates passes until told = lived or the pass limit",
            "setting": args.setting, "node_params": setting, "oracle_mode": mode,
            "entrant_model": args.entrant_model,
            "scenario": args.scenario or "default", "valid": True, "seeds": list(args.seeds),
            "volume_vphpl": VOLUME_VPHPL, "mpr": MPR, "lc_horizon_s": LC_HORIZON_S, "n_passes": args.passes,
            "baselines_completed": {k: len(v) for k, v in summaries.items()},
            "cut_ins_in_front_per_run": {k: mean_std([len(r.get("cut_ins", [])) for r in v.values()])
                                         for k, v in summaries.items()},
            "series": series, "wall_time_s": round(time.monotonic() - wall0, 1),
            # of the runs themselves (each measured when it ran; a re-run of the command skips them)
            "run_wall_time_s": mean_std(run_wall_times(root)),
        }
        out = out_path(args.out, suffix, mode)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(doc, indent=1) + "\n")
        if args.report:
            write_report_section(out.parent, Path(args.report))
        _print_series(series, mode)
        print(f"wrote {out} ({doc['wall_time_s']} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
