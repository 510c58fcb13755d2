"""The world study: how much cut-in foresight could save, and how much eco-lc saves, in the
worlds with mandatory lane changes (``scenarios/lane_drop.yaml``, ``bus_stop.yaml``,
``on_ramp.yaml``), with the shipped controller and the paper's.

    python -m ecolc_eval.studies.world_study [--run] [--results DIR] [--out FILE] [--report FILE]
                                             [--render-only] [--no-figures]
    python -m ecolc_eval.reproduce --only worlds        # the same with --run (experiments/worlds.yaml)

Its experiments are fixed in advance (``experiments/worlds_<world>_<setting>.yaml``: 70 %
MPR, fresh seeds from 401, the seed count from the power check written in each file).
Per world and setting it reads, under ``<results>/worlds/``:

* ``<world>_<setting>_runs.json`` — the sweep of the file (krauss, eco-nolc, eco-lc on
  identical seeds, bags recorded: ``python -m ecolc_eval.sweep ... --output``);
* ``<world>_<setting>_oracle_cut_ins.json`` — the clean oracle from eco-nolc's runs
  (``python -m ecolc_eval.studies.oracle_replay --starts eco-nolc --oracle-mode cut_ins ...``), and
  ``<world>_<setting>_oracle.json``, the full oracle (every told lane change feeds rho_LC),
  when it was run.

and writes ``<results>/worlds.json`` and REPORT.md's section :data:`SECTION_HEAD`:

* eco-nolc vs Krauss and eco-lc vs eco-nolc (sweep seeds), the ceiling (eco-oracle vs
  eco-nolc, oracle seeds, last pass) and eco-lc vs eco-nolc on the oracle's seeds, each on
  the paper's measure (raw segment traction) and at equal boundary states (traction less
  the kinetic-energy change across the segment), as the mean per-seed change with its
  95 % CI and n (:func:`ecolc_eval.stats.analysis.paired_change`);
* the capture ratio (eco-lc's gain over the ceiling's) where the ceiling's CI lies below 0
  (:func:`ecolc_eval.studies.oracle_replay.capture_ratio`);
* the cut-ins in front of the CAV per run, and the CAV's braking energy in the reaction
  window after each beside its braking in an average window of the same runs
  (:mod:`ecolc_eval.studies.cut_in_braking`, from the sweep's bags);
* time-space diagrams of the seed where eco-lc costs most against eco-nolc, per world and
  setting (``<results>/worlds/<world>_<setting>_seed<N>_<controller>.png``; not with
  ``--no-figures``).

``--run`` first runs each pre-declared file's ``study.command`` (:func:`run_world_files`: the
oracle and the sweep, finished runs taken from their caches); ``--render-only`` rewrites the
section from ``worlds.json`` (no bags needed).
"""
from __future__ import annotations

import argparse
import json
import subprocess
from pathlib import Path
from typing import Mapping, Sequence

from ecolc_eval.stats.analysis import paired_change
from ecolc_eval.stats.ci import interval, mean_ci
from ecolc_eval.studies.cut_in_braking import REACTION_WINDOW_S, braking_after_cut_ins_j, braking_per_window_j
from ecolc_eval.report.markdown import md_table, replace_section

WORLDS = ("lane_drop", "bus_stop", "on_ramp")
SETTINGS = ("shipped", "paper")
WORLD_TEXT = {"lane_drop": "the slow lane ends 150 m before the signal",
              "bus_stop": "a bus stop in the slow lane 150 m before the signal",
              "on_ramp": "an on-ramp joins the slow lane 200 m before the signal"}
RAW = "energy_road_load_J"
FAIR = "energy_road_load_dissipated_J"
TRAVEL = "travel_time_s"
MEASURES = (RAW, FAIR)
SECTION_HEAD = "## Worlds with mandatory lane changes"
DOC_FILE = "worlds.json"
ORACLE_START = "eco-nolc"


def runs_path(results: Path, world: str, setting: str) -> Path:
    return results / "worlds" / f"{world}_{setting}_runs.json"


def oracle_path(results: Path, world: str, setting: str, mode: str = "cut_ins") -> Path:
    return results / "worlds" / f"{world}_{setting}_oracle{'' if mode == 'full' else '_' + mode}.json"


