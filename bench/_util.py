"""Small helpers shared by the benchmark scripts (not a benchmark itself).

* :func:`stats` - median / p99 / mean / max of samples in seconds, as milliseconds;
  :func:`timed` - result, wall and CPU time of one call;
* :func:`machine` - CPU count and load averages, printed and stored with every result;
* :func:`write_section` - merge one script's numbers into ``results/bench.json``
  (a dict keyed by script name; other scripts' sections are kept);
* :func:`repo_path` - paths relative to the repository root.

Every ``bench/bench_*.py`` script calls :func:`write_section` once at the end, so
``make bench`` leaves all numbers of the run in ``results/bench.json``.
"""
from __future__ import annotations

import datetime
import fcntl
import json
import math
import os
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
BENCH_JSON = REPO / "results" / "bench.json"


def repo_path(*parts: str) -> Path:
    """A path inside the repository."""
    return REPO.joinpath(*parts)


def stats(samples_s, cpu_s=None) -> dict:
    """Summary of wall-time samples [s] in milliseconds (CPU-time median when given)."""
    a = sorted(float(x) * 1e3 for x in samples_s)
    if not a:
        return {"n": 0}
    out = {"median_ms": _quantile(a, 0.5), "p99_ms": _quantile(a, 0.99), "mean_ms": sum(a) / len(a),
           "max_ms": a[-1], "n": len(a)}
    if cpu_s is not None and len(cpu_s):
        out["cpu_median_ms"] = _quantile(sorted(float(x) * 1e3 for x in cpu_s), 0.5)
    return out


def _quantile(sorted_values, q: float) -> float:
    """Linear-interpolated quantile (numpy's default) of an ascending list."""
    pos = (len(sorted_values) - 1) * q
    lo = math.floor(pos)
    hi = min(lo + 1, len(sorted_values) - 1)
    return sorted_values[lo] + (sorted_values[hi] - sorted_values[lo]) * (pos - lo)


def timed(fn):
    """``(fn(), wall seconds, CPU seconds of this process)``."""
    import time

    c0, t0 = time.process_time(), time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0, time.process_time() - c0


def fmt(s: dict) -> str:
    """``median x ms  p99 y ms (n=k)`` of a :func:`stats` dict."""
    if not s.get("n"):
        return "no samples"
    return f"median {s['median_ms']:8.2f} ms  p99 {s['p99_ms']:8.2f} ms  (n={s['n']})"


def machine() -> dict:
    """CPU count, 1/5/15-minute load averages and the time, for the record."""
    load = os.getloadavg() if hasattr(os, "getloadavg") else (math.nan,) * 3
    return {"cpus": os.cpu_count(), "load_average_1_5_15": [round(x, 2) for x in load],
            "time_utc": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
            "openblas_threads": os.environ.get("OPENBLAS_NUM_THREADS")}


def machine_line(info: dict | None = None) -> str:
    info = info or machine()
    la = info["load_average_1_5_15"]
    return f"{info['cpus']} CPUs, load average {la[0]:.2f} / {la[1]:.2f} / {la[2]:.2f} (1/5/15 min)"


def write_section(name: str, data: dict, path: Path = BENCH_JSON) -> Path:
    """Merge ``{name: data}`` into the JSON file at ``path`` (created if missing).

    A lock file (in the temp folder) serialises concurrent writers; an unreadable
    file is replaced.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    lock_path = Path(tempfile.gettempdir()) / f"ecolc-{path.name}.lock"
    with open(lock_path, "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            current = json.loads(path.read_text(encoding="utf-8")) if path.exists() else {}
            if not isinstance(current, dict):
                current = {}
        except (OSError, ValueError):
            current = {}
        current[name] = data
        tmp = path.with_suffix(".tmp")
        tmp.write_text(json.dumps(current, indent=2, sort_keys=True, default=_jsonable) + "\n", encoding="utf-8")
        os.replace(tmp, path)
    return path


def _jsonable(x):
    """numpy scalars/arrays and other stragglers as plain JSON values."""
    if hasattr(x, "tolist"):
        return x.tolist()
    if isinstance(x, Path):
        return str(x)
    return float(x)
