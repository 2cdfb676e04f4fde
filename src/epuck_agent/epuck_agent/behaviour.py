"""One e-puck agent of the collective-perception benchmark (Valentini et al. 2016).

``Agent(config, decision_backend=None).step(obs) -> Command`` is a pure function of the
configuration and the stream of observations (no ROS, no wall clock, no global RNG).

Cycle (thesis 2.3.5, Strobel et al. 2018)
-----------------------------------------
- Exploration for ``Exp(exploration_mean_s)``: the robot random-walks and counts the
  ticks spent on each ground colour; at its end quality = share of exploration ticks on
  the colour of its current opinion (:mod:`epuck_agent.quality`).
- Dissemination for ``Exp(g * quality)`` (DMMD, DMVD) or ``Exp(g)`` (DC; ``Exp(g * p)``
  with ``dc_duration = g_majority``, p the arena's majority share, as the thesis's code),
  plus ``dissemination_extra_s`` (0; Strobel 3 s): the robot keeps walking and broadcasts an
  opinion packet (opinion + quality, :mod:`epuck_agent.messages`) at its first tick and
  then every ``broadcast_period_ticks`` (default 10 = 1 s; Strobel's range-and-bearing
  repeats every tick, which costs one agent step per tick -- set 1 to reproduce it).
  At its end the backend decides (:mod:`epuck_agent.decision`, which documents which
  opinions count as heard) and the robot goes back to exploration -- unless the backend
  answers ``PENDING`` (a chain robot's rule call not mined yet): then the robot stays in
  dissemination, silent, and asks again at every next tick.
- Durations are drawn as ``Exp(1) * mean`` (one draw even when the mean is 0) from the
  ``phases`` stream and rounded to whole ticks, at least one.

Tick bookkeeping: the exploration that starts at the step at tick ``s`` and ends at the
step at tick ``e`` samples the ground at ticks ``s+1 .. e`` (the counts handed over at the
step at ``s`` belong to the previous phase), i.e. exactly ``e - s`` ticks.  The first step
starts the first exploration; its ground counts are not used.

Byzantine robots (Strobel): their opinion is fixed to
:func:`epuck_agent.config.byzantine_colour` for ever; they explore and disseminate like
honest robots and broadcast their fixed colour with their measured quality -- except
style 5, whose quality is 1.0 (reported *and* used for its dissemination time, as in
Strobel's controller).  ``decide`` is still called (a chain backend may need it) but its
answer is ignored.

Event-driven stepping
---------------------
The agent only changes what it does at (a) the end of a walk segment, (b) the end of a
phase, (c) a broadcast tick, (d) any tick its front sensors read ``>= avoid_threshold``
and the tick after the last one, (e) whatever the backend asks for.  ``Command`` therefore
carries ``sleep_until_tick`` = the earliest of (a)-(c) (next tick if the backend
``wants_every_tick``), ``wake_on_proximity = avoid_threshold`` on the front sensors for (d)
-- while turning away, ``wake_when_clear``: wake once they are all below it, and (a) does
not count, since the turn overrides the walk; a clear before the walk's next change needs no
step either: the command says what the agent would answer then (``resume_*``: the walk's
wheels, and the lease it would give) and the arena applies it and tells the agent
(``obs.resumed``) at its next step (when the backend's ``idle_steps_are_no_ops`` is
False: all eight sensors, and every tick while turning); nor does (c): the command hands
the arena the opinion beacon to repeat at the broadcast ticks before the phase ends
(``repeat``; with ``idle_steps_are_no_ops`` False the robot wakes for each); and
``wake_on_radio`` from the backend (False for the classical one: received opinions are
judged by their send stamp, so they may be handed over late), and, from a backend with
``radio_filter``, which packets it will read at all (the arena keeps the others back).  Steps in between are
no-ops: stepping the agent every tick or only when it asks gives identical commands,
broadcasts and decisions for the same world (``test/epuck_agent/test_agent_event_driven.py``).
The arena must step the agent *at* ``sleep_until_tick`` (not later).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import List, Optional

from .command import Command, OutPacket
from .config import AgentConfig
from .decision import DISSEMINATION, EXPLORATION, PENDING, AgentState, ClassicalBackend, DecisionBackend
from .estimation import EstimateBackend
from .messages import KIND_OPINION, encode_opinion
from .quality import QualityEstimator
from .rng import STREAM_PHASES, STREAM_RULE, STREAM_WALK, make_rng
from .walk import ObstacleAvoidance, RandomWalk, vector_avoidance, wheels_for

N_PROXIMITY = 8
# the smallest normal float32 (RobotCommand carries float32): a wake threshold any non-zero reading reaches
ANY_READING = 1.1754943508222875e-38
TICK_BY_TICK = -1  # "avoiding" under the vector rule: no turn to finish, a fresh decision each tick


@dataclass(frozen=True)
class DecisionRecord:
    """The outcome of one dissemination period."""

    tick: int
    previous: int  # opinion before
    proposed: Optional[int]  # what the backend returned (None = keep)
    opinion: int  # opinion after (== previous for a Byzantine robot)
    heard: int = -1  # distinct senders the backend heard in the window (-1: it does not count them)


class Agent:
    """The controller of one robot.  See the module docstring."""

    def __init__(self, config: AgentConfig, decision_backend: Optional[DecisionBackend] = None):
        if not isinstance(config, AgentConfig):
            raise TypeError(f"config must be an AgentConfig, got {type(config).__name__}")
        self.config = config
        if decision_backend is None:
            default = EstimateBackend if config.task == "estimate" else ClassicalBackend
            decision_backend = default.from_config(config)
        self.backend = decision_backend
        sid, rid = config.seed, config.robot_id
        self._phase_rng = make_rng(sid, rid, STREAM_PHASES)
        self._rule_rng = make_rng(sid, rid, STREAM_RULE)
        self._walk = RandomWalk(config, make_rng(sid, rid, STREAM_WALK))
        self._avoid = ObstacleAvoidance(config)
        self._estimator = QualityEstimator()
        fixed = config.fixed_opinion
        self._opinion = fixed if fixed is not None else config.initial_opinion
        self._quality = 0.0
        self._phase = EXPLORATION
        self._phase_start: Optional[int] = None
        self._phase_end: Optional[int] = None
        self._listen_start: Optional[int] = None
        self._awaiting = False  # dissemination over, the backend's decision not in yet
        # a chain backend takes its opinions from the contract: no radio opinion beacons
        self._beacons = bool(getattr(self.backend, "uses_opinion_beacons", True))
        # what the beacon says: my opinion, unless the backend sends something else (an estimate)
        self._beacon_of = getattr(self.backend, "beacon_packet", None)
        # (d) reads the front sensors only, and a turn away from an obstacle goes on unchanged
        # until they are clear: unless the backend's steps do something of their own, a
        # reading behind the robot need not wake it, nor each tick of the turn
        self._idle_no_ops = bool(getattr(self.backend, "idle_steps_are_no_ops", True))
        self._wake_sensors = config.front_sensors if self._idle_no_ops else ()
        self._vector_avoid = config.avoidance == "vector"
        self._wake_level = config.avoid_threshold
        if self._vector_avoid:  # any reading at all can turn it: wake on the smallest one, all sensors
            self._wake_sensors = tuple(range(N_PROXIMITY)) if self._idle_no_ops else ()
            self._wake_level = ANY_READING
        self._next_broadcast: Optional[int] = None
        self._last_tick: Optional[int] = None
        self._last_public: Optional[tuple] = None
        self._speed = config.max_speed_m_s
        self._listen_ticks = int(round(config.listen_last_s * config.ticks_per_second))
        self.state_changed = False
        self.steps = 0
        self.decision_count = 0
        self.last_decision: Optional[DecisionRecord] = None
        self.last_command: Optional[Command] = None

    # ------------------------------------------------------------------ state
    @property
    def opinion(self) -> int:
        return self._opinion

    @property
    def quality(self) -> float:
        return self._quality

    @property
    def phase(self) -> int:
        return self._phase

    @property
    def byzantine(self) -> bool:
        return self.config.byzantine

    @property
    def estimate(self) -> Optional[float]:
        """The estimate task: the value I show (None before my first dissemination, and in the
        decision task)."""
        return getattr(self.backend, "estimate", None)

    @property
    def state(self) -> AgentState:
        return self._snapshot(self._last_tick if self._last_tick is not None else -1)

    @property
    def exploration_counts(self) -> tuple:
        """(white_ticks, black_ticks) sampled so far in the current exploration."""
        return (self._estimator.white_ticks, self._estimator.black_ticks)

    def _snapshot(self, tick: int) -> AgentState:
        return AgentState(
            robot_id=self.config.robot_id, rule=self.config.rule, tick=tick,
            opinion=self._opinion, quality=self._quality, phase=self._phase,
            byzantine=self.config.byzantine, byzantine_style=self.config.byzantine_style,
            phase_start_tick=self._phase_start if self._phase_start is not None else tick,
            phase_end_tick=self._phase_end if self._phase_end is not None else tick,
            listen_start_tick=self._listen_start, awaiting_decision=self._awaiting,
        )

    # ------------------------------------------------------------------ durations
    def _exploration_ticks(self) -> int:
        cfg = self.config
        return cfg.seconds_to_ticks(self._phase_rng.expovariate(1.0) * cfg.exploration_mean_s)

    def _dissemination_ticks(self, quality: float) -> int:
        cfg = self.config
        if cfg.rule in ("dmmd", "dmvd"):
            mean = cfg.dissemination_g_s * quality
        elif cfg.rule == "dc" and cfg.dc_duration == "g_majority":
            mean = cfg.dissemination_g_s * cfg.majority_share  # Strobel's code: Exp(g * p_majority)
        else:
            mean = cfg.dissemination_g_s
        return cfg.seconds_to_ticks(self._phase_rng.expovariate(1.0) * mean + cfg.dissemination_extra_s)

    # ------------------------------------------------------------------ transitions
    def _start_exploration(self, tick: int) -> None:
        self._phase = EXPLORATION
        self._phase_start = tick
        self._phase_end = tick + self._exploration_ticks()
        self._listen_start = None
        self._awaiting = False
        self._next_broadcast = None
        self._estimator.reset()

    def _end_exploration(self, tick: int, outbox: List[OutPacket]) -> None:
        cfg = self.config
        if cfg.byzantine and cfg.byzantine_style >= 5:  # 5 and the attack styles report 1.0
            quality = 1.0
        else:
            quality = self._estimator.quality(self._opinion)
        self._quality = quality
        self._phase = DISSEMINATION
        self._phase_start = tick
        self._phase_end = tick + self._dissemination_ticks(quality)
        if self._listen_ticks > 0:
            self._listen_start = max(tick, self._phase_end - self._listen_ticks)
        else:
            self._listen_start = tick
        self._next_broadcast = tick
        outbox.extend(self.backend.on_dissemination_start(self._snapshot(tick), tick))

    def _end_dissemination(self, tick: int, outbox: List[OutPacket]) -> None:
        previous = self._opinion
        proposed = self.backend.decide(self._snapshot(tick), tick, self._rule_rng)
        if proposed is PENDING:  # e.g. the rule transaction is not mined yet: ask again next step
            self._awaiting = True
            self._phase_end = tick + 1
            return
        if proposed is not None:
            if isinstance(proposed, bool) or proposed not in (0, 1):
                raise ValueError(f"decision backend returned {proposed!r}; expected 0, 1 or None")
            if not self.config.byzantine:
                self._opinion = int(proposed)
        self.decision_count += 1
        self.last_decision = DecisionRecord(tick, previous, proposed, self._opinion,
                                            int(getattr(self.backend, "senders_heard", -1)))
        self._start_exploration(tick)
        started = getattr(self.backend, "on_exploration_start", None)  # optional: a chain backend's peers
        if started is not None:
            outbox.extend(started(self._snapshot(tick), tick))

    def _beacon(self, tick: int) -> OutPacket:
        if self._beacon_of is not None:
            return self._beacon_of(self._snapshot(tick))
        return OutPacket(KIND_OPINION, encode_opinion(self._opinion, self._quality))

    # ------------------------------------------------------------------ step
    def step(self, obs) -> Command:
        """Process the observation of tick ``obs.tick`` and return the command for it."""
        cfg = self.config
        k = obs.tick
        if obs.robot_id != cfg.robot_id:
            raise ValueError(f"observation for robot {obs.robot_id} given to agent {cfg.robot_id}")
        if self._last_tick is not None and k <= self._last_tick:
            raise ValueError(f"ticks must increase: got {k} after {self._last_tick}")
        proximity = obs.proximity
        if len(proximity) != N_PROXIMITY:
            raise ValueError(f"expected {N_PROXIMITY} proximity readings, got {len(proximity)}")
        first = self._last_tick is None
        self._last_tick = k
        self.steps += 1
        if first:
            self._start_exploration(k)
            self._walk.start(k)

        outbox: List[OutPacket] = list(self.backend.on_step(obs, self._snapshot(k)))

        if not first and self._phase == EXPLORATION:
            self._estimator.add(obs.ground_white_ticks, obs.ground_black_ticks)

        if k >= self._phase_end:
            if self._phase == EXPLORATION:
                self._end_exploration(k, outbox)
            else:
                self._end_dissemination(k, outbox)

        beaconing = self._phase == DISSEMINATION and not self._awaiting and self._beacons
        period = cfg.broadcast_period_ticks
        if beaconing and self._idle_no_ops:
            while self._next_broadcast < k:  # the arena repeated those while I slept
                self._next_broadcast += period
        if beaconing and k >= self._next_broadcast:
            outbox.append(self._beacon(k))
            while self._next_broadcast <= k:
                self._next_broadcast += period
        # the arena repeats my beacon while I sleep, like an e-puck's range-and-bearing board
        # (it keeps sending what it was given): a broadcast tick alone needs no step
        repeat = beaconing and self._idle_no_ops and self._next_broadcast < self._phase_end

        self._walk.advance(k)
        if self._vector_avoid:
            # decided afresh each tick from the readings: step every tick while anything is sensed
            avoiding = TICK_BY_TICK if any(p > 0.0 for p in proximity) else None
            pivot = vector_avoidance(proximity, self._speed, cfg.avoid_alpha_deg, cfg.avoid_delta)
            left, right = pivot if pivot is not None else wheels_for(self._walk.motion, self._speed)
        else:
            if getattr(obs, "resumed", False):  # the arena ended my turn at a clear, as I asked
                self._avoid.reset()
            avoiding = self._avoid.update(proximity)
            motion = avoiding if avoiding is not None else self._walk.motion
            left, right = wheels_for(motion, self._speed)

        state = self._snapshot(k)
        # turning away: the walk's segment ends change nothing until the front is clear
        until_clear = avoiding is not None and self._idle_no_ops and not self._vector_avoid
        wake = self._phase_end if until_clear else min(self._walk.segment_end, self._phase_end)
        if beaconing and not repeat:
            wake = min(wake, self._next_broadcast)
        if (avoiding is not None and not until_clear) or self.backend.wants_every_tick(state):
            wake = k + 1
        hint = getattr(self.backend, "next_wake_tick", None)
        if hint is not None:
            t = hint(state)
            if t is not None and t > k:
                wake = min(wake, int(t))
        wake = max(wake, k + 1)

        public = state.public
        self.state_changed = public != self._last_public
        self._last_public = public

        beacon = {}
        if repeat:
            beacon = dict(repeat=(self._beacon(k),),
                          repeat_from_tick=self._next_broadcast, repeat_period_ticks=period,
                          repeat_until_tick=self._phase_end)
        resume = {}
        if until_clear:
            # what I would answer at a clear before my walk's next change: its wheels, woken by
            # an obstacle ahead, the segment end or what wakes me now -- nothing the arena
            # cannot do for me (classical backends only: their idle steps are no-ops)
            resume_left, resume_right = wheels_for(self._walk.motion, self._speed)
            resume = dict(resume_before_tick=self._walk.segment_end, resume_left=resume_left,
                          resume_right=resume_right)
        radio = {}
        radio_filter = getattr(self.backend, "radio_filter", None)
        if radio_filter is not None:  # what my backend will read at my next step: nothing else
            start, kinds = radio_filter(state)
            radio = dict(radio_from_tick=int(start), radio_kinds=tuple(kinds))
        cmd = Command(left=left, right=right, outbox=outbox, sleep_until_tick=wake,
                      wake_on_radio=bool(self.backend.wake_on_radio(state)),
                      wake_on_proximity=self._wake_level, wake_proximity_sensors=self._wake_sensors,
                      wake_when_clear=until_clear, **beacon, **resume, **radio)
        self.last_command = cmd
        return cmd


__all__ = ["Agent", "DecisionRecord"]