def by_controller(runs: Sequence[Mapping]) -> dict[str, dict[int, dict]]:
    """controller -> seed -> the run's metrics (completed runs only), plus its folder."""
    out: dict[str, dict[int, dict]] = {}
    for r in runs:
        m = r.get("metrics") or {}
        if r.get("status") != "ok" or m.get(RAW) is None:
            continue
        out.setdefault(r["config"]["controller"], {})[int(r["config"]["seed"])] = \
            {**m, "out_dir": r.get("out_dir")}
    return out


def _short(change: Mapping) -> dict:
    """A paired change without its per-seed lists' seeds (kept: change_pct)."""
    return {k: change[k] for k in ("mean", "std", "n", "ci95", "change_pct") if k in change}


def run_braking(run: Mapping, read_track=None) -> tuple[list[float], float | None] | None:
    """The braking after each cut-in of one run and in an average window of it, from its
    bag (None if it has none)."""
    bag = Path(run.get("out_dir") or "") / "bag"
    if not bag.exists():
        return None
    if read_track is None:
        from ecolc_eval.report.trajectory import read_track
    track = read_track(bag)
    return braking_after_cut_ins_j(track, run.get("cut_ins") or []) or [], braking_per_window_j(track)


def cut_in_facts(runs: Mapping[int, Mapping], read_track=None) -> dict:
    """Cut-ins in front per run and the braking after them, for one controller's runs."""
    counts = [len(r.get("cut_ins") or []) for r in runs.values()]
    braking = [run_braking(r, read_track) for r in runs.values()]
    known = [b for b in braking if b is not None]
    per_cut_in = [x for b, _ in known for x in b]
    any_window = [w for _, w in known if w is not None]
    return {"cut_ins_per_run": mean_ci(counts), "runs": len(counts),
            "runs_with_cut_ins": sum(1 for c in counts if c),
            "braking_per_cut_in_J": mean_ci(per_cut_in) if per_cut_in else None,
            "braking_per_run_J": mean_ci([sum(b) for b, _ in known]) if known else None,
            "braking_per_window_J": mean_ci(any_window) if any_window else None,
            "runs_without_bag": sum(1 for b in braking if b is None)}


def oracle_facts(doc: Mapping | None) -> dict | None:
    """The ceiling from one oracle document (its series from eco-nolc, last pass)."""
    if not doc:
        return None
    series = (doc.get("series") or {}).get(ORACLE_START)
    if not series:
        return None
    last = series["readings"]["last_pass"]
    conv = series.get("convergence") or {}
    out = {"seeds": len(last.get("seeds", [])),
           "convergence": {k: conv.get(k) for k in ("converged_seeds", "n_seeds", "passes_run")}
           | {"passes_mean": (conv.get("passes_to_convergence") or {}).get("mean")},
           "command": doc.get("command"), "cut_ins_in_front_per_run": doc.get("cut_ins_in_front_per_run"),
           "oracle_cut_ins_per_run": last.get("cut_ins_in_front_per_run")}
    for key in MEASURES:
        e = last.get(key) or {}
        out[key] = {"ceiling": _short(e.get("eco-oracle_vs_eco-nolc") or {}),
                    "eco_lc": _short(e.get("eco-lc_vs_eco-nolc") or {}),
                    "capture_ratio": e.get("capture_ratio")}
    return out


def worst_seed(nolc: Mapping[int, Mapping], lc: Mapping[int, Mapping]) -> int | None:
    """The seed where eco-lc costs most against eco-nolc (raw traction): the run to look at."""
    change = paired_change(lc, nolc, RAW)
    if not change["seeds"]:
        return None
    return max(zip(change["change_pct"], change["seeds"]))[1]


def draw_look(results: Path, entry: Mapping, nolc: Mapping[int, Mapping], lc: Mapping[int, Mapping]) -> list[str]:
    """Time-space diagrams of the worst seed's eco-nolc and eco-lc runs (if recorded), into
    ``<results>/worlds/``; the file names, relative to ``results``."""
    seed = worst_seed(nolc, lc)
    if seed is None:
        return []
    from ecolc_eval.report.plot_run import draw_run

    names = []
    for name, runs in (("eco-nolc", nolc), ("eco-lc", lc)):
        run_dir = Path(runs[seed].get("out_dir") or "")
        if not (run_dir / "bag").exists():
            return []
        rel = f"worlds/{entry['world']}_{entry['setting']}_seed{seed}_{name}.png"
        draw_run(run_dir, out=results / rel)
        names.append(rel)
    return names


