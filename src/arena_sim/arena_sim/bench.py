"""Micro-benchmark of the arena: ``python -m arena_sim.bench [--robots 20] [--ticks 3000]``.

Drives every robot with a crude random walk with obstacle avoidance (so, as in the
benchmark, only a few robots are near a wall or a neighbour at any time) and reports the
median CPU cost of ``World.step_tick``, of ``observation``/``apply`` and of proximity.
"""
from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import dataclass

from .config import ArenaConfig
from .world import Command, World


@dataclass(frozen=True)
class _Packet:
    sender: int
    payload: bytes


class _Walker:
    """Straight runs with occasional arcs; on a front obstacle, spin ~150 deg away."""

    def __init__(self) -> None:
        self._spin_until: dict[int, tuple[int, float]] = {}

    def command(self, obs, k: int) -> Command:
        rid, p = obs.robot_id, obs.proximity
        until, left = self._spin_until.get(rid, (-1, 0.0))
        if k < until:
            return Command(left, -left)
        if max(p[0], p[1], p[6], p[7]) > 0.05:
            left = 0.16 if p[6] + p[7] > p[0] + p[1] else -0.16
            self._spin_until[rid] = (k + 4, left)
            return Command(left, -left)
        turn = 0.06 if (k // 40 + rid) % 3 == 0 else 0.0
        outbox = [_Packet(rid, b"x" * 64)] if (k + rid) % 10 == 0 else []
        return Command(0.16, 0.16 - turn, outbox)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--robots", type=int, default=20)
    ap.add_argument("--ticks", type=int, default=3000)
    ap.add_argument("--substeps", type=int, default=ArenaConfig().physics_substeps)
    args = ap.parse_args(argv)
    world = World(ArenaConfig(robot_count=args.robots, physics_substeps=args.substeps, seed=1))
    step_ns, io_ns, near = [], [], []
    # CPU time of this thread: wall-clock samples are inflated whenever other processes
    # share the cores, CPU time is what the arena actually costs.
    clock = time.thread_time_ns
    walker = _Walker()
    for k in range(args.ticks):
        t0 = clock()
        for rid in world.due_robots():
            world.apply(rid, walker.command(world.observation(rid), k))
        t1 = clock()
        world.step_tick()
        t2 = clock()
        io_ns.append(t1 - t0)
        step_ns.append(t2 - t1)
        near.append(sum(1 for r in world.robot_ids if max(world.arena.proximity(r)) > 0))

    arena = world.arena
    free, busy = [], []
    for _ in range(200):
        arena._read_poses()  # drop the per-tick caches to time cold proximity reads
        for rid in arena.robot_ids:
            t0 = clock()
            reading = arena.proximity(rid)
            (busy if max(reading) > 0 else free).append(clock() - t0)

    def us(xs):
        return f"{statistics.median(xs) / 1000:7.1f} us" if xs else "      n/a"
    print(f"{args.robots} robots, {args.ticks} ticks, {args.substeps} substeps/tick, "
          f"{statistics.mean(near):.1f} robots sensing something per tick")
    print(f"World.step_tick              median {us(step_ns)}  (p90 "
          f"{sorted(step_ns)[int(0.9 * len(step_ns))] / 1000:.1f} us)")
    print(f"observation+apply, all robots median {us(io_ns)}  per tick")
    print(f"proximity, nothing in range   median {us(free)}  per robot (cold cache)")
    print(f"proximity, obstacle in range  median {us(busy)}  per robot (cold cache)")
    print(f"radio: {world.radio_stats()}")


if __name__ == "__main__":
    main()
