"""What a sweep reports for one run: :class:`RunOutcome`."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ecolc_eval.runner.metrics import LOG_FILE
from ecolc_eval.runner.run_config import RunConfig

LOG_TAIL_LINES = 30


def log_tail(out_dir: Path, n_lines: int = LOG_TAIL_LINES) -> str:
    """The last ``n_lines`` lines of a run's log ("" if there is none)."""
    try:
        with open(Path(out_dir) / LOG_FILE, "rb") as f:
            f.seek(0, 2)
            f.seek(max(0, f.tell() - 64 * 1024))
            lines = f.read().decode("utf-8", errors="replace").splitlines()
    except OSError:
        return ""
    return "\n".join(lines[-n_lines:])


def lockstep_timeouts_of(document: dict) -> int | None:
    """How often the run's bridge stepped on without its answers (``lockstep_timeouts``).

    A lockstep run is deterministic only while the bridge waits for every answer of a
    step; a step whose answers came later than the bridge's ``lockstep_timeout_s`` (wall
    seconds) was taken with the last command held, so the run's result depends on the
    machine's load. Read from the run's bridge summary; None when the run has none (a
    failed run, a controller without the bridge's summary) or the count is malformed.
    """
    bridge = (document.get("summary") or {}).get("bridge")
    count = bridge.get("lockstep_timeouts") if isinstance(bridge, dict) else None
    if isinstance(count, bool) or not isinstance(count, int) or count < 0:
        return None
    return count


@dataclass
class RunOutcome:
    """One run of a sweep: finished now, found in the cache, or failed."""
    config: RunConfig
    config_hash: str
    status: str                 # "ok" | "failed"
    cached: bool                # True: taken from the cache, nothing was run
    out_dir: Path
    metrics: dict               # evaluation metrics (docs/method.md) (empty for a failed run)
    exit_code: int | None
    wall_time_s: float
    error: str | None = None
    log_tail: str = ""
    lockstep_timeouts: int | None = None   # see lockstep_timeouts_of; None: not known

    @property
    def lockstep_broken(self) -> bool:
        """True when this finished run took a step without its answers (load-dependent result).

        A failed run is reported as failed, not here.
        """
        return self.status == "ok" and bool(self.lockstep_timeouts)

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @classmethod
    def from_document(cls, config: RunConfig, config_hash: str, out_dir: Path, document: dict,
                      *, cached: bool) -> "RunOutcome":
        """Build from a run's metrics.json content; failed runs carry their log's tail."""
        status = document.get("status", "failed")
        return cls(config=config, config_hash=config_hash, status=status, cached=cached,
                   out_dir=Path(out_dir), metrics=dict(document.get("metrics") or {}),
                   exit_code=document.get("exit_code"),
                   wall_time_s=float(document.get("wall_time_s") or 0.0),
                   error=document.get("error"),
                   log_tail="" if status == "ok" else log_tail(out_dir),
                   lockstep_timeouts=lockstep_timeouts_of(document))

    def to_dict(self) -> dict:
        """Plain JSON data for a results file."""
        return {"label": self.config.label(), "config": self.config.to_dict(),
                "config_hash": self.config_hash, "status": self.status, "cached": self.cached,
                "out_dir": str(self.out_dir), "metrics": self.metrics,
                "exit_code": self.exit_code, "wall_time_s": self.wall_time_s,
                "error": self.error, "lockstep_timeouts": self.lockstep_timeouts}
