"""Sweep specification: load, validate and expand an experiment grid (no ROS here).

A sweep is described by one flat set of keys shared by the YAML file and the command line
(``--byzantine-style`` on the command line is the key ``byzantine_style``). Values given on
the command line override the file, the file overrides the built-in defaults
(:data:`DEFAULTS`, documented in ``config/defaults.yaml``). Three nested sections, ``agent``,
``arena`` and ``chain``, carry extra parameters for the components; their known keys are
validated too (:data:`SECTION_SCHEMA`).

Any unknown key or bad value raises :class:`SweepConfigError`, whose message names the key and
the offending value and, for a typo, suggests the closest valid key.

``expand_grid(spec)`` turns a spec into the ordered list of :class:`RunSpec` a runner executes;
every run has a stable ``run_id`` (used for resuming) and a per-run seed derived with hashlib
from the sweep seed and the run's identity.
"""
from __future__ import annotations

import copy
import dataclasses
import difflib
import hashlib
import json
import math
import os
import re
from dataclasses import dataclass, field
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple

from epuck_agent.config import (
    APPROACHES,  # one list for the robot and the sweep
    ATTACK_STYLES,
    BYZANTINE_STYLES as _AGENT_STYLES,
)
from experiment_manager.spec import limits as sweep_limits
from experiment_manager.spec.flags import add_bool_flag
from experiment_manager.spec.user_yaml import UserYamlError, excerpt, load_user_yaml

__all__ = [
    "SweepConfigError",
    "SweepSpec",
    "RunSpec",
    "DEFAULTS",
    "SECTION_SCHEMA",
    "RULES",
    "APPROACHES",
    "BYZANTINE_STYLES",
    "ISOLATION_MODES",
    "CONTRACTS",
    "load_sweep",
    "validate",
    "expand_grid",
    "count_runs",
    "black_share",
    "derive_seed",
    "add_sweep_arguments",
    "overrides_from_args",
]

RULES: Tuple[str, ...] = ("dmvd", "dc", "dmmd")
BYZANTINE_STYLES: Tuple[int, ...] = _AGENT_STYLES[1:]  # 1, 2, 3, 5 and the attack styles 6-9
ISOLATION_MODES: Tuple[str, ...] = ("composed", "process")
#: approaches whose blocks cost hash power; under the others a run is the same at any
#: attacker_hash_share (no engine reads it), so the sweep's share axis runs once there
HASH_POWER_APPROACHES: Tuple[str, ...] = ("pow",)
#: what a run id may look like where one comes from outside (a file name, a form, --cancel)
RUN_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,200}$")
CONTRACTS: Tuple[str, ...] = ("strobel", "native")

#: Built-in defaults of every top-level key (``config/defaults.yaml`` documents them; a test
#: keeps the two in sync).
DEFAULTS: Dict[str, Any] = {
    "robots": 10,
    "difficulty": [0.52],
    "rule": ["dmvd"],
    "approach": ["classical"],
    "byzantine": [0],
    "byzantine_style": 5,
    "repetitions": 10,
    "seed": 0,
    "max_time": 5000.0,
    "max_wall_s": None,
    "jobs": 1,
    "out": "results/sweep",
    "isolation": "composed",
    "contract": "strobel",
    "record": None,
    "comm_range": 0.5,
    "max_speed": 0.16,
    "radio_loss": 0.0,
    "profile": None,
    # attacks (Byzantine styles 6-9, docs/attacks.md): grid dimensions, off by default
    "attacker_hash_share": [],
    "signer_limit": [True],
    "agent": {},
    "arena": {},
    "chain": {},
}

_LIST_KEYS = ("difficulty", "rule", "approach", "byzantine", "byzantine_style", "attacker_hash_share", "signer_limit")
SECTIONS = ("agent", "arena", "chain")

# --------------------------------------------------------------------------------------------
# Nested sections: key -> (kind, default, description). kind is one of
# "int>=0", "int>=1", "float>0", "float>=0", "prob", "prob_open", "bool", "str:<a|b>".
# A default of None means "the component's own default".
# --------------------------------------------------------------------------------------------
SECTION_SCHEMA: Dict[str, Dict[str, Tuple[str, Any, str]]] = {
    # agent and arena are derived from the components' own config classes below, so a key
    # is valid here exactly when the robot or arena node understands it.
    "chain": {  # epuck_agent.chain_adapter.CHAIN_PARAMETERS (without the chain_ prefix)
        "pow_difficulty": ("int>=1", 400000, "constant PoW difficulty: ~10 s blocks with 10 miners at hash_budget 400"),
        "pow_work_scale": ("int>=1", 40, "k: PoW headers carry pow_difficulty/k and robots try hash_budget/k "
                           "keccaks a tick (the same chance per tick, k times less work); must divide pow_difficulty"),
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
    },

}

# Keys the sweep sets itself (top-level flags or per-robot plan), not allowed in the sections.
_AGENT_OWNED = {"robot_id", "rule", "seed", "initial_opinion", "byzantine", "byzantine_style", "max_speed_m_s",
                "majority_share"}
_ARENA_OWNED = {"robot_count", "black_share", "seed", "comm_range_m", "radio_loss_prob", "max_speed_m_s"}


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


