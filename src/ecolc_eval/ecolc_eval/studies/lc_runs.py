"""Recorded closed-loop runs for the lane-change calibration and the per-event metrics.

Each run is one ``python -m ecolc_eval.runner.single_run`` child process (the real node graph in
lockstep, MCAP bag recorded) into ``<root>/<name>/``; a run whose ``metrics.json`` says
``ok`` is not run again. At most ``workers`` runs at once.
"""
from __future__ import annotations

import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Optional


@dataclass(frozen=True)
class RecordedRunSpec:
    name: str
    seed: int
    controller: str = "eco-lc"
    mpr: float = 0.7
    volume_vphpl: float = 1300.0
    node_params: dict = field(default_factory=dict)
    record: bool = True

    def config(self, scenario_path: str) -> dict:
        return {"scenario_path": scenario_path, "seed": int(self.seed), "controller": self.controller,
                "mpr": float(self.mpr), "volume_vphpl": float(self.volume_vphpl),
                "node_params": self.node_params, "record": bool(self.record)}


def run_ok(out_dir: Path) -> bool:
    try:
        return json.loads((Path(out_dir) / "metrics.json").read_text()).get("status") == "ok"
    except (OSError, ValueError):
        return False


def run_all(specs: Iterable[RecordedRunSpec], root: Path, *, workers: int = 1,
            scenario_path: Optional[str] = None, timeout_s: float = 1800.0) -> list[Path]:
    """Run every spec not yet done into ``root/<name>``; returns the run folders."""
    from sumo_bridge.scenario import default_scenario_path

    scenario = str(scenario_path or default_scenario_path())
    root = Path(root)
    specs = list(specs)

    def one(spec: RecordedRunSpec) -> Path:
        out = root / spec.name
        if run_ok(out):
            return out
        out.mkdir(parents=True, exist_ok=True)
        cfg = out / "config.json"
        cfg.write_text(json.dumps(spec.config(scenario)))
        subprocess.run([sys.executable, "-m", "ecolc_eval.runner.single_run", str(cfg), str(out),
                        "--timeout-s", str(timeout_s)], stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL, check=False)
        print(f"  {spec.name}: {'ok' if run_ok(out) else 'FAILED'}", flush=True)
        return out

    with ThreadPoolExecutor(max_workers=max(1, int(workers))) as pool:
        return list(pool.map(one, specs))
