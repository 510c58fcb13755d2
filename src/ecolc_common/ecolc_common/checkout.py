"""Where the ecolc checkout is that this package runs from (no rclpy import)."""
from __future__ import annotations

import os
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
