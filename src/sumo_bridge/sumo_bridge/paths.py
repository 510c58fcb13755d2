"""Where the shipped scenarios live and where runs are written (no rclpy import)."""
from __future__ import annotations

import os
import time
from pathlib import Path

from ecolc_common.checkout import project_root

__all__ = ["new_run_dir"]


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
