"""The keys of the sweep's three sections, ``agent``, ``arena`` and ``chain`` (no ROS here).

Each section maps key -> (kind, default, description). kind is one of "int>=0", "int>=1",
"float>0", "float>=0", "prob", "bool", "str:<a|b>", "budgets", "ints", "text", "any"
(:mod:`experiment_manager.spec.validate` checks a value against it).
A default of None means "the component's own default".

The chain keys are written out here (:data:`CHAIN_KEYS`); the agent and arena keys are derived
from the components' own config classes, so a key is valid exactly when the robot or arena node
understands it.

To add a chain key: a line in :data:`CHAIN_KEYS`, its default in ``config/defaults.yaml`` (a
test keeps the file in step) and, since a new key with a default would change every run's
``config_hash`` (the run id's last part, which resume matches on), an entry in
:data:`KEYS_ADDED_LATER` with that default, so sweeps made before the key existed keep their
run ids.
"""
from __future__ import annotations

import dataclasses
from typing import Any, Dict, Tuple

from arena_sim.config import ArenaConfig
from epuck_agent.config import AgentConfig

Schema = Dict[str, Tuple[str, Any, str]]

#: the ``chain`` section: epuck_agent.chain_adapter.CHAIN_PARAMETERS without the chain_ prefix
CHAIN_KEYS: Schema = {
    "pow_difficulty": ("int>=1", 400000, "constant PoW difficulty: ~10 s blocks with 10 miners at hash_budget 400"),
    "pow_work_scale": ("int>=1", 40, "k: PoW headers carry pow_difficulty/k and robots try hash_budget/k "
                       "keccaks a tick (the same chance per tick, k times less work); must divide pow_difficulty"),
    "pow_timing": ("str:searched|drawn", "drawn", "how a PoW miner finds its block's tick: drawn (the hashes to "
                   "the first solution drawn from their geometric law, the candidate built and its nonce "
                   "searched at that tick) or searched (candidate built on every head, nonces hashed tick by "
                   "tick); the same law of block times"),
    "hash_budget": ("int>=1", 400, "PoW hashes each robot may try per tick (its mining power)"),
    "hash_budget_by_robot": ("budgets", {}, "per-robot overrides {robot_id: hashes per tick}, e.g. a strong miner"),
    "block_period_s": ("int>=0", 1, "minimum block interval for PoI/PoA (s)"),
    "mine_always": ("bool", False, "seal blocks in every phase (default: only while disseminating)"),
    "vote_period_ticks": ("int>=1", 5, "DMVD/DMMD vote every N ticks while disseminating"),
    "certificate_validity_s": ("int>=1", 1_000_000, "PoI certificate lifetime (sim s), fixed so runs do "
                               "not depend on max_time"),
    "mine_window_s": ("float>=0", 30.0, "seal in the last N s of dissemination and while waiting for the "
                      "decision (thesis text: 30 s; its code: 3 s); 0 = the whole dissemination"),
    "gossip_while_exploring": ("bool", True, "relay chain traffic while exploring (false: only while "
                               "disseminating, as the thesis's code)"),
    "sybil_identities": ("int>=0", 5, "fresh identities a style-8 (Sybil) attacker funds and votes with "
                         "(at most 32)"),
    "poi_offset_rule": ("str:exact|thesis_code", "exact", "PoI slot: exact (the thesis text's Eq. 6.1/6.2) "
                        "or thesis_code (its Go code: only the parent counts, slot truncated)"),
    "quality_steps": ("int>=1", 10000, "on-chain quality resolution: quality truncated to 1/N "
                      "(the thesis's code: 100); must divide 10000"),
    # the arena carries these too (arena_sim.peer_links): plan_run copies them into its parameters
    "peer_model": ("str:radio|geth", "radio", "chain traffic over the radio (in range) or over geth peer links "
                   "as the thesis's controller set them up (radio neighbours added in its mining window, dropped "
                   "when it explores; any range once up)"),
    "peer_link_lag_s": ("float>=0", 1.0, "geth: how late a peer add or remove takes effect (a background "
                        "geth attach; an estimate, the published code gives none)"),
    "peer_drop": ("str:unheard|explore", "unheard", "geth: drop a peer once unheard in the window (the "
                  "published code) or keep it until the robot explores"),
    # the token economy (contract economy; poi_chain.contract.economy_params.EconomyParams, defaults as
    # Strobel, Pacheco & Dorigo 2023's experiment_volker.sol); estimates, threshold and tau in 1e-7 of a share
    "economy_initial_balance": ("int>=0", 0, "economy: tokens a robot registers with (Strobel: none)"),
    "economy_ticket_price": ("int>=1", 40, "economy: tokens a submission costs"),
    "economy_threshold": ("int>=1", 1_000_000, "economy: an estimate within this of the mean is paid back "
                          "(1e-7 of a share: 0.1)"),
    "economy_tau": ("int>=0", 20_000, "economy: converged once a round moves the mean less than this "
                    "(1e-7 of a share: 0.002)"),
    "economy_ubi_value": ("int>=0", 20, "economy: basic income per step of the block-height table"),
    "economy_ubi_block_unit": ("int>=1", 1, "economy: chain blocks per step-table block (1: Strobel's)"),
    "economy_min_round_robots": ("int>=1", 5, "economy: a round closes only with at least this many robots "
                                 "registered"),
}