def _schema_from_dataclass(cls: Any, owned: set) -> Dict[str, Tuple[str, Any, str]]:
    import dataclasses

    schema = {}
    for f in dataclasses.fields(cls):
        if f.name in owned or f.default is dataclasses.MISSING:
            continue
        default = list(f.default) if isinstance(f.default, tuple) else f.default  # as YAML holds it
        schema[f.name] = (_kind_of(default), default, f"{cls.__name__}.{f.name}")
    return schema


def _component_schemas() -> None:
    from arena_sim.config import ArenaConfig
    from epuck_agent.config import AgentConfig

    SECTION_SCHEMA["agent"] = _schema_from_dataclass(AgentConfig, _AGENT_OWNED)
    SECTION_SCHEMA["arena"] = _schema_from_dataclass(ArenaConfig, _ARENA_OWNED)
    # the arena node's own parameters (arena_sim.arena_node)
    SECTION_SCHEMA["arena"].update({
        "pace": ("float>=0", 0.0, "0 = lockstep as fast as possible; 1.0 = real time; 2.0 = twice"),
        "observer_period_ticks": ("int>=1", 10, "ticks between /arena/poses and /arena/radio"),
        "robot_timeout_s": ("float>0", 30.0, "wall seconds without an answer before a robot counts as dead"),
        "stop_rule": ("str:honest|all", "honest", "consensus of the non-Byzantine robots (honest, "
                      "Strobel's sub-swarm consensus) or of every robot (all, the thesis's code)"),
    })


_component_schemas()


class SweepConfigError(ValueError):
    """A sweep key or value is invalid; the message names the key and the value."""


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


