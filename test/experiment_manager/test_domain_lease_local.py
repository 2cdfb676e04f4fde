"""The local sweep's workers lease their ROS domain, so two sweeps on one host never share one.

Two sweeps started with the same ROS_DOMAIN_ID used to count their workers' domains from the
same base: their arenas' /clock reached each other's robots (enrollment refused, "stale
timestamp"). A worker now takes the first domain no other process of the host holds.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from experiment_manager.run.domain_lease import DomainLease

ROOT = Path(__file__).resolve().parents[2]
WORKER = """
import sys
from experiment_manager.sweep import worker
worker.init_worker(int(sys.argv[1]))
print(worker.worker_domain())
"""


def _worker_domain(base: int) -> int:
    paths = [str(p) for p in sorted((ROOT / "src").iterdir()) if (p / "setup.py").exists()]
    proc = subprocess.run([sys.executable, "-c", WORKER, str(base)], capture_output=True, text=True,
                          timeout=120, env={"PYTHONPATH": ":".join(paths), "PATH": "/usr/bin:/bin"})
    assert proc.returncode == 0, proc.stderr
    return int(proc.stdout.split()[-1])


def test_a_worker_skips_a_domain_another_process_holds():
    base = 77
    with DomainLease(base) as held:
        got = _worker_domain(base)
    assert got != held and 1 <= got <= 100
