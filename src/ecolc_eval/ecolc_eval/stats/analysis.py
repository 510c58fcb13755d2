"""Statistics of an experiment's runs: per grid point and per seed pair.

A *point* is one controller at one value of the experiment's x axis (threshold, volume,
MPR, or none). For each point and metric we keep the per-seed values, their mean, the
sample standard deviation (over the seeds, the paper's error bars) and n.

A *comparison* pairs a treatment with a baseline controller run on the identical seed
(same scenario, MPR, volume and overrides) and computes the relative change per seed
pair, ``100 (treatment / baseline - 1)`` [%], then its mean ± std over the seeds. A
negative energy change is a saving (the paper's "-10.6 %").

Runs that failed or whose CAV did not complete the evaluated segment are left out of
the statistics (their counts are kept); nothing is imputed.
"""
from __future__ import annotations

import math
from dataclasses import replace
from typing import Any, Callable, Iterable, Mapping, Sequence

from ecolc_eval.stats.ci import mean_ci, mean_std
from ecolc_eval.runner.metrics import METRIC_KEYS, METRIC_PREFIXES, read_document
from ecolc_eval.runner.run_config import RunConfig, canonical_json

#: Metrics compared per seed pair.
COMPARED_METRICS = ("energy_road_load_J", "energy_road_load_dissipated_J",
                    "energy_battery_consumed_J", "travel_time_s",
                    "energy_mmpevem_J", "fuel_hbefa4_petrol_g", "energy_all_road_load_J_per_m")


def paired_change(treatment: Mapping[Any, Mapping], baseline: Mapping[Any, Mapping], key: str) -> dict:
    """Per-seed change of ``key`` in % of ``treatment`` over ``baseline`` (both keyed by seed),
    on the seeds both have with a value (and a non-zero baseline): ``seeds``, ``change_pct``,
    ``mean``, ``std``, ``n`` and ``ci95`` (Student t, None below two pairs)."""
    seeds = sorted(s for s in set(treatment) & set(baseline)
                   if treatment[s].get(key) is not None and baseline[s].get(key))
    change = [100.0 * (float(treatment[s][key]) / float(baseline[s][key]) - 1.0) for s in seeds]
    return {"seeds": seeds, "change_pct": change, **mean_ci(change)}


def config_key(config: RunConfig) -> str:
    """Identity of a run configuration (the cache hash without code or file hashing)."""
    return canonical_json(config.to_dict())


def x_value(config: RunConfig, x_key: str | None) -> Any:
    """The value of the experiment axis ``x_key`` in ``config`` (None if it has none).

    ``x_key``: ``mpr``, ``volume_vphpl``, ``overrides.<dotted key>`` or
    ``node_params.<NodeClass>.<parameter>``.
    """
    if x_key is None:
        return None
    if x_key in ("mpr", "volume_vphpl", "seed", "controller"):
        value = getattr(config, x_key)
        return list(value) if isinstance(value, tuple) else value
    head, _, rest = x_key.partition(".")
    if head == "overrides":
        return config.overrides.get(rest)
    if head == "node_params":
        node, _, param = rest.partition(".")
        return config.node_params.get(node, {}).get(param)
    raise ValueError(f"x axis {x_key!r}: expected mpr, volume_vphpl, overrides.<key> or "
                     f"node_params.<Node>.<param>")


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def x_sort_key(x: Any) -> tuple:
    """Order of axis values: numbers ascending, then words (a categorical axis such as
    ``mpc.energy_objective``) alphabetically, then None (a run without the axis)."""
    if x is None:
        return (2, 0.0, "")
    if _is_number(x):
        return (0, float(x), "")
    return (1, 0.0, str(x))


def x_text(x: Any, scale: float = 1.0) -> str:
    """An axis value as tables and figures show it: a number times ``scale``, a word as is."""
    if x is None:
        return "-"
    return f"{x * scale:g}" if _is_number(x) else str(x)


def is_valid(outcome) -> bool:
    """A run that finished and whose CAV drove the whole evaluated segment."""
    return outcome.ok and outcome.metrics.get("segment_completed", True) is not False


