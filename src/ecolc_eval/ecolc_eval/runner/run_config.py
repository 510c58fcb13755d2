"""One run's configuration and its cache key.

A :class:`RunConfig` is everything that decides a run's result: the scenario file, the
seed, the market-penetration rate, the traffic volume, the controller, further scenario
overrides (dotted keys) and extra ROS parameters per node class.

Cache key (:meth:`RunConfig.config_hash`): sha256 of a canonical JSON document made of

* the configuration itself, *without* the scenario file's path (so the same scenario
  file at another path, e.g. on a cluster's shared disk, gives the same key),
* the sha256 of the scenario file's *content* (an edited scenario file reruns), and
* the code version: a hash of the sources of the project packages the controller's run
  involves (:mod:`ecolc_eval.runner.code_version`), so a code change reruns everything it may
  affect.

:meth:`RunConfig.run_key` is the same without the code version; the cache uses it to
find runs made by other code when a sweep is told to ignore code changes
(``--ignore-code-changes``).
"""
from __future__ import annotations

import copy
import hashlib
import json
from dataclasses import dataclass, field, fields
from functools import lru_cache
from pathlib import Path
from typing import Any, Mapping

#: Scenario keys that the dedicated fields set; they may not also appear in ``overrides``.
SEED_KEY = "seed"
MPR_KEY = "demand.mpr"
VOLUMES_KEY = "demand.volumes_vphpl"
LANES_KEY = "geometry.lanes"


def canonical_json(data: Any) -> str:
    """Deterministic JSON text: sorted keys, no whitespace, no NaN."""
    return json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)