# --------------------------------------------------------------------------------------------
# Spec objects
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep. List keys are tuples; sections are plain dicts (defaults filled)."""

    robots: int
    difficulty: Tuple[float, ...]
    rule: Tuple[str, ...]
    approach: Tuple[str, ...]
    byzantine: Tuple[int, ...]
    byzantine_style: Tuple[int, ...]
    repetitions: int
    seed: int
    max_time: float
    jobs: int
    out: str
    isolation: str
    contract: str
    record: Optional[bool]
    comm_range: float
    max_speed: float
    radio_loss: float
    agent: Dict[str, Any] = field(default_factory=dict)
    arena: Dict[str, Any] = field(default_factory=dict)
    chain: Dict[str, Any] = field(default_factory=dict)
    source: Optional[str] = field(default=None, compare=False)
    profile: Optional[str] = None
    attacker_hash_share: Tuple[float, ...] = ()
    signer_limit: Tuple[bool, ...] = (True,)
    #: wall seconds one run may take (None: derived from max_time and arena.pace)
    max_wall_s: Optional[float] = None

    @property
    def n_runs(self) -> int:
        return count_runs(self)

    @property
    def wall_limit_s(self) -> float:
        """The wall-clock limit of each run: ``max_wall_s`` or the one derived from max_time."""
        if self.max_wall_s is not None:
            return self.max_wall_s
        return sweep_limits.default_wall_s(self.max_time, float(self.arena.get("pace") or 0.0))

    def to_dict(self) -> Dict[str, Any]:
        """Plain dict of every key (lists as lists), loadable again with ``load_sweep``."""
        out = {}
        for name in DEFAULTS:
            value = getattr(self, name)
            out[name] = list(value) if isinstance(value, tuple) else copy.deepcopy(value)
        return out


@dataclass(frozen=True)
class RunSpec:
    """Everything a runner needs for one run."""

    run_id: str
    index: int
    approach: str
    rule: str
    difficulty: float
    black_share: float
    robots: int
    byzantine: int
    byzantine_style: int
    repetition: int
    seed: int
    max_time: float
    contract: str
    isolation: str
    record: Optional[bool]
    comm_range: float
    max_speed: float
    radio_loss: float
    config_hash: str
    agent: Dict[str, Any] = field(default_factory=dict)
    arena: Dict[str, Any] = field(default_factory=dict)
    chain: Dict[str, Any] = field(default_factory=dict)
    #: the attackers' share of all PoW hashes per tick (None: every robot has chain.hash_budget)
    attacker_hash_share: Optional[float] = None
    #: PoI signer limit on (the collusion experiment switches it off)
    signer_limit: bool = True
    #: wall seconds the run may take before it is stopped and recorded as timed out
    #: (None: the runner derives it from max_time)
    max_wall_s: Optional[float] = None

    @property
    def classical(self) -> bool:
        return self.approach == "classical"

    @property
    def majority_opinion(self) -> str:
        """The correct consensus colour ('white' whenever difficulty < 1)."""
        return "white" if self.difficulty < 1.0 else "black"

    def black_tiles(self, total_tiles: Optional[int] = None) -> int:
        """Number of black tiles in an arena of ``total_tiles`` (default from ``arena``)."""
        if total_tiles is None:
            total_tiles = int(self.arena.get("tiles_per_side", 20)) ** 2
        return int(round(total_tiles * self.black_share))

    def to_dict(self) -> Dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "RunSpec":
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise SweepConfigError(f"unknown RunSpec field(s): {', '.join(unknown)}")
        return cls(**dict(data))


# --------------------------------------------------------------------------------------------
# Loading and validation
# --------------------------------------------------------------------------------------------
def _suggest(key: str, valid: Iterable[str]) -> str:
    close = difflib.get_close_matches(str(key), list(valid), n=1, cutoff=0.5)
    return f"; did you mean '{close[0]}'?" if close else ""


def _fail(key: str, value: Any, why: str) -> SweepConfigError:
    return SweepConfigError(f"{key}: invalid value {excerpt(value)}: {why}")


def _above(key: str, value: Any, bound: Any) -> SweepConfigError:
    return _fail(key, value, f"must be <= {sweep_limits.bound_text(bound)} (the bound of {key}, docs/limits.md)")


def _split_bounded(key: str, value: Any) -> List[Any]:
    """:func:`_split_list`, refused beyond MAX_LIST_VALUES values."""
    if isinstance(value, (list, tuple)) and len(value) > sweep_limits.MAX_LIST_VALUES:
        raise _fail(key, value, f"at most {sweep_limits.MAX_LIST_VALUES} values (docs/limits.md)")
    out = _split_list(key, value)
    if len(out) > sweep_limits.MAX_LIST_VALUES:
        raise _fail(key, value, f"at most {sweep_limits.MAX_LIST_VALUES} values (docs/limits.md)")
    return out


def _split_list(key: str, value: Any) -> List[Any]:
    """A list value from YAML (list or scalar) or a flag ('a,b' or 'a b')."""
    if value is None:
        raise _fail(key, value, "must not be empty")
    if isinstance(value, str):
        parts = [p for p in value.replace(",", " ").split() if p]
        if not parts:
            raise _fail(key, value, "must not be empty")
        return parts
    if isinstance(value, (list, tuple)):
        out: List[Any] = []
        for item in value:
            if isinstance(item, str) and ("," in item or " " in item.strip()):
                out.extend(_split_list(key, item))
            else:
                out.append(item)
        if not out:
            raise _fail(key, value, "must not be empty")
        return out
    return [value]


def _as_int(key: str, value: Any, minimum: Optional[int] = None, maximum: Optional[int] = None) -> int:
    if isinstance(value, bool):
        raise _fail(key, value, "expected an integer")
    if isinstance(value, int):
        result = value
    elif isinstance(value, float) and value.is_integer():
        result = int(value)
    elif isinstance(value, str):
        try:
            result = int(value.strip())
        except ValueError:
            raise _fail(key, value, "expected an integer") from None
    else:
        raise _fail(key, value, "expected an integer")
    if minimum is not None and result < minimum:
        raise _fail(key, value, f"must be >= {minimum}")
    if maximum is not None and result > maximum:
        raise _above(key, value, maximum)
    return result


def _as_float(key: str, value: Any, maximum: Optional[float] = None) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise _fail(key, value, "expected a number")
    try:
        result = float(value.strip() if isinstance(value, str) else value)
    except (TypeError, ValueError, OverflowError):
        raise _fail(key, value, "expected a number") from None
    if not math.isfinite(result):
        raise _fail(key, value, "must be finite")
    if maximum is not None and result > maximum:
        raise _above(key, value, maximum)
    return result


def _as_bool_or_none(key: str, value: Any) -> Optional[bool]:
    if value is None or isinstance(value, bool):
        return value
    if isinstance(value, int) and value in (0, 1):
        return bool(value)
    if isinstance(value, str):
        low = value.strip().lower()
        if low in ("1", "true", "yes", "on"):
            return True
        if low in ("0", "false", "no", "off"):
            return False
        if low in ("", "null", "none", "default"):
            return None
    raise _fail(key, value, "expected true, false or null")


def _as_choice(key: str, value: Any, choices: Sequence[str]) -> str:
    text = str(value).strip().lower() if isinstance(value, (str, int, float)) else ""
    if text not in choices:
        raise SweepConfigError(
            f"{key}: invalid value {excerpt(value)}: expected one of {', '.join(choices)}"
            + _suggest(text[:sweep_limits.MAX_TEXT_CHARS], choices))
    return text


def _no_duplicates(key: str, values: Sequence[Any]) -> None:
    seen = set()
    for v in values:
        if v in seen:
            raise _fail(key, v, "listed twice")
        seen.add(v)


def _validate_section_value(section: str, key: str, kind: str, value: Any) -> Any:
    full = f"{section}.{key}"
    if value is None:
        return None
    bound = sweep_limits.section_bound(section, key, kind)
    if kind.startswith("int>="):
        return _as_int(full, value, int(kind[5:]), bound)
    if kind == "float>0":
        v = _as_float(full, value, bound)
        if v <= 0:
            raise _fail(full, value, "must be > 0")
        return v
    if kind == "float>=0":
        v = _as_float(full, value, bound)
        if v < 0:
            raise _fail(full, value, "must be >= 0")
        return v
    if kind == "prob":
        v = _as_float(full, value)
        if not 0.0 <= v <= 1.0:
            raise _fail(full, value, "must be within [0, 1]")
        return v
    if kind == "bool":
        v = _as_bool_or_none(full, value)
        return v
    if kind.startswith("str:"):
        return _as_choice(full, value, kind[4:].split("|"))
    if kind == "budgets":  # {robot id: hashes per tick}; ids checked against robots in validate()
        if not isinstance(value, Mapping):
            raise _fail(full, value, "expected a mapping {robot id: hashes per tick}")
        if len(value) > sweep_limits.TOP_LIMITS["robots"]:
            raise _fail(full, value, f"at most {sweep_limits.TOP_LIMITS['robots']} robots (docs/limits.md)")
        out = {}
        for k, v in value.items():
            rid = _as_int(f"{full} robot id", k, 0, sweep_limits.TOP_LIMITS["robots"] - 1)
            out[rid] = _as_int(f"{full}[{rid}]", v, 0, bound)
        return out
    if kind == "ints":  # a list of small whole numbers (agent.front_sensors); the component checks the range
        items = value if isinstance(value, (list, tuple)) else None
        if items is None or len(items) > sweep_limits.MAX_LIST_VALUES or not all(
                isinstance(v, int) and not isinstance(v, bool) for v in items):
            raise _fail(full, value, f"expected a list of at most {sweep_limits.MAX_LIST_VALUES} whole numbers")
        return [_as_int(full, v, 0, bound) for v in items]
    if kind == "text":  # one of the component's words; the component checks which
        if not isinstance(value, str) or len(value) > sweep_limits.MAX_TEXT_CHARS:
            raise _fail(full, value, f"expected a word of at most {sweep_limits.MAX_TEXT_CHARS} characters")
        return value
    if kind == "any":
        return value  # checked by the component's own config class before any run starts
    raise AssertionError(f"unknown schema kind {kind}")  # pragma: no cover


def _validate_section(section: str, value: Any) -> Dict[str, Any]:
    if value is None:
        value = {}
    if not isinstance(value, Mapping):
        raise _fail(section, value, "expected a mapping of parameters")
    schema = SECTION_SCHEMA[section]
    out = {k: spec[1] for k, spec in schema.items()}
    for key, item in value.items():
        if key not in schema:
            raise SweepConfigError(
                f"{section}.{excerpt(key, quote=False)}: unknown key (value {excerpt(item)}); valid keys: "
                f"{', '.join(sorted(schema))}" + _suggest(str(key)[:sweep_limits.MAX_TEXT_CHARS], schema))
        out[key] = _validate_section_value(section, key, schema[key][0], item)
    return out


def _unknown_key(key: Any, value: Any, where: str = "") -> SweepConfigError:
    name = excerpt(key, quote=False)
    return SweepConfigError(f"{name}: unknown key{where} (value {excerpt(value)})"
                            + _suggest(str(key)[:sweep_limits.MAX_TEXT_CHARS], DEFAULTS)
                            + f" (valid keys: {', '.join(DEFAULTS)})")


def _check_pace_and_wall(max_time: float, pace: Any, max_wall_s: Optional[float]) -> None:
    """A run must end: a positive pace is not glacial, and the wall limit it gets is bounded."""
    pace = float(pace or 0.0)
    if 0 < pace < sweep_limits.MIN_PACE:
        raise _fail("arena.pace", pace, f"must be 0 (as fast as possible) or >= {sweep_limits.MIN_PACE:g} "
                                        "(docs/limits.md)")
    if max_wall_s is None:
        derived = sweep_limits.default_wall_s(max_time, pace)
        bound = sweep_limits.TOP_LIMITS["max_wall_s"]
        if derived > bound:
            raise SweepConfigError(
                f"max_wall_s: max_time {max_time:g} at arena.pace {pace:g} gives each run a wall-clock limit of "
                f"{derived:.0f} s, more than the bound {bound:.0f} s (docs/limits.md): lower max_time, raise "
                f"arena.pace or state max_wall_s")


def _attack_setting_count(approach: str, byzantine: Sequence[int], styles: Sequence[int],
                          shares: Sequence[float], signer_limits: Sequence[bool]) -> int:
    """How many (Byzantine, style, share, signer limit) settings :func:`_attack_settings` yields."""
    n_limits = len(signer_limits) if approach == "poi" else 1
    total = 0
    for byz in byzantine:
        for style in (styles[:1] if byz == 0 else styles):
            attacked = byz > 0 and style in ATTACK_STYLES and approach in HASH_POWER_APPROACHES
            total += ((len(shares) or 1) if attacked else 1) * n_limits
    return total


def _grid_count(approach, rule, difficulty, byzantine, styles, shares, signer_limits, repetitions) -> int:
    settings = sum(_attack_setting_count(a, byzantine, styles, shares, signer_limits) for a in approach)
    return settings * len(rule) * len(difficulty) * repetitions


def _check_grid(approach, rule, difficulty, byzantine, styles, shares, signer_limits, repetitions,
                robots: int) -> None:
    """Refuse a grid above MAX_RUNS (or MAX_ROBOT_RUNS) from its axes' lengths, before a run of it exists."""
    n = _grid_count(approach, rule, difficulty, byzantine, styles, shares, signer_limits, repetitions)
    axes = (f"{len(approach)} approach x {len(rule)} rule x {len(difficulty)} difficulty x {len(byzantine)} "
            f"byzantine x {len(styles)} byzantine_style x {repetitions} repetitions, attack settings included")
    if n > sweep_limits.MAX_RUNS:
        raise SweepConfigError(f"grid: invalid value {n} runs ({axes}): must be <= {sweep_limits.MAX_RUNS} runs "
                               "(docs/limits.md)")
    if n * robots > sweep_limits.MAX_ROBOT_RUNS:
        raise SweepConfigError(f"grid: invalid value {n} runs of {robots} robots = {n * robots} robot-runs ({axes}): "
                               f"must be <= {sweep_limits.MAX_ROBOT_RUNS} robot-runs (docs/limits.md)")


