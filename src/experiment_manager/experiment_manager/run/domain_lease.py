"""One ROS domain per run on this host, leased through a lock file (local and dask workers).

Runs of one host must never share a ROS domain: two arenas on one domain hear each other's
``/clock`` and radio, and a robot of one run then enrolls against the other run's clock.
Every worker — of this sweep, of another sweep started beside it, of a dask worker — takes
the first free domain from the per-host lock directory and holds it while it runs.
"""
from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Iterator, Optional

__all__ = ["DOMAIN_SPAN", "LOCK_DIR_NAME", "DomainLease"]

DOMAIN_SPAN = 100  # ROS domain ids wrap inside 1..DOMAIN_SPAN
LOCK_DIR_NAME = "poi-swarm-ros-domains"  # per host, under the temp directory: one lock file per domain


class DomainLease:
    """Hold one ROS domain id on this host for the duration of a run (an flock'ed lock file).

    Candidates are ``(base + j) % DOMAIN_SPAN + 1`` for j = 0, 1, ...; the first one no other
    process of this host holds is taken. The kernel drops the lock when the holder dies, so a
    killed worker frees its domain without clean-up.
    """

    def __init__(self, base: int, lock_dir: Optional[Path] = None, wait_s: float = 1.0) -> None:
        import tempfile

        self.base = int(base)
        self.lock_dir = Path(lock_dir) if lock_dir is not None else Path(tempfile.gettempdir()) / LOCK_DIR_NAME
        self.wait_s = wait_s
        self.domain: Optional[int] = None
        self._fd: Optional[int] = None

    def candidates(self) -> Iterator[int]:
        for j in range(DOMAIN_SPAN):
            yield (self.base + j) % DOMAIN_SPAN + 1

    def acquire(self) -> int:
        import fcntl

        self.lock_dir.mkdir(parents=True, exist_ok=True)
        while True:
            for domain in self.candidates():
                fd = os.open(str(self.lock_dir / f"{domain}.lock"), os.O_RDWR | os.O_CREAT, 0o600)
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except BlockingIOError:
                    os.close(fd)
                    continue
                self._fd, self.domain = fd, domain
                return domain
            time.sleep(self.wait_s)  # every domain of the span busy on this host: wait for one

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)  # closing the descriptor drops the flock
        self._fd = self.domain = None

    def __enter__(self) -> int:
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()
