"""The front door fuzzed: the sweep-file loader, ``--set`` lines and the dashboard's JSON
endpoints (a real dashboard on a loopback port, with status and live files of the fuzzer's making
in its DIR), each in a subprocess (``test/fuzz_frontdoor_targets.py``) with its memory capped and
a CPU limit re-armed before every input, so that a crash, a runaway input or an exhausted memory
fails the test. Here we assert the exit code and the outcome counts it reports."""
import json
import pathlib
import subprocess
import sys

import pytest

HARNESS = pathlib.Path(__file__).resolve().parents[1] / "fuzz_frontdoor_targets.py"

#: target -> examples (deterministic: derandomize=True)
EXAMPLES = {"sweep_file": 300, "set_lines": 300, "dashboard": 200}


def run_target(target: str, examples: int) -> dict:
    proc = subprocess.run([sys.executable, "-W", "ignore", str(HARNESS), target, str(examples)],
                          capture_output=True, text=True, timeout=900)
    how = f"killed by signal {-proc.returncode}" if proc.returncode < 0 else f"exit {proc.returncode}"
    assert proc.returncode == 0, f"fuzz target {target!r}: {how}; stderr tail:\n{proc.stderr[-3000:]}"
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    assert summary["target"] == target
    return summary


@pytest.mark.parametrize("target", sorted(EXAMPLES))
@pytest.mark.security(finding="fuzzing", attack="hypothesis fuzz of the front door's `{target}` in a subprocess "
                      "(memory capped, CPU limit per input)", engine="all",
                      outcome="no crash, only typed refusals (SweepConfigError; HTTP 4xx, never 500), bounded replies")
def test_front_door_fuzz_target_in_subprocess(target):
    summary = run_target(target, EXAMPLES[target])
    outcomes = summary["outcomes"]
    assert summary["examples"] == sum(outcomes.values()) >= EXAMPLES[target]
    refused = {k: v for k, v in outcomes.items() if "rejected" in k or k.endswith((":400", ":404", ":413", ":422"))}
    assert refused, f"{target}: nothing was refused: {outcomes}"
    assert not any(k.endswith(":500") for k in outcomes)
    if target == "dashboard":  # the fuzz reached the checks behind each endpoint, not only the front
        assert {k.rsplit(":", 1)[0] for k in outcomes} >= {"/api/sweeps", "/api/state", "/api/cancel"}, outcomes
        assert any(k == "/api/state:200" for k in outcomes), outcomes
