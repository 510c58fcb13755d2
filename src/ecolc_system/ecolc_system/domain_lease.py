"""Lease a DDS domain id that no other evaluation run on this machine holds.

Every run spins the node graph on a domain of its own (docs/architecture.md): if two lockstep runs
shared one, each bridge would see the other's commands and the results would be wrong
without any error. A run therefore takes an exclusive ``flock`` on a lock file per domain
id in a folder of the machine's temp dir and keeps it for its lifetime; the kernel
releases it when the process ends, however it ends. This holds across the workers of one
sweep, across parallel sweeps and across Dask workers on the same host (other hosts do
not matter: discovery stays on localhost).

The ids come first from 215-232 — outside the range 1-100 that
:func:`ecolc_system.graph.pick_domain_id` gives tests and demos, and free of clashes with
Linux's ephemeral ports — then from 1-100 once those are all taken.
"""
from __future__ import annotations

import fcntl
import os
import tempfile
from pathlib import Path

#: Domain ids tried: the preferred range first, then the fallback range.
PREFERRED_DOMAINS = tuple(range(215, 233))
FALLBACK_DOMAINS = tuple(range(1, 101))

LOCK_DIR = Path(tempfile.gettempdir()) / "ecolc-dds-domains"


class DomainLease:
    """An exclusively held DDS domain id; release with :meth:`release` or by exiting."""

    def __init__(self, domain_id: int, fd: int):
        self.domain_id = domain_id
        self._fd: int | None = fd

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)   # closing the descriptor drops the flock
            self._fd = None

    def __enter__(self) -> "DomainLease":
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def _try_lock(domain_id: int) -> int | None:
    LOCK_DIR.mkdir(parents=True, exist_ok=True)
    fd = os.open(LOCK_DIR / f"{domain_id}.lock", os.O_RDWR | os.O_CREAT, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return None
    os.ftruncate(fd, 0)
    os.write(fd, f"{os.getpid()}\n".encode())
    return fd


def _rotated(pool: tuple[int, ...], start: int) -> tuple[int, ...]:
    k = start % len(pool)
    return pool[k:] + pool[:k]


def lease_domain(hint: int = 0) -> DomainLease:
    """Take a free domain id, searching each range from position ``hint`` on.

    Give concurrent runs different hints (their run index) so that they rarely try the
    same id first. Raises RuntimeError when every id is held.
    """
    candidates = _rotated(PREFERRED_DOMAINS, hint) + _rotated(FALLBACK_DOMAINS, hint)
    for domain_id in candidates:
        fd = _try_lock(domain_id)
        if fd is not None:
            return DomainLease(domain_id, fd)
    raise RuntimeError(f"all {len(candidates)} DDS domain ids are held "
                       f"(lock files in {LOCK_DIR})")