def world_entry(world: str, setting: str, runs: Sequence[Mapping] | None, oracle: Mapping | None,
                oracle_full: Mapping | None = None, read_track=None) -> dict:
    """One world and setting: its comparisons, ceiling, capture and cut-in facts."""
    entry: dict = {"world": world, "setting": setting, "text": WORLD_TEXT.get(world, world)}
    if runs:
        c = by_controller(runs)
        krauss, nolc, lc = c.get("krauss", {}), c.get("eco-nolc", {}), c.get("eco-lc", {})
        entry["seeds"] = sorted(nolc)
        entry["comparisons"] = {
            "eco-nolc_vs_krauss": {k: _short(paired_change(nolc, krauss, k)) for k in (*MEASURES, TRAVEL)},
            "eco-lc_vs_eco-nolc": {k: _short(paired_change(lc, nolc, k)) for k in (*MEASURES, TRAVEL)}}
        entry["cut_ins"] = {name: cut_in_facts(r, read_track) for name, r in (("eco-nolc", nolc), ("eco-lc", lc))}
        entry["worst_seed"] = worst_seed(nolc, lc)
    entry["oracle"] = oracle_facts(oracle)
    entry["oracle_full"] = oracle_facts(oracle_full)
    return entry


def significant_ceiling(entry: Mapping) -> list[str]:
    """The measures on which the clean oracle's ceiling is a significant saving."""
    o = entry.get("oracle") or {}
    return [k for k in MEASURES if (ci := (o.get(k) or {}).get("ceiling", {}).get("ci95")) and ci[1] < 0]


def _load(path: Path) -> dict | list | None:
    return json.loads(path.read_text()) if path.is_file() else None


def build(results: Path, read_track=None, draw: bool = True) -> dict:
    """The study's document from the files under ``<results>/worlds/`` (module docstring);
    with ``draw``, the time-space diagrams of each world's worst seed too."""
    worlds = []
    for world in WORLDS:
        for setting in SETTINGS:
            rp, op, fp = (runs_path(results, world, setting), oracle_path(results, world, setting),
                          oracle_path(results, world, setting, "full"))
            if not (rp.is_file() or op.is_file()):
                continue
            runs = _load(rp)
            entry = world_entry(world, setting, runs, _load(op), _load(fp), read_track)
            if draw and runs and entry["cut_ins"]["eco-lc"]["runs_with_cut_ins"]:
                c = by_controller(runs)
                entry["figures"] = draw_look(results, entry, c.get("eco-nolc", {}), c.get("eco-lc", {}))
            worlds.append(entry)
    return {"study": "worlds with mandatory lane changes", "mpr": 0.7,
            "reaction_window_s": REACTION_WINDOW_S, "worlds": worlds}


# -- report ----------------------------------------------------------------------------------
def fmt(change: Mapping | None, digits: int = 1) -> str:
    """``-1.2 % [-2.0, -0.4] (n 100)``, or a dash."""
    if not change or change.get("mean") is None:
        return "—"
    bounds = interval(change)
    spec = f"+.{digits}f"
    ci = "" if bounds is None else f" [{bounds[0]:{spec}}, {bounds[1]:{spec}}]"
    return f"{change['mean']:{spec}} %{ci} (n {change.get('n')})"


def _mean(x: Mapping | None, spec: str = ".2f", scale: float = 1.0) -> str:
    return "—" if not x or x.get("mean") is None else f"{x['mean'] / scale:{spec}}"


