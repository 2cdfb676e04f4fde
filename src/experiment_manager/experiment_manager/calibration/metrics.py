"""What sets consensus time, measured per run on a :class:`~.trace.Trace` the same way for both worlds.

Motion is classified tick by tick from the pose change alone (no controller internals), so the
ARGoS and the pymunk worlds are read by one rule: with v the speed and w the turn rate over the
tick, and v_max the wheel speed,

- ``straight``: w < ``TURN_RATE`` (0.3 rad/s) and v >= ``MOVING`` * v_max (25 %);
- ``turning``: w >= 0.3 rad/s and v < 25 % of v_max (a walk turn on the spot, wheels opposed);
- ``curving``: w >= 0.3 rad/s while moving (obstacle avoidance: one wheel stopped);
- ``stalled``: neither moving nor turning (pushing against a wall or a robot).

Contacts are episodes: a wall contact while the robot's centre is within radius + 5 mm of a
wall's inner face, a robot contact while two centres are within two radii + 5 mm. A pair is
"in range" while its centres are within the radio range; ``in_range_s`` is the median length of
those episodes that began and ended inside the run.
"""
from __future__ import annotations

import math
from typing import Dict, List

import numpy as np

from experiment_manager.calibration.trace import BLACK, Trace

__all__ = ["METRICS", "run_metrics"]

TURN_RATE = 0.3     # rad/s
MOVING = 0.25       # share of the wheel speed
CONTACT_MARGIN = 0.005  # m

# name -> (unit, what it is): the columns of a calibration CSV, in order
METRICS: Dict[str, tuple] = {
    "distance_m_per_min": ("m/min", "distance driven per simulated minute"),
    "straight_share": ("", "share of ticks driving straight"),
    "turning_share": ("", "share of ticks turning on the spot"),
    "curving_share": ("", "share of ticks curving (avoidance)"),
    "stalled_share": ("", "share of ticks neither moving nor turning"),
    "straight_run_m": ("m", "median length of a straight run"),
    "wall_contacts_per_min": ("1/min", "wall contacts per robot and minute"),
    "robot_contacts_per_min": ("1/min", "robot contacts per robot and minute"),
    "in_range_s": ("s", "median time two robots stay in radio range"),
    "encounters_per_min": ("1/min", "robots coming into range, per robot and minute"),
    "heard_per_dissemination": ("", "mean distinct senders heard in a dissemination"),
    "exploration_s": ("s", "mean exploration duration"),
    "dissemination_s": ("s", "mean dissemination duration"),
    "quality_bias": ("", "mean quality minus the true share of the explored opinion's colour"),
    "quality_abs_error": ("", "mean |quality - true share|"),
}


def _episodes(mask: np.ndarray) -> List[tuple]:
    """(start, end) index pairs of the runs of True in a 1-D boolean array (end exclusive)."""
    m = np.concatenate(([False], mask, [False])).astype(np.int8)
    d = np.diff(m)
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)))


def run_metrics(trace: Trace) -> Dict[str, float]:
    g = trace.geometry
    dt = 1.0 / g.ticks_per_second
    robots = sorted(trace.tracks)
    minutes = trace.duration_s / 60.0
    if minutes <= 0:
        raise ValueError(f"{trace.name}: the trace holds a single tick")
    classes = {"straight": 0, "turning": 0, "curving": 0, "stalled": 0}
    distance, runs, wall_contacts, n_ticks = 0.0, [], 0, 0
    for rid in robots:
        t = trace.tracks[rid]
        gaps = np.diff(t.ticks)
        if np.any(gaps != 1):
            bad = int(gaps[gaps != 1][0])
            raise ValueError(f"{trace.name}: robot {rid}: consecutive poses {bad} ticks apart (one a tick needed)")
        step = np.hypot(np.diff(t.x), np.diff(t.y))
        turn = np.abs((np.diff(t.theta) + math.pi) % (2 * math.pi) - math.pi)
        moving = step / dt >= MOVING * g.max_speed_m_s
        turning = turn / dt >= TURN_RATE
        straight = moving & ~turning
        classes["straight"] += int(straight.sum())
        classes["turning"] += int((turning & ~moving).sum())
        classes["curving"] += int((turning & moving).sum())
        classes["stalled"] += int((~turning & ~moving).sum())
        n_ticks += len(step)
        distance += float(step.sum())
        runs += [float(step[a:b].sum()) for a, b in _episodes(straight)]
        reach = g.robot_radius_m + CONTACT_MARGIN
        near_wall = ((t.x - g.lo < reach) | (g.hi - t.x < reach) | (t.y - g.lo < reach) | (g.hi - t.y < reach))
        wall_contacts += len(_episodes(near_wall))
    robot_contacts, encounters, in_range = 0, 0, []
    for i, a in enumerate(robots):
        for b in robots[i + 1:]:
            ta, tb = trace.tracks[a], trace.tracks[b]
            d = np.hypot(ta.x - tb.x, ta.y - tb.y)
            robot_contacts += 2 * len(_episodes(d < 2 * g.robot_radius_m + CONTACT_MARGIN))
            eps = _episodes(d <= g.comm_range_m)
            encounters += 2 * sum(1 for s, _e in eps if s > 0)
            in_range += [(e - s) * dt for s, e in eps if s > 0 and e < len(d)]
    expl = [e for t in trace.tracks.values() for e in t.explorations]
    diss = [d for t in trace.tracks.values() for d in t.disseminations]
    white = 1.0 - trace.black_share
    errors = [q - (trace.black_share if op == BLACK else white) for _s, _e, q, op in expl]
    per_robot_minute = len(robots) * minutes
    return {
        "distance_m_per_min": distance / per_robot_minute,
        **{f"{k}_share": v / n_ticks for k, v in classes.items()},
        "straight_run_m": float(np.median(runs)) if runs else float("nan"),
        "wall_contacts_per_min": wall_contacts / per_robot_minute,
        "robot_contacts_per_min": robot_contacts / per_robot_minute,
        "in_range_s": float(np.median(in_range)) if in_range else float("nan"),
        "encounters_per_min": encounters / per_robot_minute,
        "heard_per_dissemination": float(np.mean([h for _s, _e, h in diss])) if diss else float("nan"),
        "exploration_s": float(np.mean([(e - s) * dt for s, e, _q, _o in expl])) if expl else float("nan"),
        "dissemination_s": float(np.mean([(e - s) * dt for s, e, _h in diss])) if diss else float("nan"),
        "quality_bias": float(np.mean(errors)) if errors else float("nan"),
        "quality_abs_error": float(np.mean(np.abs(errors))) if errors else float("nan"),
    }
