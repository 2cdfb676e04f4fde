#!/usr/bin/env python3
"""``make fuzz``: explore every fuzz target with random seeds for a bounded time each.

    python tools/fuzz_explore.py [--seconds 60] [--only TARGET ...]

Every ``test/fuzz_*_targets.py`` harness that has an explore mode (``--list`` and
``--explore``) runs each of its targets in its own subprocess for about ``--seconds``.  A
failing example is shrunk by hypothesis and saved by the harness in test/fuzz-regressions/;
a target that crashes the interpreter (a segfault saves nothing) leaves the input it was
trying, which is saved here.  The fixed replay of ``make test`` and CI runs every saved
example first.  Exit status 1 when any target failed or crashed.
"""
from __future__ import annotations

import argparse
import hashlib
import pathlib
import signal
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
REGRESSIONS = ROOT / "test" / "fuzz-regressions"
LAST_INPUT = "last-input.py"


def harnesses() -> list[pathlib.Path]:
    return sorted((ROOT / "test").glob("fuzz_*_targets.py"))


def targets_of(harness: pathlib.Path) -> list[str] | None:
    """The harness's targets, or None when it has no explore mode."""
    if "--explore" not in harness.read_text():
        return None
    proc = subprocess.run([sys.executable, "-W", "ignore", str(harness), "--list"],
                          capture_output=True, text=True, timeout=120)
    return proc.stdout.split() if proc.returncode == 0 else None


def save_crash_input(target: str, last: pathlib.Path) -> pathlib.Path:
    text = last.read_text()
    path = REGRESSIONS / f"{target}-{hashlib.sha256(text.encode()).hexdigest()[:12]}.py"
    path.write_text(text)
    return path


def explore(harness: pathlib.Path, target: str, seconds: float, examples: int) -> str:
    with tempfile.TemporaryDirectory(prefix="fuzz-") as work:
        t0 = time.monotonic()
        proc = subprocess.run(
            [sys.executable, "-W", "ignore", str(harness), target, str(examples), "--explore", str(seconds),
             "--regressions", str(REGRESSIONS), "--work-dir", work],
            capture_output=True, text=True, timeout=seconds * 4 + 300)
        took = time.monotonic() - t0
        if proc.returncode == 0:
            return f"ok ({took:.0f} s): {proc.stdout.strip().splitlines()[-1]}"
        last = pathlib.Path(work) / LAST_INPUT
        if proc.returncode < 0:
            how = f"CRASHED ({signal.Signals(-proc.returncode).name})"
            if last.exists():
                how += f"; input saved as {save_crash_input(target, last).relative_to(ROOT)}"
        else:
            how = "FAILED"
        return f"{how} after {took:.0f} s:\n{proc.stderr[-3000:]}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="exploring time per target")
    ap.add_argument("--examples", type=int, default=100, help="examples per round (a new seed each)")
    ap.add_argument("--only", nargs="*", default=None, metavar="TARGET", help="these targets only")
    args = ap.parse_args(argv)
    REGRESSIONS.mkdir(exist_ok=True)
    failed = 0
    for harness in harnesses():
        targets = targets_of(harness)
        if targets is None:
            print(f"{harness.relative_to(ROOT)}: no explore mode (--list/--explore), replayed by make test only")
            continue
        for target in targets:
            if args.only is not None and target not in args.only:
                continue
            outcome = explore(harness, target, args.seconds, args.examples)
            failed += not outcome.startswith("ok")
            print(f"{harness.name} {target}: {outcome}", flush=True)
    if failed:
        print(f"{failed} target(s) failed: the failing examples are in {REGRESSIONS.relative_to(ROOT)}/; "
              "fix the code, keep the examples (the replay runs them) and commit both")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