def summary_sentence(doc: Mapping) -> str:
    """One sentence for REPORT's first paragraph: is any ceiling significant, and why not."""
    entries = [e for e in doc.get("worlds", []) if e.get("oracle")]
    if not entries:
        return ""

    def name(e: Mapping) -> str:
        return f"{e['world'].replace('_', ' ')} ({e['setting']})"

    sig = [e for e in entries if significant_ceiling(e)]
    parts = "; ".join(f"{name(e)} {fmt(e['oracle'][RAW]['ceiling'], 2)}" for e in entries)
    fair = [abs(m) for e in entries if (m := e["oracle"][FAIR]["ceiling"].get("mean")) is not None]
    if fair:
        parts += f"; at equal boundary states every ceiling's mean lies within ±{max(fair):.2f} %"
    if not sig:
        head = ("In none of the worlds with mandatory lane changes is the ceiling of cut-in "
                "foresight (a clean oracle told the true cut-ins in front, vs eco-nolc) a significant saving")
    else:
        head = "The ceiling of cut-in foresight is a significant saving in " + ", ".join(name(e) for e in sig)
    shipped = [e for e in entries if e["setting"] == "shipped" and e.get("cut_ins")]
    why = ""
    if shipped:
        def per_run(e, c):
            return _mean(e["cut_ins"][c]["cut_ins_per_run"])

        def lc_cost(e):
            return fmt((e.get("comparisons") or {}).get("eco-lc_vs_eco-nolc", {}).get(RAW))
        worlds = ", ".join(e["world"].replace("_", " ") for e in shipped)
        why = (f". With the shipped controller ({worlds}) eco-nolc meets "
               + " / ".join(per_run(e, "eco-nolc") for e in shipped) + " cut-ins in front per run, eco-lc "
               + " / ".join(per_run(e, "eco-lc") for e in shipped) + ", and eco-lc's energy against eco-nolc is "
               + " / ".join(lc_cost(e) for e in shipped))
    return f" {head}: {parts}{why} (section \"{SECTION_HEAD[3:]}\")."


def _convergence_text(conv: Mapping) -> str:
    """``100 of 100 seeds told = lived, 1.1 passes on average (at most 4 passes)``."""
    if not conv or conv.get("n_seeds") is None:
        return "—"
    mean = conv.get("passes_mean")
    return (f"{conv.get('converged_seeds')} of {conv.get('n_seeds')} seeds told = lived"
            + (f", {mean:.1f} passes on average" if mean is not None else "")
            + f" (at most {conv.get('passes_run')} pass{'' if conv.get('passes_run') == 1 else 'es'})")


def section(doc: Mapping | None) -> str:
    head = SECTION_HEAD + "\n\n"
    if not doc or not doc.get("worlds"):
        return head + ("Missing: `results/worlds.json` (the pre-declared `experiments/worlds_*.yaml`, "
                       "then `python -m ecolc_eval.studies.world_study`).\n")
    text = head + (
        "Three worlds where slow vehicles must change into the CAV's lane (scenarios `lane_drop`, "
        "`bus_stop`, `on_ramp`), at 70 % MPR, with the shipped controller and the paper's "
        "(experiments `worlds_<world>_<setting>`, fixed before any run: fresh seeds from 401, the "
        "number of pairs from the power check on calibration seeds 601-620 written in each file). "
        "Mean per-seed change with its 95 % CI and n; *raw* is the paper's measure (the CAV's "
        "positive traction on the 700 m segment), *fair* is the same at equal boundary states. "
        "The ceiling is a clean oracle (told the true cut-ins in front of the CAV, nothing else; "
        "series from eco-nolc's runs, last pass) against eco-nolc, on seeds 401-500; the capture "
        "ratio is eco-lc's saving over the ceiling's, given only where the ceiling's CI lies "
        "below 0.\n\n")
    rows = []
    for e in doc["worlds"]:
        comp, o = e.get("comparisons") or {}, e.get("oracle") or {}
        for k, name in ((RAW, "raw"), (FAIR, "fair")):
            cap = (o.get(k) or {}).get("capture_ratio")
            rows.append([f"{e['world']} ({e['setting']})", name,
                         fmt((comp.get("eco-nolc_vs_krauss") or {}).get(k)),
                         fmt((comp.get("eco-lc_vs_eco-nolc") or {}).get(k)),
                         fmt((o.get(k) or {}).get("ceiling"), 2), fmt((o.get(k) or {}).get("eco_lc")),
                         "—" if cap is None else f"{cap:.2f}"])
    text += md_table(["world (controller)", "energy", "eco-nolc vs Krauss", "eco-lc vs eco-nolc",
                      "ceiling: oracle vs eco-nolc", "eco-lc vs eco-nolc (oracle seeds)", "capture"], rows)
    crow = []
    for e in doc["worlds"]:
        cut = e.get("cut_ins") or {}
        o = e.get("oracle") or {}
        conv = o.get("convergence") or {}
        for name in ("eco-nolc", "eco-lc"):
            f = cut.get(name) or {}
            crow.append([f"{e['world']} ({e['setting']})", name, _mean(f.get("cut_ins_per_run")),
                         f"{f.get('runs_with_cut_ins', '—')} of {f.get('runs', '—')}",
                         _mean(f.get("braking_per_cut_in_J"), ".1f", 1000.0),
                         _mean(f.get("braking_per_run_J"), ".1f", 1000.0),
                         _mean(f.get("braking_per_window_J"), ".1f", 1000.0),
                         _mean(o.get("oracle_cut_ins_per_run")) if name == "eco-nolc" else "",
                         _convergence_text(conv) if name == "eco-nolc" else ""])
    w = doc.get("reaction_window_s", REACTION_WINDOW_S)
    text += ("\n\nCut-ins in front of the CAV (sweep seeds) and the CAV's braking energy in the "
             f"{w:g} s after each (a window ends at the next cut-in; from the recorded tracks), beside "
             f"its braking in an average {w:g} s window of the same runs (the CAV also brakes for the "
             "signal and its queue, so only the excess over that is the cut-in's):\n\n")
    text += md_table(["world (controller)", "CAV", "cut-ins/run", "runs with one", "braking per cut-in [kJ]",
                      "braking after cut-ins per run [kJ]", "braking in any window [kJ]",
                      "oracle's cut-ins/run", "oracle convergence"], crow)
    looks = [(e, f) for e in doc["worlds"] for f in e.get("figures") or []]
    if looks:
        text += ("\n\nA look at the seed where eco-lc costs most against eco-nolc in each world "
                 "(time-space diagrams; predicted cut-ins with their probability):\n\n")
        text += "\n".join(f"![{e['world']} ({e['setting']}), seed {e.get('worst_seed')}]({f})" for e, f in looks)
    return text + "\n"