def count_runs(spec: SweepSpec) -> int:
    """``len(expand_grid(spec))``, counted without building a run."""
    return _grid_count(spec.approach, spec.rule, spec.difficulty, spec.byzantine, spec.byzantine_style,
                       spec.attacker_hash_share, spec.signer_limit, spec.repetitions)


def validate(raw: Mapping[str, Any], source: Optional[str] = None) -> SweepSpec:
    """Validate a merged mapping (defaults already applied) into a :class:`SweepSpec`."""
    for key in raw:
        if key not in DEFAULTS:
            raise _unknown_key(key, raw[key])
    r = {**DEFAULTS, **raw}
    top = sweep_limits.TOP_LIMITS

    robots = _as_int("robots", r["robots"], 1, top["robots"])

    difficulty: List[float] = []
    for item in _split_bounded("difficulty", r["difficulty"]):
        d = _as_float("difficulty", item)
        if not 0.0 < d < 1.0:
            raise _fail("difficulty", item,
                        "the black/white ratio must be > 0 and < 1 (white is the majority)")
        difficulty.append(d)
    _no_duplicates("difficulty", difficulty)

    rule = [_as_choice("rule", x, RULES) for x in _split_bounded("rule", r["rule"])]
    _no_duplicates("rule", rule)
    approach = [_as_choice("approach", x, APPROACHES)
                for x in _split_bounded("approach", r["approach"])]
    _no_duplicates("approach", approach)

    byzantine = [_as_int("byzantine", x, 0) for x in _split_bounded("byzantine", r["byzantine"])]
    _no_duplicates("byzantine", byzantine)
    for b in byzantine:
        if b >= robots:
            raise _fail("byzantine", b, f"must be fewer than robots ({robots})")

    style = []
    for item in _split_bounded("byzantine_style", r["byzantine_style"]):
        style.append(_as_int("byzantine_style", item))
        if style[-1] not in BYZANTINE_STYLES:
            raise _fail("byzantine_style", item,
                        "expected 1 (always white), 2 (always black), 3 (half/half), "
                        "5 (always black with quality 1.0) or an attack: 6 selfish mining, "
                        "7 collusion, 8 Sybil, 9 selfish without a certificate")
    _no_duplicates("byzantine_style", style)

    repetitions = _as_int("repetitions", r["repetitions"], 1, top["repetitions"])
    seed = _as_int("seed", r["seed"], 0, top["seed"])
    max_time = _as_float("max_time", r["max_time"], top["max_time"])
    if max_time <= 0:
        raise _fail("max_time", r["max_time"], "must be > 0 simulated seconds")
    max_wall_s = None
    if r["max_wall_s"] is not None and not (isinstance(r["max_wall_s"], str) and r["max_wall_s"].strip().lower()
                                            in ("", "null", "none", "default")):
        max_wall_s = _as_float("max_wall_s", r["max_wall_s"], top["max_wall_s"])
        if max_wall_s < sweep_limits.MIN_WALL_S:
            raise _fail("max_wall_s", r["max_wall_s"], f"must be >= {sweep_limits.MIN_WALL_S:g} wall seconds")
    jobs = _as_int("jobs", r["jobs"], 1, top["jobs"])
    out = r["out"]
    if isinstance(out, os.PathLike):
        out = os.fspath(out)
    if not isinstance(out, str) or not out.strip() or len(out) > 4096 or "\x00" in out:
        raise _fail("out", out, "expected a directory path")
    isolation = _as_choice("isolation", r["isolation"], ISOLATION_MODES)
    contract = _as_choice("contract", r["contract"], CONTRACTS)
    record = _as_bool_or_none("record", r["record"])
    comm_range = _as_float("comm_range", r["comm_range"], top["comm_range"])
    if comm_range <= 0:
        raise _fail("comm_range", r["comm_range"], "must be > 0 metres")
    max_speed = _as_float("max_speed", r["max_speed"], top["max_speed"])
    if max_speed <= 0:
        raise _fail("max_speed", r["max_speed"], "must be > 0 m/s")
    radio_loss = _as_float("radio_loss", r["radio_loss"])
    if not 0.0 <= radio_loss < 1.0:
        raise _fail("radio_loss", r["radio_loss"], "a loss probability must be in [0, 1)")

    sections = {s: _validate_section(s, r[s]) for s in SECTIONS}
    chain_schema = SECTION_SCHEMA["chain"]  # null: the default, which the nodes use too
    scale, pow_difficulty = (chain_schema[k][1] if sections["chain"][k] is None else sections["chain"][k]
                             for k in ("pow_work_scale", "pow_difficulty"))
    if pow_difficulty % scale:
        raise _fail("chain.pow_work_scale", scale, f"must divide chain.pow_difficulty ({pow_difficulty}): "
                    "headers carry pow_difficulty / pow_work_scale")
    _check_pace_and_wall(max_time, sections["arena"].get("pace"), max_wall_s)
    budgets = sections["chain"]["hash_budget_by_robot"] or {}
    for rid in budgets:
        if rid >= robots:
            raise _fail("chain.hash_budget_by_robot", budgets,
                        f"robot {rid} does not exist in a swarm of {robots} (ids 0-{robots - 1})")
    profile = r["profile"]
    if profile is not None and (not isinstance(profile, str) or not profile.strip()):
        raise _fail("profile", profile, "expected a profile name (config/profiles/NAME.yaml)")

    raw_shares = r["attacker_hash_share"]
    shares = [] if raw_shares in (None, [], ()) else [
        _as_float("attacker_hash_share", x) for x in _split_bounded("attacker_hash_share", raw_shares)]
    for x in shares:
        if not 0.0 <= x < 1.0:
            raise _fail("attacker_hash_share", x, "a share of the hash power must be in [0, 1)")
    _no_duplicates("attacker_hash_share", shares)
    # shares apply to the attack styles (6-9) only; other styles run once (see _attack_settings)
    limits = [_as_bool_or_none("signer_limit", x) for x in _split_bounded("signer_limit", r["signer_limit"])]
    if not limits or any(x is None for x in limits):
        raise _fail("signer_limit", r["signer_limit"], "expected true and/or false")
    _no_duplicates("signer_limit", limits)
    _check_grid(approach, rule, difficulty, byzantine, style, shares, limits, repetitions, robots)

    return SweepSpec(
        max_wall_s=max_wall_s, attacker_hash_share=tuple(shares), signer_limit=tuple(limits),
        robots=robots, difficulty=tuple(difficulty), rule=tuple(rule),
        approach=tuple(approach), byzantine=tuple(byzantine), byzantine_style=tuple(style),
        repetitions=repetitions, seed=seed, max_time=max_time, jobs=jobs, out=str(out),
        isolation=isolation, contract=contract, record=record, comm_range=comm_range,
        max_speed=max_speed, radio_loss=radio_loss, source=source, profile=profile, **sections)