def sha256_text(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


@lru_cache(maxsize=256)
def _file_sha256(path: str, mtime_ns: int, size: int) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def file_sha256(path: str | Path) -> str:
    """sha256 of a file's bytes (memoised per path, modification time and size)."""
    stat = Path(path).stat()
    return _file_sha256(str(path), stat.st_mtime_ns, stat.st_size)


def _plain(value: Any, what: str) -> Any:
    """A deep copy of ``value`` as plain JSON data; TypeError if it is not JSON-serialisable."""
    try:
        return json.loads(canonical_json(value))
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{what}: not JSON-serialisable ({exc})") from None


@dataclass(frozen=True, kw_only=True)
class RunConfig:
    """Everything that decides one run's result.

    ``mpr`` (0..1) and ``volume_vphpl`` (veh/h per lane: one number for every lane, or
    one per lane) left at ``None`` keep the scenario file's values. ``overrides`` are
    dotted scenario keys (``{"simulation.end_s": 120}``); ``node_params`` maps a node
    class name to ROS parameters (``{"PredictorNode": {"lc_threshold": 2.5}}``).
    ``record`` writes an MCAP bag of every topic into the run folder.
    """
    scenario_path: str
    seed: int
    controller: str
    mpr: float | None = None
    volume_vphpl: float | tuple[float, ...] | None = None
    overrides: Mapping[str, Any] = field(default_factory=dict)
    node_params: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    record: bool = False

    def __post_init__(self) -> None:
        def put(name: str, value: Any) -> None:
            object.__setattr__(self, name, value)

        put("scenario_path", str(Path(self.scenario_path).expanduser().resolve()))
        if isinstance(self.seed, bool) or int(self.seed) != self.seed:
            raise ValueError(f"seed: expected an integer, got {self.seed!r}")
        put("seed", int(self.seed))
        put("controller", str(self.controller))
        if self.mpr is not None:
            put("mpr", float(self.mpr))
        if self.volume_vphpl is not None:
            if isinstance(self.volume_vphpl, (list, tuple)):
                put("volume_vphpl", tuple(float(v) for v in self.volume_vphpl))
            else:
                put("volume_vphpl", float(self.volume_vphpl))
        put("overrides", _plain(dict(self.overrides), "overrides"))
        put("node_params", _plain({str(k): dict(v) for k, v in self.node_params.items()},
                                  "node_params"))
        put("record", bool(self.record))
        for key, value in ((SEED_KEY, self.seed), (MPR_KEY, self.mpr),
                           (VOLUMES_KEY, self.volume_vphpl)):
            clashes = [k for k in self.overrides if k == key or k.startswith(key + ".")]
            if clashes and value is not None:
                raise ValueError(f"overrides {clashes} clash with the dedicated field for {key}")

    def __hash__(self) -> int:
        return hash(canonical_json(self.to_dict()))

    # -- (de)serialisation --------------------------------------------------------------
    def to_dict(self) -> dict:
        """Plain JSON data (tuples become lists); :meth:`from_dict` inverts it."""
        out = {f.name: copy.deepcopy(getattr(self, f.name)) for f in fields(self)}
        if isinstance(out["volume_vphpl"], tuple):
            out["volume_vphpl"] = list(out["volume_vphpl"])
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "RunConfig":
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"unknown RunConfig keys {unknown}; allowed: {sorted(known)}")
        return cls(**dict(data))

    def label(self, include_seed: bool = True) -> str:
        """Short human-readable description, e.g. ``krauss seed=3 mpr=0.7 vol=1300``.

        Without the seed it names the run's grid point (the seeds of a point are averaged).
        """
        parts = [self.controller] + ([f"seed={self.seed}"] if include_seed else [])
        if self.mpr is not None:
            parts.append(f"mpr={self.mpr:g}")
        if self.volume_vphpl is not None:
            vol = self.volume_vphpl
            parts.append("vol=" + ("/".join(f"{v:g}" for v in vol) if isinstance(vol, tuple)
                                   else f"{vol:g}"))
        parts += [f"{k}={v}" for k, v in sorted(self.overrides.items())]
        for node, params in sorted(self.node_params.items()):
            parts += [f"{node}.{k}={v}" for k, v in sorted(params.items())]
        if Path(self.scenario_path).name != "default.yaml":
            parts.append(f"scenario={Path(self.scenario_path).name}")
        return " ".join(parts)

    # -- scenario overrides -------------------------------------------------------------
    def to_overrides(self) -> dict:
        """All scenario overrides of this run as dotted keys (``seed``, ``demand.mpr``, ...).

        A single volume is applied to every lane of the scenario.
        """
        out = dict(self.overrides)
        out[SEED_KEY] = self.seed
        if self.mpr is not None:
            out[MPR_KEY] = self.mpr
        if self.volume_vphpl is not None:
            if isinstance(self.volume_vphpl, tuple):
                out[VOLUMES_KEY] = list(self.volume_vphpl)
            else:
                out[VOLUMES_KEY] = [self.volume_vphpl] * self._lane_count()
        return out

    def _lane_count(self) -> int:
        """The scenario's lane count (overrides, then the file, then the built-in default)."""
        if LANES_KEY in self.overrides:
            return int(self.overrides[LANES_KEY])
        import yaml
        from sumo_bridge.scenario import Geometry

        data = yaml.safe_load(Path(self.scenario_path).read_text()) or {}
        geometry = data.get("geometry") if isinstance(data, dict) else None
        if isinstance(geometry, dict) and "lanes" in geometry:
            return int(geometry["lanes"])
        return Geometry().lanes

    # -- cache keys ---------------------------------------------------------------------
    def _key_document(self, include_code: bool) -> dict:
        config = self.to_dict()
        del config["scenario_path"]
        document = {"config": config, "scenario_sha256": file_sha256(self.scenario_path)}
        if include_code:
            from ecolc_eval.runner.code_version import code_version

            document["code_version"] = code_version(self.controller)
        return document

    def config_hash(self, include_code: bool = True) -> str:
        """sha256 (hex) of the configuration, the scenario file's content and the code version.

        With ``include_code=False`` the code version is left out (see :meth:`run_key`).
        """
        return sha256_text(canonical_json(self._key_document(include_code)))

    def run_key(self) -> str:
        """The cache key without the code version: equal for the same run under other code."""
        return self.config_hash(include_code=False)