def write_section(doc: Mapping, report: Path) -> None:
    text = report.read_text() if report.is_file() else ""
    report.write_text(replace_section(text, SECTION_HEAD, section(doc)))


def run_world_files(worlds: Sequence[str] = WORLDS, settings: Sequence[str] = SETTINGS) -> list[str]:
    """Run the ``study.command`` of every pre-declared world file (a shell command line: the
    oracle, then the sweep, into ``results/worlds/``) from the checkout's root; the names
    of the files whose command failed."""
    from ecolc_eval.studies.experiments import by_name, experiments_dir

    known, failed = by_name(), []
    for world in worlds:
        for setting in settings:
            name = f"worlds_{world}_{setting}"
            if name not in known:
                continue
            print(f"{name}: {' '.join(known[name].command.split())}", flush=True)
            code = subprocess.run(known[name].command, shell=True, cwd=experiments_dir().parent).returncode
            if code != 0:
                failed.append(name)
    return failed


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m ecolc_eval.studies.world_study", description=__doc__.split("\n")[0])
    ap.add_argument("--run", action="store_true",
                    help="first run every pre-declared world file's command (hours of CPU; finished runs are kept)")
    ap.add_argument("--results", default="results")
    ap.add_argument("--out", default=None, help=f"the study's document (default <results>/{DOC_FILE})")
    ap.add_argument("--report", default=None, help="default <results>/REPORT.md ('' for none)")
    ap.add_argument("--render-only", action="store_true", help=f"rewrite the section from {DOC_FILE}")
    ap.add_argument("--no-figures", action="store_true", help="do not draw the worst seeds' time-space diagrams")
    args = ap.parse_args(argv)
    results = Path(args.results)
    path = Path(args.out) if args.out else results / DOC_FILE
    failed = run_world_files() if args.run and not args.render_only else []
    if args.render_only:
        doc = json.loads(path.read_text())
    else:
        doc = build(results, draw=not args.no_figures)
        path.write_text(json.dumps(doc, indent=1) + "\n")
    if args.report != "":
        write_section(doc, Path(args.report) if args.report else results / "REPORT.md")
    for e in doc["worlds"]:
        o = e.get("oracle") or {}
        print(f"{e['world']:10s} {e['setting']:8s} ceiling raw {fmt((o.get(RAW) or {}).get('ceiling'))}  "
              f"fair {fmt((o.get(FAIR) or {}).get('ceiling'))}  eco-lc vs eco-nolc "
              f"{fmt(((e.get('comparisons') or {}).get('eco-lc_vs_eco-nolc') or {}).get(RAW))}")
    if not args.render_only:
        print(f"wrote {path}")
    if failed:
        print(f"failed: {', '.join(failed)} (their files' commands)")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