def _normalise_key(key: str) -> str:
    return str(key).strip().lstrip("-").replace("-", "_")


def _merge_overrides(base: Dict[str, Any], overrides: Mapping[str, Any]) -> None:
    for key, value in overrides.items():
        if value is None:
            continue  # an argparse flag that was not given (use "null" to reset record)
        name = _normalise_key(key)
        if "." in name:  # "agent.exploration_mean_s" style
            section, sub = name.split(".", 1)
            if section not in SECTIONS:
                raise SweepConfigError(
                    f"{excerpt(name, quote=False)}: unknown section {excerpt(section)} (value {excerpt(value)})"
                    + _suggest(section[:sweep_limits.MAX_TEXT_CHARS], SECTIONS))
            current = base.get(section)
            current = dict(current) if isinstance(current, Mapping) else {}
            current[sub] = value
            base[section] = current
        elif name in SECTIONS and isinstance(value, Mapping):
            current = base.get(name)
            current = dict(current) if isinstance(current, Mapping) else {}
            current.update({_normalise_key(k): v for k, v in value.items()})
            base[name] = current
        else:
            base[name] = value


def _read_yaml_mapping(source: str, what: str) -> Dict[str, Any]:
    import yaml  # local import keeps the module importable without PyYAML for RunSpec use

    if not os.path.isfile(source):
        raise SweepConfigError(f"{what} not found: {source}")
    try:
        with open(source, "r", encoding="utf-8") as fh:
            data = load_user_yaml(fh)
    except yaml.YAMLError as exc:
        raise SweepConfigError(f"{source}: not valid YAML: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SweepConfigError(f"{source}: cannot read the {what}: {exc.__class__.__name__}") from None
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise SweepConfigError(f"{source}: expected a mapping of sweep keys at the top level")
    out = {str(k): v for k, v in data.items()}
    for key in out:
        if key not in DEFAULTS:
            raise _unknown_key(key, out[key], f" in {source}")
    return out


PROFILE_DIR = os.path.join("config", "profiles")


#: a profile's name: a file name under config/profiles/ without its .yaml, never a path
PROFILE_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_-]{0,63}$")


