"""A sweep file (YAML) to the list of :class:`~ecolc_eval.runner.run_config.RunConfig` it describes.

The grid is the product of its axes; every grid point runs with every seed::

    name: speed_control_vs_krauss        # optional, for people
    description: the paper's experiment (i)
    scenario: scenarios/default.yaml     # optional (the shipped default); a relative path is
                                         # looked up in the current folder, next to this
                                         # file, then in the checkout
    controllers: [krauss, eco-nolc]
    seeds: 20                            # a count (seeds 1..N) or a list of seeds
    mprs: [0.7]                          # optional; omitted: the scenario's value
    volumes_vphpl: [800, 1300, [1300, 900]]   # optional; a number (every lane) or one per lane
    overrides: {simulation.end_s: 200}   # scenario overrides of every run
    node_params: {PredictorNode: {lane_change.threshold: 2.5}}   # ROS parameters of every run
    axes:                                # optional further axes, dotted key -> values:
      node_params.PredictorNode.lane_change.threshold: [0.5, 1.0, 1.5]
      overrides.signal.green_s: [20, 25]
    record: false                        # write an MCAP bag per run
    more_seeds:                          # optional: more seeds for some runs (a headline
      - {seeds: 100, controllers: [eco-lc, eco-nolc], volumes_vphpl: [1300]}   # comparison)
    quick:                               # keys replaced under --quick (default: seeds: 3)
      seeds: 3
    study: {kind: pair, ...}             # what the file is for (ecolc_eval.studies.experiments);
                                         # not part of the grid

Each ``more_seeds`` entry is the grid again with the entry's keys replaced (``seeds``
and any of ``controllers``, ``mprs``, ``volumes_vphpl``, ``axes``): its runs are added to
the grid's, each configuration once. Under ``--quick`` the entries are dropped unless
the ``quick:`` part gives its own ``more_seeds``.
"""
from __future__ import annotations

import copy
import itertools
from pathlib import Path
from typing import Any, Mapping

import yaml

from ecolc_common.cli import UserError

from ecolc_eval.runner.run_config import RunConfig, canonical_json

GRID_KEYS = ("name", "description", "scenario", "controllers", "seeds", "mprs", "volumes_vphpl",
             "overrides", "node_params", "axes", "record", "more_seeds", "quick", "study")
MORE_SEEDS_KEYS = ("seeds", "controllers", "mprs", "volumes_vphpl", "axes")
QUICK_SEEDS = 3


class GridError(UserError):
    """A sweep file that does not describe a grid; the message names the key."""


def resolve_scenario(value: str | None, base_dir: Path) -> Path:
    """The scenario file a sweep names (``None`` or ``default``: the shipped one)."""
    from ecolc_common.checkout import project_root
    from sumo_bridge.scenario import default_scenario_path

    if value in (None, "default"):
        return default_scenario_path()
    path = Path(value).expanduser()
    candidates = [path] if path.is_absolute() else [Path.cwd() / path, base_dir / path]
    root = project_root()
    if root is not None and not path.is_absolute():
        candidates.append(root / path)
    for candidate in candidates:
        if candidate.is_file():
            return candidate.resolve()
    raise GridError(f"scenario: file {value!r} not found (looked in: "
                    f"{', '.join(str(c.parent) for c in candidates)})")


def _as_list(spec: Mapping[str, Any], key: str, default: list) -> list:
    value = spec.get(key)
    if value is None:
        return list(default)
    if not isinstance(value, list) or not value:
        raise GridError(f"{key}: expected a non-empty list, got {value!r}")
    return value


def _seeds(value: Any) -> list[int]:
    if isinstance(value, int) and not isinstance(value, bool) and value >= 1:
        return list(range(1, value + 1))
    if isinstance(value, list) and value and all(isinstance(s, int) for s in value):
        return value
    raise GridError(f"seeds: expected a count >= 1 or a list of integers, got {value!r}")


def _check_controllers(controllers: list) -> None:
    from ecolc_system.run_graph import CONTROLLERS

    unknown = [c for c in controllers if c not in CONTROLLERS]
    if unknown:
        raise GridError(f"controllers: {unknown} not among {', '.join(CONTROLLERS)}")


