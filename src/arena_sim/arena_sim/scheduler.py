"""Which robots must be stepped at a tick, given the leases they answered with.

A robot answering tick t may grant the arena a lease: it need not be stepped again before
``sleep_until_tick``, unless ``wake_on_radio`` and a packet is waiting for it, or
``wake_on_proximity`` > 0 and some proximity reading reaches that threshold -- a reading of
the sensors in ``proximity_mask`` (bit i = ps_i; 0 = all eight: a robot that only reacts to
its front sensors need not be woken by one behind it) -- or, with ``wake_when_clear``, as
soon as none of them does (a robot turning away from an obstacle until its front is clear).
While it sleeps its wheel command holds and its ground samples are accumulated here.

Resuming: a clear-lease with ``resume_before_tick`` is not due at a clear before that tick;
it turns into the lease the robot would answer then -- due by ``sleep_until_tick`` or
``resume_before_tick``, whichever comes first, or by a watched reading reaching the threshold
(no longer reversed) -- and :meth:`WakeScheduler.due` reports the robot in ``resumed`` so
that the world can switch its wheels to the ones the robot gave for that case.

A lease is consumed when the robot is reported due: until it answers again with a new
lease it is due every tick (the safe default, also for robots that never sent one).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Callable, Mapping, Optional, Sequence

import numpy as np

from .colours import BLACK, WHITE
from .errors import SchedulerError, UnknownRobotError


@dataclass(frozen=True)
class Lease:
    tick: int                    # the tick the robot answered
    sleep_until_tick: int        # first tick at which it is due regardless of events
    wake_on_radio: bool
    wake_on_proximity: float     # threshold in (0, 1]; 0 disables
    proximity_mask: int = 0      # sensors whose readings count (bit i = ps_i); 0 = all
    wake_when_clear: bool = False  # reversed: due once no reading of them reaches the threshold
    resume_before_tick: int = 0  # with wake_when_clear: a clear before this tick resumes (0 = off)


#: (robot id, threshold, sensor mask) -> some reading of a masked sensor >= threshold
ProximityCheck = Callable[[int, float, int], bool]
ALL_SENSORS = 0


class WakeScheduler:
    def __init__(self, robot_ids: Sequence[int]) -> None:
        ids = tuple(robot_ids)
        if list(ids) != sorted(set(ids)):
            raise SchedulerError(f"robot_ids must be sorted and unique, got {ids!r}")
        self._ids = ids
        self._index = {rid: i for i, rid in enumerate(ids)}
        self._leases: dict[int, Lease] = {}
        self._last_tick: Optional[int] = None
        self._last_due: list[int] = []
        #: robots the last due() resumed from a clear-lease (not due; see the module docstring)
        self.resumed: list[int] = []
        # ground[i] = [white ticks, black ticks] since the robot was last observed
        self._ground = [[0, 0] for _ in ids]

    def _idx(self, robot_id: int) -> int:
        try:
            return self._index[robot_id]
        except (KeyError, TypeError):
            raise UnknownRobotError(robot_id) from None

    # -- leases -------------------------------------------------------------------------
    def set_lease(self, robot_id: int, tick: int, sleep_until: Optional[int] = None,
                  wake_on_radio: bool = False, wake_on_proximity: float = 0.0,
                  proximity_mask: int = ALL_SENSORS, wake_when_clear: bool = False,
                  resume_before_tick: int = 0) -> Lease:
        """Record the lease of the robot's answer to ``tick``. ``sleep_until`` of None or
        <= tick + 1 means "step me next tick"."""
        self._idx(robot_id)
        if isinstance(tick, bool) or not isinstance(tick, int):
            raise SchedulerError(f"tick={tick!r}: must be an int")
        if sleep_until is None:
            sleep_until = tick + 1
        elif isinstance(sleep_until, bool) or not isinstance(sleep_until, int):
            raise SchedulerError(f"sleep_until_tick={sleep_until!r}: must be an int or None")
        if isinstance(wake_on_proximity, bool) or \
                not isinstance(wake_on_proximity, (int, float)) or \
                not (0.0 <= wake_on_proximity <= 1.0) or math.isnan(wake_on_proximity):
            raise SchedulerError(f"wake_on_proximity={wake_on_proximity!r}: must be 0 "
                                 f"(off) or in (0, 1]")
        if isinstance(proximity_mask, bool) or not isinstance(proximity_mask, int) or \
                not (0 <= proximity_mask <= 0xFF):
            raise SchedulerError(f"proximity_mask={proximity_mask!r}: must be an int in 0..255 "
                                 f"(bit i = sensor ps_i; 0 = all)")
        if not isinstance(wake_when_clear, bool):
            raise SchedulerError(f"wake_when_clear={wake_when_clear!r}: must be a bool")
        if wake_when_clear and not wake_on_proximity:
            raise SchedulerError("wake_when_clear needs a wake_on_proximity threshold")
        if isinstance(resume_before_tick, bool) or not isinstance(resume_before_tick, int) or \
                resume_before_tick < 0:
            raise SchedulerError(f"resume_before_tick={resume_before_tick!r}: must be an int >= 0 "
                                 f"(0 = off)")
        if resume_before_tick and not wake_when_clear:
            raise SchedulerError("resume_before_tick needs wake_when_clear (it resumes from a turn)")
        if resume_before_tick and resume_before_tick <= tick:
            raise SchedulerError(f"resume_before_tick={resume_before_tick} is not after tick {tick}")
        if self._last_tick is not None and tick < self._last_tick:
            raise SchedulerError(f"lease for tick {tick} after due({self._last_tick})")
        lease = Lease(tick, max(sleep_until, tick + 1), bool(wake_on_radio),
                      float(wake_on_proximity), proximity_mask, wake_when_clear, resume_before_tick)
        self._leases[robot_id] = lease
        return lease

    def lease(self, robot_id: int) -> Optional[Lease]:
        self._idx(robot_id)
        return self._leases.get(robot_id)

    def clear_lease(self, robot_id: int) -> None:
        self._idx(robot_id)
        self._leases.pop(robot_id, None)

    def due(self, tick: int, has_radio: Mapping[int, bool],
            proximity_check: ProximityCheck) -> list[int]:
        """Sorted ids to step at ``tick``; the leases of those robots are consumed.
        A second call for the same tick returns the first answer unchanged."""
        if self._last_tick is not None:
            if tick == self._last_tick:
                return list(self._last_due)
            if tick < self._last_tick:
                raise SchedulerError(f"due({tick}) after due({self._last_tick})")
        out = []
        resumed = []
        leases = self._leases
        for rid in self._ids:
            lease = leases.get(rid)
            # Cheapest tests first; the proximity check is the only costly one.
            if lease is None or tick >= lease.sleep_until_tick \
                    or (lease.wake_on_radio and has_radio.get(rid, False)):
                out.append(rid)
                leases.pop(rid, None)
            elif lease.wake_on_proximity > 0.0 \
                    and proximity_check(rid, lease.wake_on_proximity, lease.proximity_mask) \
                    != lease.wake_when_clear:  # reached, or (when clear) no longer reached
                if lease.wake_when_clear and tick < lease.resume_before_tick:
                    leases[rid] = dataclasses.replace(
                        lease, sleep_until_tick=min(lease.sleep_until_tick, lease.resume_before_tick),
                        wake_when_clear=False, resume_before_tick=0)
                    resumed.append(rid)
                    continue
                out.append(rid)
                leases.pop(rid, None)
        self._last_tick, self._last_due, self.resumed = tick, out, resumed
        return list(out)

    # -- ground accumulation ------------------------------------------------------------
    def record_ground(self, robot_id: int, colour: int) -> None:
        if colour not in (WHITE, BLACK):
            raise SchedulerError(f"colour={colour!r}: must be WHITE (0) or BLACK (1)")
        self._ground[self._idx(robot_id)][int(colour)] += 1

    def record_grounds(self, colours: np.ndarray) -> None:
        """One sample for every robot, ``colours`` aligned with ``robot_ids``."""
        values = np.asarray(colours).tolist()
        if len(values) != len(self._ids) or not all(c in (WHITE, BLACK) for c in values):
            raise SchedulerError(f"colours {values!r}: need one WHITE/BLACK per robot")
        for counts, c in zip(self._ground, values):
            counts[c] += 1

    def peek_ground_counts(self, robot_id: int) -> tuple[int, int]:
        white, black = self._ground[self._idx(robot_id)]
        return white, black

    def take_ground_counts(self, robot_id: int) -> tuple[int, int]:
        """(white_ticks, black_ticks) since the last take, then reset to zero."""
        counts = self._ground[self._idx(robot_id)]
        white, black = counts
        counts[0] = counts[1] = 0
        return white, black

    @property
    def robot_ids(self) -> tuple[int, ...]:
        return self._ids