def profile_path(name: str, start: Optional[str] = None, allow_path: bool = False) -> str:
    """``config/profiles/NAME.yaml`` found from ``start`` (default: cwd) upwards; with
    ``allow_path`` (the command line only, never the dashboard) NAME may also be a YAML file."""
    if allow_path and name.endswith((".yaml", ".yml")) and os.path.isfile(name):
        return name
    if not PROFILE_NAME.match(name):
        raise SweepConfigError(f"profile: invalid value {excerpt(name)}: expected the name of a profile in "
                               f"{PROFILE_DIR} (letters, digits, - and _)"
                               + ("" if allow_path else "; a file path is accepted on the command line only"))
    here = os.path.abspath(start or os.getcwd())
    known: set = set()
    while True:
        folder = os.path.join(here, PROFILE_DIR)
        candidate = os.path.join(folder, f"{name}.yaml")
        if os.path.isfile(candidate):
            return candidate
        known.update(f[:-5] for f in _listdir(folder) if f.endswith(".yaml"))
        parent = os.path.dirname(here)
        if parent == here:
            break
        here = parent
    hint = f"; known profiles: {', '.join(sorted(known))}" + _suggest(name, known) if known else ""
    raise SweepConfigError(f"profile: invalid value {name!r}: no {PROFILE_DIR}/{name}.yaml in "
                           f"this directory or above{hint}")