def _apply_axis(overrides: dict, node_params: dict, key: str, value: Any) -> None:
    head, _, rest = key.partition(".")
    if head == "overrides" and rest:
        overrides[rest] = value
    elif head == "node_params" and "." in rest:
        # node class names have no dot; ROS parameter names may (``lane_change.threshold``)
        node, param = rest.split(".", 1)
        node_params.setdefault(node, {})[param] = value
    else:
        raise GridError(f"axes.{key}: expected 'overrides.<dotted scenario key>' or "
                        f"'node_params.<NodeClass>.<parameter>'")


def expand_grid(spec: Mapping[str, Any], base_dir: Path = Path("."), quick: bool = False) \
        -> list[RunConfig]:
    """The run configurations of a parsed sweep file (see the module docstring)."""
    if not isinstance(spec, Mapping):
        raise GridError(f"sweep file: expected a mapping at the top level, got {spec!r}")
    unknown = sorted(set(spec) - set(GRID_KEYS))
    if unknown:
        raise GridError(f"{unknown[0]}: unknown key; allowed: {', '.join(GRID_KEYS)}")
    spec = dict(spec)
    if quick:
        quick_part = spec.get("quick") or {}
        if not isinstance(quick_part, Mapping):
            raise GridError(f"quick: expected a mapping, got {quick_part!r}")
        spec["more_seeds"] = None
        spec.update(quick_part)
        if "seeds" not in quick_part:
            spec["seeds"] = _seeds(spec.get("seeds", QUICK_SEEDS))[:QUICK_SEEDS]
    spec.pop("quick", None)
    more = spec.pop("more_seeds", None) or []
    if not isinstance(more, list) or not all(isinstance(e, Mapping) for e in more):
        raise GridError(f"more_seeds: expected a list of mappings, got {more!r}")
    configs = _expand(spec, base_dir)
    seen = {canonical_json(c.to_dict()) for c in configs}
    for k, entry in enumerate(more):
        bad = sorted(set(entry) - set(MORE_SEEDS_KEYS))
        if bad or "seeds" not in entry:
            raise GridError(f"more_seeds[{k}]: needs 'seeds' and may set only "
                            f"{', '.join(MORE_SEEDS_KEYS)}; got {sorted(entry)}")
        for config in _expand({**spec, **entry}, base_dir):
            key = canonical_json(config.to_dict())
            if key not in seen:
                seen.add(key)
                configs.append(config)
    return configs


def _expand(spec: Mapping[str, Any], base_dir: Path) -> list[RunConfig]:
    """The product of one grid's axes (no ``quick``, no ``more_seeds``)."""
    scenario = resolve_scenario(spec.get("scenario"), Path(base_dir))
    controllers = _as_list(spec, "controllers", ["krauss"])
    _check_controllers(controllers)
    seeds = _seeds(spec.get("seeds", 1))
    mprs = _as_list(spec, "mprs", [None])
    volumes = _as_list(spec, "volumes_vphpl", [None])
    axes = spec.get("axes") or {}
    if not isinstance(axes, Mapping):
        raise GridError(f"axes: expected a mapping of dotted keys to lists, got {axes!r}")
    axis_keys = list(axes)
    axis_values = [_as_list(axes, k, []) for k in axis_keys]
    base_overrides = dict(spec.get("overrides") or {})
    base_node_params = {k: dict(v) for k, v in (spec.get("node_params") or {}).items()}
    configs = []
    for mpr, volume, *point in itertools.product(mprs, volumes, *axis_values):
        overrides = copy.deepcopy(base_overrides)
        node_params = copy.deepcopy(base_node_params)
        for key, value in zip(axis_keys, point):
            _apply_axis(overrides, node_params, key, value)
        for controller in controllers:
            for seed in seeds:
                configs.append(RunConfig(
                    scenario_path=str(scenario), seed=seed, controller=controller, mpr=mpr,
                    volume_vphpl=tuple(volume) if isinstance(volume, list) else volume,
                    overrides=overrides, node_params=node_params,
                    record=bool(spec.get("record", False))))
    return configs


def load_grid(path: str | Path, quick: bool = False) -> list[RunConfig]:
    """The run configurations of a sweep YAML file."""
    path = Path(path)
    try:
        spec = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise GridError(f"{path}: cannot read sweep file: {exc}") from exc
    try:
        return expand_grid(spec or {}, base_dir=path.parent, quick=quick)
    except (GridError, ValueError, TypeError) as exc:
        raise GridError(f"{path}: {exc}") from None
