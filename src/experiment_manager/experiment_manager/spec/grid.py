"""A sweep's grid expanded into the ordered runs a runner executes (no ROS here).

Every run has a stable ``run_id`` (used for resuming) and a per-run seed derived with hashlib
from the sweep seed and the run's identity.
"""
from __future__ import annotations

import copy
import hashlib
import json
from typing import Any, List, Optional

from experiment_manager.spec import limits as sweep_limits
from experiment_manager.spec.axes import approach_rules, attack_settings, count_runs
from experiment_manager.spec.errors import SweepConfigError
from experiment_manager.spec.model import RunSpec, SweepSpec
from experiment_manager.spec.sections import APPROACH_ONLY_KEYS, KEYS_ADDED_LATER


def black_share(difficulty: float) -> float:
    """Share of black tiles for a difficulty ratio black/white: d / (1 + d)."""
    return difficulty / (1.0 + difficulty)


def derive_seed(*parts: Any) -> int:
    """A deterministic 63-bit seed from arbitrary parts (sha256 of their repr joined by '|')."""
    text = "|".join(_canonical(p) for p in parts)
    digest = hashlib.sha256(text.encode("utf-8")).digest()
    return int.from_bytes(digest[:8], "big") >> 1


def _canonical(value: Any) -> str:
    if isinstance(value, float):
        return repr(float(value))
    if isinstance(value, (dict, list, tuple)):
        return json.dumps(value, sort_keys=True, default=str)
    return str(value)


_HASHED_KEYS = ("robots", "seed", "max_time", "contract", "comm_range", "max_speed",
                "radio_loss", "agent", "arena", "chain")


def config_hash(spec: SweepSpec, approach: str) -> str:
    """Short hash of the configuration that is not spelled out in the run id.

    Execution-only keys (jobs, out, isolation, record, repetitions) are excluded: they do not
    change a run's outcome, so changing them keeps run ids (and resume) intact. A section key
    of :data:`~experiment_manager.spec.sections.KEYS_ADDED_LATER` at its default is left out,
    and one of :data:`~experiment_manager.spec.sections.APPROACH_ONLY_KEYS` from other approaches.
    """
    payload = {k: getattr(spec, k) for k in _HASHED_KEYS}
    dropped = [sk for sk, default in KEYS_ADDED_LATER.items() if payload[sk[0]].get(sk[1]) == default]
    dropped += [sk for sk, only in APPROACH_ONLY_KEYS.items() if approach != only]
    for section, key in dropped:
        if key in payload[section]:
            payload[section] = {k: v for k, v in payload[section].items() if k != key}
    text = json.dumps(payload, sort_keys=True, default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:6]


def _fmt_difficulty(d: float) -> str:
    return f"{d:g}"


def _attack_suffix(share: Optional[float], limit: bool) -> str:
    """Run-id part of the attack dimensions; empty at their defaults (old run ids stay)."""
    return (f"-h{share:g}" if share is not None else "") + ("" if limit else "-nolimit")


def expand_grid(spec: SweepSpec) -> List[RunSpec]:
    """All runs of a sweep in a deterministic order.

    Order: approach, rule, difficulty, byzantine, byzantine_style (each in the order listed),
    then repetition. ``run_id`` = ``{approach}-{rule}-d{difficulty}-b{byzantine}s{style}-r{rep:02d}-{hash}``.
    A setting with 0 Byzantine robots has no style: it runs once, with the first style listed
    (the report draws it into every style's panel).
    The seed depends on the sweep seed and the run identity (robots included), not on the
    other config, so changing e.g. ``max_time`` keeps arena layouts and draws comparable.
    """
    if count_runs(spec) > sweep_limits.MAX_RUNS:  # a SweepSpec built by hand, not by validate()
        raise SweepConfigError(f"grid: {count_runs(spec)} runs, more than {sweep_limits.MAX_RUNS} (docs/limits.md)")
    wall_s = spec.wall_limit_s
    runs: List[RunSpec] = []
    index = 0
    for approach in spec.approach:
        chash = config_hash(spec, approach)
        for rule in approach_rules(approach, spec.rule):
            for difficulty in spec.difficulty:
                for byz, style, share, limit in attack_settings(spec, approach):
                    for rep in range(spec.repetitions):
                        ident = (f"{approach}-{rule}-d{_fmt_difficulty(difficulty)}"
                                 f"-b{byz}s{style}-r{rep:02d}")
                        seed = derive_seed("run", spec.seed, spec.robots, ident)  # same arena for every share
                        runs.append(RunSpec(
                            attacker_hash_share=share, signer_limit=limit, max_wall_s=wall_s,
                            run_id=f"{ident}{_attack_suffix(share, limit)}-{chash}", index=index, approach=approach,
                            rule=rule, difficulty=difficulty,
                            black_share=black_share(difficulty), robots=spec.robots,
                            byzantine=byz, byzantine_style=style,
                            repetition=rep, seed=seed, max_time=spec.max_time,
                            contract=spec.contract, isolation=spec.isolation,
                            record=spec.record, comm_range=spec.comm_range,
                            max_speed=spec.max_speed, radio_loss=spec.radio_loss,
                            config_hash=chash, agent=copy.deepcopy(spec.agent),
                            arena=copy.deepcopy(spec.arena), chain=copy.deepcopy(spec.chain)))
                        index += 1
    ids = [r.run_id for r in runs]
    assert len(ids) == len(set(ids)), "run ids must be unique"
    return runs