def _listdir(path: str) -> List[str]:
    try:
        return os.listdir(path)
    except OSError:
        return []


def _layer(base: Dict[str, Any], data: Mapping[str, Any]) -> None:
    """Put ``data``'s keys over ``base``; section mappings merge key by key."""
    for key, value in data.items():
        if key in SECTIONS and isinstance(value, Mapping) and isinstance(base.get(key), Mapping):
            base[key] = {**base[key], **value}
        else:
            base[key] = value


def load_sweep(yaml_path: Optional[str] = None,
               overrides: Optional[Mapping[str, Any]] = None, allow_profile_path: bool = False) -> SweepSpec:
    """Defaults <- profile (if any) <- YAML file (if any) <- overrides (flags; ``None`` = not given).

    Override keys may be spelled as flags (``--byzantine-style``) or keys
    (``byzantine_style``); list values may be comma-separated strings; section values may be
    dicts (``{"agent": {...}}``) or dotted keys (``"agent.listen_s"``). The profile is named by
    the ``profile`` key (flag or file) and read from ``config/profiles/NAME.yaml``; it holds
    sweep keys like any sweep file and is validated the same way; only with
    ``allow_profile_path`` (the ``sweep`` command line) may it name a YAML file instead.
    """
    file_data: Dict[str, Any] = {}
    source = None
    if yaml_path is not None:
        source = os.fspath(yaml_path)
        file_data = _read_yaml_mapping(source, "sweep file")
    flags: Dict[str, Any] = {}
    if overrides:
        # Unknown flag names are reported before merging so the message names the flag.
        for key, value in overrides.items():
            name = _normalise_key(key)
            if "." not in name and name not in DEFAULTS:
                raise _unknown_key(name, value)
        _merge_overrides(flags, overrides)
    merged: Dict[str, Any] = {}
    profile = flags.get("profile", file_data.get("profile"))
    if isinstance(profile, str) and profile.strip():
        path = profile_path(profile.strip(), allow_path=allow_profile_path)
        profile_data = _read_yaml_mapping(path, "profile")
        if "profile" in profile_data:
            raise SweepConfigError(f"{path}: a profile cannot name another profile")
        _layer(merged, profile_data)
    _layer(merged, file_data)
    _layer(merged, flags)
    return validate(merged, source=source)


# --------------------------------------------------------------------------------------------
# Grid expansion
# --------------------------------------------------------------------------------------------
_HASHED_KEYS = ("robots", "seed", "max_time", "contract", "comm_range", "max_speed",
                "radio_loss", "agent", "arena", "chain")


#: section keys added after sweeps existed: hashed only when set away from this default, so
#: the run ids (and resume) of sweeps made before the key existed stay valid
_HASHED_ONLY_WHEN_SET = {("arena", "stop_rule"): "honest", ("chain", "poi_offset_rule"): "exact"}


def config_hash(spec: SweepSpec) -> str:
    """Short hash of the configuration that is not spelled out in the run id.

    Execution-only keys (jobs, out, isolation, record, repetitions) are excluded: they do not
    change a run's outcome, so changing them keeps run ids (and resume) intact.
    """
    payload = {k: getattr(spec, k) for k in _HASHED_KEYS}
    for (section, key), default in _HASHED_ONLY_WHEN_SET.items():
        if payload[section].get(key) == default:
            payload[section] = {k: v for k, v in payload[section].items() if k != key}
    text = json.dumps(payload, sort_keys=True, default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:6]


def _fmt_difficulty(d: float) -> str:
    return f"{d:g}"


def _byzantine_settings(spec: SweepSpec) -> List[Tuple[int, int]]:
    """(number of Byzantine robots, style) pairs; 0 robots once, with the first style."""
    pairs: List[Tuple[int, int]] = []
    for byz in spec.byzantine:
        styles = spec.byzantine_style[:1] if byz == 0 else spec.byzantine_style
        pairs.extend((byz, style) for style in styles)
    return pairs


def _attack_settings(spec: SweepSpec, approach: str) -> List[Tuple[int, int, Optional[float], bool]]:
    """(Byzantine robots, style, attacker hash share, signer limit): shares only for attack
    styles with attackers under an engine with hash power (elsewhere one run, share None),
    signer-limit values only for PoI (others: the first value)."""
    out = []
    limits = spec.signer_limit if approach == "poi" else spec.signer_limit[:1]
    for byz, style in _byzantine_settings(spec):
        attacked = byz > 0 and style in ATTACK_STYLES and approach in HASH_POWER_APPROACHES
        shares = (spec.attacker_hash_share or (None,)) if attacked else (None,)
        out.extend((byz, style, share, limit) for share in shares for limit in limits)
    return out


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
    chash = config_hash(spec)
    wall_s = spec.wall_limit_s
    runs: List[RunSpec] = []
    index = 0
    for approach in spec.approach:
        for rule in spec.rule:
            for difficulty in spec.difficulty:
                for byz, style, share, limit in _attack_settings(spec, approach):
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


