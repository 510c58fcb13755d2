"""A small progress bar with an ETA, on stderr.

On a terminal one line is redrawn in place::

    sweep [##########----------]  12/24  50% ok 11 failed 1 | 0:42 elapsed, ETA 0:42

Elsewhere (a log file, CI) each finished run prints one line instead. The ETA divides
the elapsed time by the runs executed so far (cached runs cost nothing and do not count),
so it already reflects the number of parallel workers.
"""
from __future__ import annotations

import sys
import time
from typing import TextIO


def format_duration(seconds: float) -> str:
    """``75`` -> ``1:15``, ``3725`` -> ``1:02:05``."""
    seconds = int(round(max(0.0, seconds)))
    hours, rest = divmod(seconds, 3600)
    minutes, secs = divmod(rest, 60)
    return f"{hours}:{minutes:02d}:{secs:02d}" if hours else f"{minutes}:{secs:02d}"


class ProgressBar:
    """Counts finished runs of a sweep and shows them with an ETA."""

    def __init__(self, total: int, *, cached: int = 0, stream: TextIO | None = None,
                 enabled: bool = True, width: int = 20, label: str = "sweep"):
        self.total = total
        self.cached = cached
        self.ok = 0
        self.failed = 0
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.width = width
        self.label = label
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._start = time.monotonic()
        if enabled and total:
            self._emit(f"{total - cached} to run, {cached} cached" if not self.tty else None)

    @property
    def done(self) -> int:
        return self.cached + self.ok + self.failed

    def eta_s(self) -> float | None:
        """Estimated seconds until every run is done (None before the first one finishes)."""
        executed = self.ok + self.failed
        if self.done >= self.total:
            return 0.0
        if executed == 0:
            return None
        return (time.monotonic() - self._start) / executed * (self.total - self.done)

    def line(self) -> str:
        fraction = self.done / self.total if self.total else 1.0
        filled = int(round(fraction * self.width))
        eta = self.eta_s()
        return (f"{self.label} [{'#' * filled}{'-' * (self.width - filled)}] "
                f"{self.done:>{len(str(self.total))}}/{self.total} {fraction:4.0%} "
                f"ok {self.ok + self.cached} failed {self.failed} | "
                f"{format_duration(time.monotonic() - self._start)} elapsed, "
                f"ETA {'?' if eta is None else format_duration(eta)}")

    def update(self, ok: bool, what: str = "") -> None:
        """Count one finished run (``what`` names it on non-terminal output)."""
        if ok:
            self.ok += 1
        else:
            self.failed += 1
        self._emit(f"{'ok    ' if ok else 'FAILED'} {what}" if not self.tty else None)

    def _emit(self, note: str | None) -> None:
        if not self.enabled:
            return
        if self.tty:
            self.stream.write("\r" + self.line() + "\x1b[K")
        else:
            self.stream.write(self.line() + (f"  {note}" if note else "") + "\n")
        self.stream.flush()

    def close(self) -> None:
        if self.enabled and self.tty and self.total:
            self.stream.write("\n")
            self.stream.flush()
