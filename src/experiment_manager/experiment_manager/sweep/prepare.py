"""What the sweep does to its runs before any starts, for the CLI and the dashboard alike."""
from __future__ import annotations

import dataclasses

from experiment_manager.run.plan import check_plan, plan_run


def preflight(runs) -> None:
    """Every setting's node configuration checked, before any run starts. A setting's
    repetitions differ only in their seed, so its first repetition stands for all of them."""
    checked: set = set()
    for run in runs:
        if run.repetition != 0:
            continue
        try:
            check_plan(plan_run(run, derive_keys=False), checked)
        except ValueError as exc:
            raise ValueError(f"run {run.run_id}: {exc}") from exc


def with_record(run, single: bool):
    """``run`` recording a bag when it is the sweep's only run (``record`` left unset)."""
    return dataclasses.replace(run, record=single)