# --------------------------------------------------------------------------------------------
# argparse helpers for the sweep CLI (the CLI itself lives in cli/sweep.py)
# --------------------------------------------------------------------------------------------
FLAG_HELP = {
    "robots": "number of robots",
    "difficulty": "black/white tile ratio(s), comma-separated, each in (0, 1)",
    "rule": "decision rule(s): dmvd, dc, dmmd (comma-separated)",
    "approach": "approach(es): classical, pow, poi, poa (comma-separated)",
    "byzantine": "number(s) of Byzantine robots (comma-separated)",
    "byzantine_style": "Byzantine style(s), comma-separated: 1 white, 2 black, 3 half/half, 5 black with quality 1",
    "repetitions": "repetitions per setting",
    "seed": "sweep seed (per-run seeds derive from it)",
    "max_time": "simulated seconds before a run stops without consensus",
    "max_wall_s": "wall seconds one run may take before it is stopped and recorded as timed out "
                  "(default: 120 + 2 x max_time, longer at an arena.pace below 1; at most a week)",
    "jobs": "runs in parallel",
    "out": "results directory",
    "isolation": "composed (one process) or process (one process per node)",
    "contract": "strobel (EVM contract) or native (Python rules)",
    "record": "record bags: --record, --no-record, or true/false/null (default: the runner's choice)",
    "comm_range": "radio range (m)",
    "max_speed": "maximum wheel speed (m/s)",
    "radio_loss": "probability that a radio packet is lost",
    "attacker_hash_share": "attackers' share(s) of the PoW hash power, comma-separated, each in [0, 1) "
                           "(needs byzantine_style 6-9; PoI and PoA have no hash power: their attack runs "
                           "once, with no share)",
    "signer_limit": "PoI signer limit on and/or off: true, false or true,false",
    "profile": "parameter profile under the file and flags: thesis-text (the defaults) or "
               "thesis-code (what produced the thesis's published export); config/profiles/NAME.yaml",
}


_BOOL_FLAG_KEYS = ("record",)  # top-level keys whose flag takes the boolean forms


def add_sweep_arguments(parser: Any) -> None:
    """Add one ``--flag`` per top-level key (default None = not given) plus ``--set``.

    ``--set agent.listen_s=2.5`` (repeatable) sets a nested section parameter.
    """
    for key in DEFAULTS:
        if key in SECTIONS:
            continue
        if key in _BOOL_FLAG_KEYS:  # --record, --no-record, --record true|false|null
            add_bool_flag(parser, "--" + key.replace("_", "-"), dest=key, allow_null=True,
                          help=FLAG_HELP.get(key, key))
            continue
        parser.add_argument("--" + key.replace("_", "-"), dest=key, default=None,
                            help=FLAG_HELP.get(key, key))
    parser.add_argument("--set", dest="set_params", action="append", default=None,
                        metavar="SECTION.KEY=VALUE",
                        help="nested parameter, e.g. agent.exploration_mean_s=12 (repeatable)")


#: the key of a ``--set`` line: SECTION.KEY, nothing argparse could take for a flag
_SET_KEY = re.compile(r"^[a-z]+\.[a-z][a-z0-9_]{0,63}$")
MAX_SET_VALUE_CHARS = 2000


def _parse_scalar(text: str) -> Any:
    """A ``--set`` value as YAML (anchors, aliases and deep nests refused), else the text itself."""
    import yaml

    try:
        return load_user_yaml(text)
    except UserYamlError as exc:
        raise SweepConfigError(f"--set: invalid value {excerpt(text)}: {exc}") from None
    except yaml.YAMLError:
        return text


def overrides_from_args(args: Any) -> Dict[str, Any]:
    """The override dict for :func:`load_sweep` from an argparse namespace."""
    ns = vars(args)
    out: Dict[str, Any] = {k: ns[k] for k in DEFAULTS if k in ns and ns[k] is not None}
    for item in ns.get("set_params") or []:
        if not isinstance(item, str) or "=" not in item:
            raise SweepConfigError(f"--set: invalid value {excerpt(item)}: expected SECTION.KEY=VALUE")
        key, value = item.split("=", 1)
        key = key.strip()
        if "." not in key:
            raise SweepConfigError(
                f"--set: invalid value {excerpt(item)}: the key must be SECTION.KEY with SECTION one "
                f"of {', '.join(SECTIONS)}")
        if not _SET_KEY.match(key):
            raise SweepConfigError(
                f"--set: invalid key {excerpt(key)}: expected SECTION.KEY in lower case (e.g. "
                f"agent.listen_last_s), SECTION one of {', '.join(SECTIONS)}")
        if len(value) > MAX_SET_VALUE_CHARS:
            raise SweepConfigError(f"--set: {key}: invalid value {excerpt(value)}: at most "
                                   f"{MAX_SET_VALUE_CHARS} characters")
        out[key] = _parse_scalar(value)
    return out
