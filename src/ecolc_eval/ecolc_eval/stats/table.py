"""Mean ± standard deviation over the seeds of each grid point, as a text table."""
from __future__ import annotations

from typing import Iterable

from ecolc_eval.stats.ci import mean_std
from ecolc_eval.runner.outcome import RunOutcome
from ecolc_eval.runner.run_config import canonical_json

#: (metric, column heading, scale factor) of the table.
TABLE_METRICS = (
    ("energy_road_load_J", "road-load energy [kJ]", 1e-3),
    ("energy_road_load_dissipated_J", "dissipated E-dK [kJ]", 1e-3),
    ("energy_battery_consumed_J", "battery energy [kJ]", 1e-3),
    ("travel_time_s", "travel time [s]", 1.0),
    ("energy_mmpevem_J", "MMPEVEM energy [kJ]", 1e-3),
    ("fuel_hbefa4_petrol_g", "petrol fuel [g]", 1.0),
    ("energy_all_road_load_J_per_m", "all vehicles [J/m]", 1.0),
    ("stops", "stops", 1.0),
    ("min_speed_mps", "min speed [m/s]", 1.0),
    ("safety_interventions", "safety interventions", 1.0),
)


def group_by_point(outcomes: Iterable[RunOutcome]) -> dict[str, list[RunOutcome]]:
    """Outcomes grouped by grid point (configuration without the seed), in first-seen order."""
    groups: dict[str, list[RunOutcome]] = {}
    for outcome in outcomes:
        point = outcome.config.to_dict()
        del point["seed"]
        groups.setdefault(canonical_json(point), []).append(outcome)
    return groups


def point_rows(outcomes: Iterable[RunOutcome]) -> list[dict]:
    """One row per grid point: label, run counts and mean, std, n per table metric."""
    rows = []
    for group in group_by_point(outcomes).values():
        ok = [o for o in group if o.ok]
        row = {"point": group[0].config.label(include_seed=False), "n_ok": len(ok),
               "n": len(group)}
        for metric, _, scale in TABLE_METRICS:
            values = [float(o.metrics[metric]) * scale for o in ok
                      if isinstance(o.metrics.get(metric), (int, float))]
            row[metric] = mean_std(values)
        rows.append(row)
    return rows


def format_table(outcomes: Iterable[RunOutcome]) -> str:
    """The text table of :func:`point_rows` (a run without a value is left out of its mean)."""
    rows = point_rows(outcomes)
    headings = ["grid point", "runs ok"] + [h for _, h, _ in TABLE_METRICS]
    body = []
    for row in rows:
        cells = [row["point"], f"{row['n_ok']}/{row['n']}"]
        for metric, _, _ in TABLE_METRICS:
            stats = row[metric]
            cells.append("-" if not stats["n"] else f"{stats['mean']:.1f} ± {stats['std']:.1f}")
        body.append(cells)
    widths = [max(len(r[i]) for r in [headings] + body) for i in range(len(headings))]
    lines = ["  ".join(h.ljust(w) for h, w in zip(headings, widths)),
             "  ".join("-" * w for w in widths)]
    lines += ["  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in
                        enumerate(zip(cells, widths))) for cells in body]
    return "\n".join(lines)