#: the arena node's own parameters (arena_sim.arena_node), beside those of ArenaConfig
ARENA_NODE_KEYS: Schema = {
    "pace": ("float>=0", 0.0, "0 = lockstep as fast as possible; 1.0 = real time; 2.0 = twice"),
    "observer_period_ticks": ("int>=1", 10, "ticks between /arena/poses and /arena/radio"),
    "robot_timeout_s": ("float>0", 30.0, "wall seconds without an answer before a robot counts as dead"),
    "stop_rule": ("str:honest|all", "honest", "consensus of the non-Byzantine robots (honest, "
                  "Strobel's sub-swarm consensus) or of every robot (all, the thesis's code)"),
    "estimate_tolerance": ("prob", 0.02, "the estimate task: the run ends once the estimates the stop rule "
                           "counts lie within this of each other (max - min)"),
}

#: section keys added after sweeps existed -> their default: a run's config_hash includes
#: one only when it is set away from this default, so older run ids (and resume) stay valid
KEYS_ADDED_LATER: Dict[Tuple[str, str], Any] = {("arena", "stop_rule"): "honest", ("chain", "poi_offset_rule"): "exact",
                                                 ("chain", "peer_model"): "radio", ("chain", "peer_link_lag_s"): 1.0,
                                                 ("chain", "peer_drop"): "unheard", ("chain", "pow_timing"): "searched",
                                                 ("arena", "estimate_tolerance"): 0.02,
                                                 ("agent", "estimate_own_weight"): 0.2, ("agent", "wmsr_f"): 1,
                                                 ("agent", "avoidance"): "front_threshold",
                                                 ("agent", "avoid_alpha_deg"): 10.0, ("agent", "avoid_delta"): 0.5,
                                                 ("arena", "proximity_model"): "linear",
                                                 **{("chain", k): CHAIN_KEYS[k][1] for k in CHAIN_KEYS
                                                    if k.startswith("economy_")}}

#: section keys only one approach reads -> that approach: other approaches' run ids leave them out
#: whatever their value (a new default there changes no result, so it keeps their ids)
APPROACH_ONLY_KEYS: Dict[Tuple[str, str], str] = {("chain", "pow_timing"): "pow"}

# Keys the sweep sets itself (top-level flags or per-robot plan), not allowed in the sections.
_AGENT_OWNED = {"robot_id", "rule", "seed", "initial_opinion", "byzantine", "byzantine_style", "max_speed_m_s",
                "majority_share"}
_ARENA_OWNED = {"robot_count", "black_share", "seed", "comm_range_m", "radio_loss_prob", "max_speed_m_s",
                "peer_model", "peer_link_lag_s", "peer_drop"}  # the peer keys: from the chain section


def _kind_of(value: Any) -> str:
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, int):
        return "int>=0"
    if isinstance(value, float):
        return "float>=0"
    if isinstance(value, list) and all(isinstance(v, int) and not isinstance(v, bool) for v in value):
        return "ints"
    if isinstance(value, str):
        return "text"
    return "any"


def _schema_from_dataclass(cls: Any, owned: set) -> Schema:
    schema = {}
    for f in dataclasses.fields(cls):
        if f.name in owned or f.default is dataclasses.MISSING:
            continue
        default = list(f.default) if isinstance(f.default, tuple) else f.default  # as YAML holds it
        schema[f.name] = (_kind_of(default), default, f"{cls.__name__}.{f.name}")
    return schema


#: section -> its keys
SECTION_SCHEMA: Dict[str, Schema] = {
    "chain": CHAIN_KEYS,
    "agent": _schema_from_dataclass(AgentConfig, _AGENT_OWNED),
    "arena": {**_schema_from_dataclass(ArenaConfig, _ARENA_OWNED), **ARENA_NODE_KEYS},
}
