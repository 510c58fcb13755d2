"""Seed pairs needed per experiment, from the paired spreads measured so far.

    python -m ecolc_eval.stats.power [--results DIR] [--metric NAME] [--half-width 2 3]
                               [--at 100] [--all] [--json FILE]

Every comparison of an experiment (treatment vs baseline on identical seeds, per grid
point) has per-pair relative changes ``100 (treatment / baseline - 1)`` in
``results/<experiment>.json`` (:mod:`ecolc_eval.report.results`). With their sample standard
deviation ``s`` over ``n`` pairs, the 95 % confidence interval of the mean change has
the half-width ``t(0.975, n - 1) s / sqrt(n)`` (Student t). For each target half-width
``h`` (default 2 and 3 percentage points) this prints the smallest ``n`` with
``t(0.975, n - 1) s / sqrt(n) <= h``, taking ``s`` as measured: the number of seed
pairs a grid point needs so that its CI is that narrow.

The metric is each experiment's headline one (:data:`EXPERIMENT_METRIC`: the road-load
energy, the travel time for (v)) unless ``--metric`` names one for all. ``--at N``
adds the half-width that N pairs would give (default 100, the headline comparisons'
seed count in the full run).

``s`` itself is an estimate from the pairs so far (20 per point in the full run): with
20 pairs, the true spread lies within about 0.76 s to 1.46 s (95 %, chi-square), so the
pairs needed are known to within a factor of about 0.6 to 2.1. The ``n (s upper)``
column uses the upper bound, the conservative count.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Iterable, Mapping, Sequence

from ecolc_eval.stats.analysis import x_text
from ecolc_eval.stats.ci import CONFIDENCE, half_width, t_quantile

DEFAULT_METRIC = "energy_road_load_J"
#: Experiments whose headline metric is another one.
EXPERIMENT_METRIC = {"travel_time": "travel_time_s"}
DEFAULT_AT_PAIRS = 100
DEFAULT_HALF_WIDTHS_PP = (2.0, 3.0)
#: Pairs beyond which the search stops (the answer is then reported as ">N").
MAX_PAIRS = 100_000


def pairs_needed(sd: float, target: float, confidence: float = CONFIDENCE) -> int | None:
    """Smallest n >= 2 with ``half_width(sd, n) <= target``; None beyond :data:`MAX_PAIRS`."""
    if sd <= 0:
        return 2
    z = 1.959963984540054 if confidence == 0.95 else t_quantile(0.5 + confidence / 2, 10**6)
    n = max(2, math.ceil((z * sd / target) ** 2))   # normal approximation: a lower bound
    while n <= MAX_PAIRS:
        if half_width(sd, n, confidence) <= target:
            return n
        n += 1
    return None


def sd_upper(sd: float, n: int, confidence: float = CONFIDENCE) -> float:
    """Upper end of the ``confidence`` CI of a standard deviation from ``n`` values."""
    from scipy.stats import chi2

    if n < 2:
        return math.inf
    return sd * math.sqrt((n - 1) / float(chi2.ppf((1 - confidence) / 2, n - 1)))


def rows(documents: Iterable[Mapping], metric: str | None = None,
         half_widths: Sequence[float] = DEFAULT_HALF_WIDTHS_PP,
         at_pairs: int = DEFAULT_AT_PAIRS) -> list[dict]:
    """One row per experiment, comparison and grid point with a measured spread.

    ``metric`` None: each experiment's headline metric (:data:`EXPERIMENT_METRIC`).
    """
    out = []
    for doc in documents:
        name = doc.get("experiment")
        used = metric or EXPERIMENT_METRIC.get(name, DEFAULT_METRIC)
        for comparison in doc.get("comparisons", []):
            entry = (comparison.get("metrics") or {}).get(used) or {}
            n, sd = entry.get("n") or 0, entry.get("std")
            if n < 2 or sd is None:
                continue
            x = comparison.get("x")
            row = {"experiment": doc.get("experiment"), "roman": doc.get("roman"),
                   "treatment": comparison["treatment"], "baseline": comparison["baseline"],
                   "paper": bool(comparison.get("paper")), "metric": used,
                   "x": x, "x_text": x_text(x, float(doc.get("x_scale", 1.0))),
                   "n": n, "mean_pct": entry.get("mean"), "sd_pp": sd,
                   "half_width_pp": half_width(sd, n), "at_pairs": at_pairs,
                   "half_width_at_pp": half_width(sd, at_pairs), "needed": {}, "needed_sd_upper": {}}
            upper = sd_upper(sd, n)
            for h in half_widths:
                row["needed"][f"{h:g}"] = pairs_needed(sd, h)
                row["needed_sd_upper"][f"{h:g}"] = pairs_needed(upper, h)
            out.append(row)
    return out


def _count(value: int | None) -> str:
    return f">{MAX_PAIRS}" if value is None else str(value)


def format_table(table: Sequence[dict], half_widths: Sequence[float] = DEFAULT_HALF_WIDTHS_PP,
                 paper_only: bool = False) -> str:
    """Markdown: per comparison and point, the spread and the pairs each target needs."""
    at = table[0]["at_pairs"] if table else DEFAULT_AT_PAIRS
    heads = ["experiment", "comparison", "metric", "x", "n now", "mean [%]", "sd [pp]",
             "95 % CI ± [pp]", f"± [pp] at n={at}"]
    for h in half_widths:
        heads += [f"n for ±{h:g} pp", f"n for ±{h:g} pp (s upper)"]
    lines = ["| " + " | ".join(heads) + " |", "|" + " --- |" * len(heads)]
    for row in table:
        if paper_only and not row["paper"]:
            continue
        cells = [f"({row['roman']}) {row['experiment']}", f"{row['treatment']} vs {row['baseline']}",
                 row["metric"], row["x_text"], str(row["n"]), f"{row['mean_pct']:+.1f}",
                 f"{row['sd_pp']:.1f}", f"{row['half_width_pp']:.1f}",
                 f"{row['half_width_at_pp']:.1f}"]
        for h in half_widths:
            cells += [_count(row["needed"][f"{h:g}"]), _count(row["needed_sd_upper"][f"{h:g}"])]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def summary_by_experiment(table: Sequence[dict],
                          half_widths: Sequence[float] = DEFAULT_HALF_WIDTHS_PP) -> str:
    """Markdown: per experiment's paper comparison, the median and the largest need."""
    heads = ["experiment", "comparison", "metric", "points", "sd [pp] median / max"]
    for h in half_widths:
        heads += [f"n for ±{h:g} pp median / max"]
    lines = ["| " + " | ".join(heads) + " |", "|" + " --- |" * len(heads)]
    groups: dict[tuple, list[dict]] = {}
    for row in table:
        if row["paper"]:
            groups.setdefault((row["roman"], row["experiment"], row["treatment"], row["baseline"]),
                              []).append(row)
    for (roman, name, treatment, baseline), members in groups.items():
        sds = sorted(r["sd_pp"] for r in members)
        cells = [f"({roman}) {name}", f"{treatment} vs {baseline}", members[0]["metric"],
                 str(len(members)),
                 f"{_median(sds):.1f} / {sds[-1]:.1f}"]
        for h in half_widths:
            needs = [r["needed"][f"{h:g}"] for r in members]
            if any(v is None for v in needs):
                cells.append(f">{MAX_PAIRS}")
            else:
                needs.sort()
                cells.append(f"{_median(needs):.0f} / {needs[-1]}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _median(values: Sequence[float]) -> float:
    k = len(values)
    return values[k // 2] if k % 2 else 0.5 * (values[k // 2 - 1] + values[k // 2])


def load_documents(results_dir: Path) -> list[dict]:
    """The experiments' results documents in ``results_dir`` (files with comparisons)."""
    docs = []
    for path in sorted(Path(results_dir).glob("*.json")):
        try:
            doc = json.loads(path.read_text())
        except (OSError, ValueError):
            continue
        comparisons = doc.get("comparisons") if isinstance(doc, dict) else None
        # experiment documents only (ecolc_eval.report.results): a list of comparison rows
        if isinstance(comparisons, list) and all(isinstance(c, dict) for c in comparisons) \
                and comparisons and doc.get("experiment"):
            docs.append(doc)
    order = {"i": 1, "ii": 2, "iii": 3, "iv": 4, "v": 5, "vi": 6}
    return sorted(docs, key=lambda d: order.get(d.get("roman"), 99))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", type=Path, default=None, metavar="DIR",
                        help="folder of the experiments' JSON files (default: results/)")
    parser.add_argument("--metric", default=None,
                        help=f"compared metric of every experiment (default: each one's "
                             f"headline metric, {DEFAULT_METRIC} or {EXPERIMENT_METRIC})")
    parser.add_argument("--at", type=int, default=DEFAULT_AT_PAIRS, metavar="N",
                        help="also show the CI half-width N pairs would give")
    parser.add_argument("--half-width", type=float, nargs="+", default=list(DEFAULT_HALF_WIDTHS_PP),
                        metavar="PP", help="target 95 %% CI half-widths [percentage points]")
    parser.add_argument("--all", action="store_true",
                        help="also the comparisons beyond the paper (GLOSA, Krauss peers)")
    parser.add_argument("--json", type=Path, default=None, metavar="FILE",
                        help="also write the rows as JSON")
    args = parser.parse_args(argv)
    if args.results is None:
        from ecolc_eval.reproduce import default_results_dir

        args.results = default_results_dir()
    docs = load_documents(args.results)
    if not docs:
        print(f"power: no results documents with comparisons in {args.results}", file=sys.stderr)
        return 1
    quick = sorted({d["experiment"] for d in docs if d.get("quick")})
    table = rows(docs, args.metric, args.half_width, args.at)
    print(f"# Seed pairs for a 95 % CI half-width of "
          f"{' / '.join(f'{h:g}' for h in args.half_width)} pp (paired relative change "
          f"of each experiment's headline metric; spreads from {args.results})")
    if quick:
        print(f"\nNote: {', '.join(quick)} come from a QUICK run (3 seeds): spreads are rough.")
    print("\n## Per experiment (paper comparisons; median and largest over the grid points)\n")
    print(summary_by_experiment(table, args.half_width))
    print("\n## Per grid point\n")
    print(format_table(table, args.half_width, paper_only=not args.all))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"metric": args.metric, "half_widths_pp": args.half_width,
                                         "confidence": CONFIDENCE, "rows": table},
                                        indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
