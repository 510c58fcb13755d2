"""Where the shipped scenarios live and where runs are written (no rclpy import)."""
from __future__ import annotations

import os
import time
from pathlib import Path


def project_root() -> Path | None:
    """The ecolc checkout this package runs from (``ECOLC_ROOT`` wins), if any."""
    env = os.environ.get("ECOLC_ROOT")
    if env:
        return Path(env)
    here = Path(__file__).resolve()
    for parent in here.parents:
        if (parent / "scenarios").is_dir() and (parent / "msg").is_dir():
            return parent
    return None


def new_run_dir(scenario_name: str, label: str) -> Path:
    """``runs/<UTC time>-<scenario>-<label>`` under the checkout (or the current folder)."""
    base = Path(os.environ.get("ECOLC_RUNS", (project_root() or Path.cwd()) / "runs"))
    stamp = time.strftime("%Y%m%dT%H%M%S", time.gmtime())
    path = base / f"{stamp}-{scenario_name}-{label}"
    n = 1
    while path.exists():
        n += 1
        path = base / f"{stamp}-{scenario_name}-{label}-{n}"
    return path
