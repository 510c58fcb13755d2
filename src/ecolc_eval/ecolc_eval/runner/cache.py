"""The run cache: ``CACHE_DIR/<config hash>/metrics.json`` of every finished run.

A run counts as finished when its folder holds a ``metrics.json`` with status ``ok``;
a failed run's folder keeps its log for inspection and is run again next time (a
failure may be transient: a timeout on a busy machine, a node fixed since).
"""
from __future__ import annotations

import fcntl
import os
from contextlib import contextmanager
from pathlib import Path

from ecolc_eval.runner.metrics import METRICS_FILE, read_document


def run_dir(cache_dir: Path, config_hash: str) -> Path:
    """The folder of the run with this hash."""
    return Path(cache_dir) / config_hash


def finished_document(out_dir: Path) -> dict | None:
    """The metrics.json content of a successfully finished run folder, else None."""
    document = read_document(out_dir)
    if document is not None and document.get("status") == "ok":
        return document
    return None


def index_by_run_key(cache_dir: Path) -> dict[str, Path]:
    """run key (hash without code version) -> folder of a finished run, newest wins.

    Used when a sweep ignores code changes: a run made by other code counts as done.
    """
    found: dict[str, tuple[float, Path]] = {}
    for path in Path(cache_dir).glob(f"*/{METRICS_FILE}"):
        document = finished_document(path.parent)
        key = (document or {}).get("run_key")
        if key:
            mtime = path.stat().st_mtime
            if key not in found or mtime > found[key][0]:
                found[key] = (mtime, path.parent)
    return {key: folder for key, (_, folder) in found.items()}


@contextmanager
def run_lock(cache_dir: Path, config_hash: str):
    """Hold the lock of one run's cache entry, so two sweeps never run it at once.

    A second holder blocks until the first is done, then finds the result cached.
    """
    Path(cache_dir).mkdir(parents=True, exist_ok=True)
    fd = os.open(Path(cache_dir) / f".{config_hash}.lock", os.O_RDWR | os.O_CREAT, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)
