"""Configuration of one e-puck agent (pure Python, no ROS).

Every constant of the behaviour is a field of :class:`AgentConfig`; the defaults are
the values of Valentini et al. (2016) as summarised in the thesis, sections 2.3.4-2.3.5,
and of Strobel, Castello Ferrer & Dorigo (2018, "Managing Byzantine robots via blockchain
technology in a swarm robotics collective decision making scenario", AAMAS) where the thesis is
silent; ``docs/thesis-vs-code.md`` says where the thesis's published code differs.

Validation happens in ``__post_init__``; every problem raises :class:`AgentConfigError`
whose ``key`` and ``value`` attributes (and message) name the offending field.

Strobel-compatible settings (for reproducing ``Pold87/blockchain-swarm-robotics``)::

    AgentConfig(..., heard_window=2, dissemination_extra_s=3.0, listen_last_s=3.0)
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Mapping, Tuple, Union

from poi_interfaces.msg import GroundColour, Proximity

# The opinions are the floor colours, as the GroundColour interface defines them.
WHITE: int = GroundColour.WHITE
BLACK: int = GroundColour.BLACK
OPINIONS = (WHITE, BLACK)

RULES = ("dmmd", "dmvd", "dc")
#: The estimate task (Strobel, Pacheco & Dorigo 2023's floor estimation): every robot estimates
#: the share of white floor and the swarm agrees on one number. Its classical protocols
#: (:mod:`epuck_agent.estimation`): linear averaging and W-MSR (LeBlanc et al. 2013), the two
#: Strobel, Castello Ferrer & Dorigo (2020) compared the blockchain against.
CLASSICAL_ESTIMATE_RULES = ("averaging", "wmsr")
#: ... and on a chain: Strobel 2023's token economy (the economy contract keeps the swarm's estimate)
CHAIN_ESTIMATE_RULES = ("economy",)
ESTIMATE_RULES = CLASSICAL_ESTIMATE_RULES + CHAIN_ESTIMATE_RULES
TASKS = ("decision", "estimate")
DC_DURATIONS = ("g", "g_majority")
HEARD_KEEP = ("latest", "first")
# obstacle avoidance: see walk.py
AVOIDANCE = ("front_threshold", "vector")
DMMD_OVERFLOW = ("window", "keep")

#: How a robot decides: over the radio (classical) or through its own chain and the contract.
CHAIN_APPROACHES = ("pow", "poi", "poa")
APPROACHES = ("classical",) + CHAIN_APPROACHES

#: Byzantine styles of Strobel et al. (2018): 0 = honest, 1 = always white,
#: 2 = always black, 3 = half of the Byzantines white / half black,
#: 5 = always black *and* always reports quality 1.0.
#: 6-9 are style 5 plus a chain attack (epuck_agent.attacks): 6 selfish mining (withheld
#: fork), 7 collusion (censoring cartel), 8 Sybil identities, 9 selfish without a certificate.
ATTACK_STYLES = (6, 7, 8, 9)
BYZANTINE_STYLES = (0, 1, 2, 3, 5) + ATTACK_STYLES
#: Byzantine styles of the estimate task, numbered as Strobel 2023's controller
#: (FloorEstimation/controllers/main.py): 1 estimate 0.0, 2 estimate 1.0, 3 0.0 or 1.0 at
#: random, 4 uniform in [0, 1] (3 and 4: a new draw every dissemination period).
ESTIMATE_BYZANTINE_STYLES = (1, 2, 3, 4)


def task_of(rule: str) -> str:
    """The task a rule belongs to: 'estimate' for averaging / wmsr, else 'decision'."""
    return "estimate" if rule in ESTIMATE_RULES else "decision"

#: e-puck proximity sensor bearings in degrees (index 0..7), relative to the heading,
#: positive = counter-clockwise (to the robot's left): ps0 front-right .. ps7 front-left.
#: The arena places its rays from the same constants (poi_interfaces/msg/Proximity).
PROXIMITY_ANGLES_DEG = tuple(float(getattr(Proximity, f"PS{i}_DEG")) for i in range(8))

Seed = Union[int, str]


class AgentConfigError(ValueError):
    """A configuration value is invalid. ``key`` names the field, ``value`` is what was given."""

    def __init__(self, key: str, value: Any, reason: str):
        self.key = key
        self.value = value
        self.reason = reason
        super().__init__(f"invalid agent config {key}={value!r}: {reason}")


def byzantine_colour(style: int, initial_opinion: int) -> int:
    """The colour a Byzantine robot of ``style`` always holds and broadcasts.

    Styles 1 -> white, 2 and 5 -> black.  Style 3 ("half/half") has no colour of its own:
    :func:`epuck_agent.byzantine.assign_byzantine` picks half of the Byzantines among the
    initially-white robots and half among the initially-black ones, so a style-3 robot
    keeps its *initial opinion* for ever (deterministic, and consistent with Strobel's
    rule that a robot becomes Byzantine only if its initial opinion is that colour).
    """
    if style == 1:
        return WHITE
    if style in (2, 5) or style in ATTACK_STYLES:
        return BLACK
    if style == 3:
        return initial_opinion
    raise AgentConfigError("byzantine_style", style, f"not a Byzantine style (one of {BYZANTINE_STYLES[1:]})")


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_num(v: Any) -> bool:
    return (isinstance(v, (int, float)) and not isinstance(v, bool)) and math.isfinite(v)


@dataclass(frozen=True)
class AgentConfig:
    """Parameters of one agent.  Times are simulated seconds unless the name says ticks."""

    robot_id: int
    rule: str  # 'dmmd' | 'dmvd' | 'dc' (decision task) | 'averaging' | 'wmsr' (estimate task)
    seed: Seed
    initial_opinion: int  # 0 white, 1 black
    byzantine: bool = False
    byzantine_style: int = 0  # see BYZANTINE_STYLES; ignored unless byzantine
    # --- phases (Valentini et al. 2016; thesis 2.3.5) ---
    exploration_mean_s: float = 10.0  # exploration ~ Exp(mean)
    dissemination_g_s: float = 10.0  # DMMD/DMVD ~ Exp(g * quality), DC ~ Exp(g)
    dissemination_extra_s: float = 0.0  # constant added to every dissemination (Strobel: 3.0)
    listen_last_s: float = 0.0  # only opinions sent in the last N s count; 0 = whole period (Strobel: 3.0)
    # DC dissemination: "g" = Exp(g) (thesis text 2.3.5), "g_majority" = Exp(g * majority_share)
    # (the thesis's and Strobel's code weight it by the arena's true majority share)
    dc_duration: str = "g"
    majority_share: float = 0.5  # share of the majority colour in the arena (set by the run plan)
    # --- random walk (thesis 2.3.5) ---
    straight_mean_s: float = 40.0  # straight ~ Exp(mean)
    turn_max_s: float = 4.5  # turn in place ~ U(0, turn_max), direction 50/50
    max_speed_m_s: float = 0.16  # e-puck max wheel speed
    # --- obstacle avoidance ---
    avoid_threshold: float = 0.1  # proximity value (1 = touching) that triggers avoidance
    front_sensors: Tuple[int, ...] = (0, 1, 6, 7)  # -17, -49, +49, +17 degrees
    # "front_threshold": turn on the spot while a front sensor reads >= avoid_threshold;
    # "vector": the thesis's published controller (walk.vector_avoidance): pivot on one wheel
    # unless the mean reading vector points within avoid_alpha_deg of ahead and is < avoid_delta
    avoidance: str = "front_threshold"
    avoid_alpha_deg: float = 10.0
    avoid_delta: float = 0.5
    # --- timing / radio ---
    ticks_per_second: int = 10
    heard_window: int = 2  # 0 = every sender heard this period; N = the N most recent senders (see decision.py)
    broadcast_period_ticks: int = 10  # one opinion broadcast every N ticks while disseminating
    # which packet of a sender counts: "latest" (most up to date) or "first" (the thesis's code:
    # receivedOpinions skips a sender already saved); see decision.py
    heard_keep: str = "latest"
    # DMMD when more senders than heard_window were heard: "window" = majority over the window,
    # "keep" = keep the own opinion (the thesis's MajorityRule acts only on <= num_pack_saved opinions)
    dmmd_overflow: str = "window"
    # --- the estimate task (epuck_agent.estimation) ---
    # weight of the robot's own measurement in each update: x <- (1 - w) * mix + w * own
    # (0 = pure consensus of the first measurements; ours, Strobel 2020 gives no such constant)
    estimate_own_weight: float = 0.2
    wmsr_f: int = 1  # W-MSR drops the F highest values above and the F lowest below the own value

    def __post_init__(self) -> None:
        if not _is_int(self.robot_id) or self.robot_id < 0:
            raise AgentConfigError("robot_id", self.robot_id, "must be a non-negative int")
        if self.rule not in RULES + ESTIMATE_RULES:
            raise AgentConfigError("rule", self.rule, f"unknown rule, expected one of {RULES + ESTIMATE_RULES}")
        if not (_is_int(self.seed) or isinstance(self.seed, str)):
            raise AgentConfigError("seed", self.seed, "must be an int or a str")
        if self.initial_opinion not in OPINIONS or not _is_int(self.initial_opinion):
            raise AgentConfigError("initial_opinion", self.initial_opinion, "must be 0 (white) or 1 (black)")
        if not isinstance(self.byzantine, bool):
            raise AgentConfigError("byzantine", self.byzantine, "must be a bool")
        styles = (0,) + ESTIMATE_BYZANTINE_STYLES if self.task == "estimate" else BYZANTINE_STYLES
        if not _is_int(self.byzantine_style) or self.byzantine_style not in styles:
            raise AgentConfigError("byzantine_style", self.byzantine_style,
                                   f"unknown Byzantine style for the {self.task} task, expected one of {styles}")
        if self.byzantine and self.task == "estimate":
            if self.byzantine_style == 0:
                raise AgentConfigError("byzantine_style", 0,
                                       f"a Byzantine robot needs a style in {ESTIMATE_BYZANTINE_STYLES}")
        elif self.byzantine:
            if self.byzantine_style == 0:
                raise AgentConfigError("byzantine_style", 0,
                                       f"a Byzantine robot needs a style in {BYZANTINE_STYLES[1:]}")
            colour = byzantine_colour(self.byzantine_style, self.initial_opinion)
            if colour != self.initial_opinion:
                raise AgentConfigError(
                    "initial_opinion", self.initial_opinion,
                    f"a style-{self.byzantine_style} Byzantine robot must start with opinion {colour} "
                    "(a robot becomes Byzantine only if its initial opinion is that colour)")
        for key in ("exploration_mean_s", "dissemination_g_s", "straight_mean_s", "max_speed_m_s"):
            v = getattr(self, key)
            if not _is_num(v) or v <= 0:
                raise AgentConfigError(key, v, "must be a finite number > 0")
        if self.dc_duration not in DC_DURATIONS:
            raise AgentConfigError("dc_duration", self.dc_duration, f"expected one of {DC_DURATIONS}")
        if not _is_num(self.majority_share) or not 0.5 <= self.majority_share <= 1.0:
            raise AgentConfigError("majority_share", self.majority_share, "must be in [0.5, 1]")
        for key in ("turn_max_s", "dissemination_extra_s", "listen_last_s"):
            v = getattr(self, key)
            if not _is_num(v) or v < 0:
                raise AgentConfigError(key, v, "must be a finite number >= 0")
        if not _is_num(self.avoid_threshold) or not 0 < self.avoid_threshold <= 1:
            raise AgentConfigError("avoid_threshold", self.avoid_threshold, "must be in (0, 1]")
        if self.avoidance not in AVOIDANCE:
            raise AgentConfigError("avoidance", self.avoidance, f"must be one of {', '.join(AVOIDANCE)}")
        if not _is_num(self.avoid_alpha_deg) or not 0 <= self.avoid_alpha_deg <= 180:
            raise AgentConfigError("avoid_alpha_deg", self.avoid_alpha_deg, "must be in [0, 180]")
        if not _is_num(self.avoid_delta) or self.avoid_delta < 0:
            raise AgentConfigError("avoid_delta", self.avoid_delta, "must be a finite number >= 0")
        fs = self.front_sensors
        if (not isinstance(fs, tuple) or not fs or len(set(fs)) != len(fs)
                or not all(_is_int(i) and 0 <= i < len(PROXIMITY_ANGLES_DEG) for i in fs)):
            raise AgentConfigError("front_sensors", fs, "must be a non-empty tuple of distinct sensor indices 0..7")
        if not _is_int(self.ticks_per_second) or self.ticks_per_second < 1:
            raise AgentConfigError("ticks_per_second", self.ticks_per_second, "must be an int >= 1")
        if not _is_int(self.heard_window) or self.heard_window < 0:
            raise AgentConfigError("heard_window", self.heard_window, "must be an int >= 0 (0 = whole period)")
        if not _is_int(self.broadcast_period_ticks) or self.broadcast_period_ticks < 1:
            raise AgentConfigError("broadcast_period_ticks", self.broadcast_period_ticks, "must be an int >= 1")
        if self.heard_keep not in HEARD_KEEP:
            raise AgentConfigError("heard_keep", self.heard_keep, f"expected one of {HEARD_KEEP}")
        if self.dmmd_overflow not in DMMD_OVERFLOW:
            raise AgentConfigError("dmmd_overflow", self.dmmd_overflow, f"expected one of {DMMD_OVERFLOW}")
        if not _is_num(self.estimate_own_weight) or not 0 <= self.estimate_own_weight <= 1:
            raise AgentConfigError("estimate_own_weight", self.estimate_own_weight, "must be in [0, 1]")
        if not _is_int(self.wmsr_f) or self.wmsr_f < 0:
            raise AgentConfigError("wmsr_f", self.wmsr_f, "must be an int >= 0")

    @property
    def task(self) -> str:
        """'decision' (DMMD, DMVD, DC) or 'estimate' (averaging, W-MSR)."""
        return task_of(self.rule)

    # ------------------------------------------------------------------ helpers
    def seconds_to_ticks(self, seconds: float) -> int:
        """Round a duration to whole ticks, at least one tick."""
        return max(1, int(round(seconds * self.ticks_per_second)))

    @property
    def fixed_opinion(self) -> int | None:
        """The opinion a Byzantine robot holds for ever, ``None`` for an honest one."""
        if not self.byzantine:
            return None
        if self.task == "estimate":  # the opinion is not what it lies about: it keeps its own
            return self.initial_opinion
        return byzantine_colour(self.byzantine_style, self.initial_opinion)

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> "AgentConfig":
        """Build from a plain mapping (e.g. ROS parameters); unknown keys are an error.

        Lists are accepted for tuple fields (``front_sensors``).
        """
        names = {f.name for f in dataclasses.fields(cls)}
        for key in sorted(values):
            if key not in names:
                raise AgentConfigError(key, values[key], "unknown config key")
        kwargs = dict(values)
        if isinstance(kwargs.get("front_sensors"), list):
            kwargs["front_sensors"] = tuple(kwargs["front_sensors"])
        missing = [f.name for f in dataclasses.fields(cls)
                   if f.default is dataclasses.MISSING and f.name not in kwargs]
        if missing:
            raise AgentConfigError(missing[0], None, "required config key missing")
        return cls(**kwargs)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


__all__ = [
    "AgentConfig", "AgentConfigError", "WHITE", "BLACK", "OPINIONS", "RULES", "APPROACHES", "CHAIN_APPROACHES",
    "BYZANTINE_STYLES", "ATTACK_STYLES", "PROXIMITY_ANGLES_DEG", "byzantine_colour",
    "ESTIMATE_RULES", "CLASSICAL_ESTIMATE_RULES", "CHAIN_ESTIMATE_RULES", "ESTIMATE_BYZANTINE_STYLES", "TASKS",
    "task_of",
]