def _number(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    return float(value) if math.isfinite(value) else None


def run_values(outcome) -> dict[str, float]:
    """The numeric metrics of one run, plus its wall times.

    ``run_wall_s`` is the run's process wall time; ``step_wall_s`` the bridge's wall time
    per 0.5 s simulation step (SUMO and every node in lockstep: the whole loop's
    computing per step).
    """
    values = {}
    for key, value in outcome.metrics.items():
        if key in METRIC_KEYS or key.startswith(METRIC_PREFIXES):
            number = _number(value)
            if number is not None:
                values[key] = number
    values["run_wall_s"] = float(outcome.wall_time_s)
    bridge = ((read_document(outcome.out_dir) or {}).get("summary") or {}).get("bridge") or {}
    steps, wall = _number(bridge.get("steps")), _number(bridge.get("wall_time_s"))
    if steps and wall is not None:
        values["step_wall_s"] = wall / steps
    return values


def point_stats(outcomes: Sequence, x_key: str | None) -> list[dict]:
    """One entry per (controller, x): counts, seeds and per-metric statistics."""
    groups: dict[tuple[str, str], list] = {}
    for outcome in outcomes:
        x = x_value(outcome.config, x_key)
        groups.setdefault((outcome.config.controller, canonical_json(x)), []).append(outcome)
    points = []
    for (controller, _), group in groups.items():
        valid = [o for o in group if is_valid(o)]
        per_run = [run_values(o) for o in valid]
        names = sorted({k for values in per_run for k in values})
        metrics = {}
        for name in names:
            pairs = [(o.config.seed, v[name]) for o, v in zip(valid, per_run) if name in v]
            metrics[name] = {**mean_std([v for _, v in pairs]),
                             "seeds": [s for s, _ in pairs], "values": [v for _, v in pairs]}
        points.append({
            "controller": controller, "x": x_value(group[0].config, x_key),
            "label": group[0].config.label(include_seed=False),
            "n_runs": len(group), "n_ok": sum(o.ok for o in group), "n_valid": len(valid),
            "seeds": sorted(o.config.seed for o in group), "metrics": metrics})
    return points


def paired_changes(outcomes: Sequence, treatment: str, baseline: str, x_key: str | None,
                   normalise: Callable[[RunConfig], RunConfig],
                   metrics: Iterable[str] = COMPARED_METRICS) -> list[dict]:
    """Relative change of ``treatment`` over ``baseline`` per x, from identical-seed pairs.

    The baseline run of a treatment run is the same configuration with the other
    controller, passed through ``normalise`` (which drops parameters the baseline does
    not read, so one baseline serves e.g. every LC threshold).
    """
    by_key = {config_key(o.config): o for o in outcomes}
    rows: dict[str, dict] = {}
    for outcome in outcomes:
        if outcome.config.controller != treatment:
            continue
        partner = by_key.get(config_key(normalise(replace(outcome.config, controller=baseline))))
        x = x_value(outcome.config, x_key)
        row = rows.setdefault(canonical_json(x), {
            "x": x, "treatment": treatment, "baseline": baseline, "n_pairs_expected": 0,
            "metrics": {m: {"seeds": [], "change_pct": [], "treatment": [], "baseline": []}
                        for m in metrics}})
        row["n_pairs_expected"] += 1
        if partner is None or not (is_valid(outcome) and is_valid(partner)):
            continue
        for metric, entry in row["metrics"].items():
            t, b = _number(outcome.metrics.get(metric)), _number(partner.metrics.get(metric))
            if t is None or b is None or b == 0.0:
                continue
            entry["seeds"].append(outcome.config.seed)
            entry["treatment"].append(t)
            entry["baseline"].append(b)
            entry["change_pct"].append(100.0 * (t / b - 1.0))
    for row in rows.values():
        for entry in row["metrics"].values():
            entry.update(mean_std(entry["change_pct"]))
            t, b = mean_std(entry["treatment"])["mean"], mean_std(entry["baseline"])["mean"]
            entry["ratio_of_means_pct"] = 100.0 * (t / b - 1.0) if t is not None and b else None
    return list(rows.values())


def find_point(points: Sequence[Mapping], controller: str, x: Any = None) -> Mapping | None:
    """The point of ``controller`` at ``x`` (None: the first of that controller)."""
    for point in points:
        if point["controller"] == controller and (x is None or _same(point["x"], x)):
            return point
    return None


def find_change(comparisons: Sequence[Mapping], treatment: str, baseline: str,
                x: Any = None, metric: str = "energy_road_load_J") -> Mapping | None:
    """The change entry of one comparison at ``x`` (None: the first one) for ``metric``."""
    for row in comparisons:
        if (row["treatment"], row["baseline"]) == (treatment, baseline) and \
                (x is None or _same(row["x"], x)):
            return row["metrics"].get(metric)
    return None


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return math.isclose(float(a), float(b), rel_tol=1e-9, abs_tol=1e-12)
    return a == b
