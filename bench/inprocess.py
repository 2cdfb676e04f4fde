"""The domain code of a run without ROS: arena World, Agents and ChainBackends in one loop.

What a run costs before DDS, executors and messages: the same World, Agent and ChainBackend
classes the nodes wrap, stepped tick by tick in one process; robots hear each other through
the World's radio.  The chains come from ``poi_chain.testing.make_swarm`` (keys from a fixed
seed, engine defaults, one shared execution cache as in a composed run), not from the run
plan's keys, so a run here is not the ROS run of the same seed: use it to profile and to
compare code versions (the trajectory digest it prints must not change when only speed does).

    python bench/inprocess.py [--robots 20] [--approach poi] [--rule dc] [--sim-time 60]
                              [--profile thesis-code] [--seed 7] [--cprofile out.prof] [--build-stats]
                              [--stages] [--engines testkit|plan] [--pow-work-scale 1]
                              [--peer-model radio|geth] [--pow-timing searched|drawn]
"""
from __future__ import annotations

import argparse
import os
import resource
import time


def build(args):
    from arena_sim.config import ArenaConfig
    from arena_sim.world import World
    from epuck_agent.behaviour import Agent
    from epuck_agent.chain_backend import ChainBackend, ChainBackendConfig
    from epuck_agent.config import AgentConfig, task_of
    from epuck_agent.economy_backend import EconomyDecisionBackend, EconomyEstimateBackend, economy_params
    from epuck_agent.rng import STREAM_ESTIMATE, make_rng
    from experiment_manager.run.plan import agent_settings, arena_config_kwargs, plan_run
    from experiment_manager.spec.grid import expand_grid
    from experiment_manager.spec.load import load_sweep
    from poi_chain.contract import DecisionContract, load_artifact
    from poi_chain.contract.client import certified_runtime
    from poi_chain.contract.economy import EconomyContract, economy_runtime
    from poi_chain.execcache import ExecutionCache
    from poi_chain.gossip import Gossip
    from poi_chain.testing import controller_address, make_swarm

    settings = {"approach": args.approach, "rule": args.rule, "robots": args.robots, "repetitions": 1,
                "seed": args.seed, "max_time": args.sim_time, "difficulty": args.difficulty,
                "task": task_of(args.rule)}
    contract_name = getattr(args, "contract", "strobel")
    if contract_name != "strobel":
        settings["contract"] = contract_name
    if getattr(args, "byzantine", 0):
        settings.update(byzantine=args.byzantine, byzantine_style=args.byzantine_style)
    if args.profile:
        settings["profile"] = args.profile
    chain = {}
    if args.pow_work_scale is not None:
        chain["pow_work_scale"] = args.pow_work_scale
    if args.peer_model is not None:
        chain["peer_model"] = args.peer_model
    if getattr(args, "pow_timing", None) is not None:
        chain["pow_timing"] = args.pow_timing
    if chain:
        settings["chain"] = chain
    plan = plan_run(expand_grid(load_sweep(None, settings))[0])
    world = World(ArenaConfig(**arena_config_kwargs(plan)))
    agents, backends = [], []
    swarm = contract = None
    economy = task_of(args.rule) == "estimate" or contract_name == "economy"
    if args.approach != "classical" and economy:  # the token economy, registration certified on PoI
        contract = EconomyContract()
        certifier = controller_address("bench-inprocess") if args.approach == "poi" else None
        code = economy_runtime(economy_params(plan.robots[0]), certifier)
    elif args.approach != "classical":
        artifact = load_artifact("strobel")
        contract = DecisionContract(artifact)
        code = artifact.runtime_bytecode
        if args.approach == "poi":  # as a PoI robot's genesis: voters need the controller's certificate
            code = certified_runtime(controller_address("bench-inprocess"))
    if args.approach != "classical":
        swarm = make_swarm(args.approach, args.robots, seed="bench-inprocess", contract_code=code,
                           exec_cache=ExecutionCache(), engine_params=engine_params(args, plan))
    for r in plan.robots:
        cfg = AgentConfig.from_mapping(agent_settings(r))
        backend = None
        if swarm is not None:
            i = r["robot_id"]
            chain = swarm.chains[i]
            config = ChainBackendConfig.from_parameters(r, ticks_per_second=cfg.ticks_per_second,
                                                        chain_id=chain.chain_id)
            chain_args = (config, args.rule, chain, Gossip(chain), contract, swarm.keys[i].to_bytes(),
                          swarm.addresses[i], cfg.initial_opinion)
            if economy and cfg.task == "decision":
                backend = EconomyDecisionBackend(*chain_args)
            elif economy:
                style = cfg.byzantine_style if cfg.byzantine else 0
                backend = EconomyEstimateBackend(*chain_args, byzantine_style=style,
                                                 byzantine_rng=make_rng(cfg.seed, cfg.robot_id, STREAM_ESTIMATE))
            else:
                backend = ChainBackend(*chain_args)
            backends.append(backend)
        agents.append(Agent(cfg, backend) if backend is not None else Agent(cfg))
    return world, agents, backends


def engine_params(args, plan) -> dict:
    """``--engines plan``: the engine settings a run of this plan gives its robots (PoW
    difficulty, PoI gap, signer limit and offset rule, PoA period; PoA's per-robot wiggle seed
    stays the default); ``testkit``: the engines' defaults, as the digests of earlier notes."""
    from epuck_agent.chain_backend import engine_settings

    return {} if args.engines == "testkit" else engine_settings(args.approach, plan.robots[0])


def _count_builds():
    """Wrap RobotChain.build_block (bench only) to count what the robots build."""
    from poi_chain.chain import RobotChain

    stats = {"built": [], "keys": set(), "txs": 0}
    build = RobotChain.build_block

    def counted(self, now_s, **kw):
        pending = build(self, now_s, **kw)
        if pending is not None:
            h = pending.block.header  # unsealed: identify it by height, parent and builder
            stats["built"].append((h.block_number, bytes(h.parent_hash), bytes(h.coinbase)))
            stats["keys"].add((pending.parent_hash, pending.tx_hashes))
            stats["txs"] += len(pending.tx_hashes)
        return pending

    RobotChain.build_block = counted
    return stats


def _time_views():
    """Wrap RobotChain._view_call (bench only): seconds spent in executed contract reads."""
    from poi_chain.chain import RobotChain

    spent = [0.0, 0]
    view = RobotChain._view_call

    def timed(self, *a, **kw):
        t = time.perf_counter()
        try:
            return view(self, *a, **kw)
        finally:
            spent[0] += time.perf_counter() - t
            spent[1] += 1

    RobotChain._view_call = timed
    return spent


def print_stages(wall: float, backends, views) -> None:
    """Where the stepping time of a chain run went, from the chains' own stage clocks."""
    st = [b.chain.status() for b in backends]
    stages = {
        "building candidates (EVM, state root)": sum(s.build_cpu_s for s in st),
        "sealing (PoW: the nonce search; PoI/PoA: a signature)": sum(s.seal_cpu_s for s in st),
        "checking received blocks": sum(s.verify_cpu_s for s in st),
        "executing received blocks": sum(s.exec_cpu_s for s in st),
        f"contract reads ({views[1]} executed)": views[0],
    }
    rest = wall - sum(stages.values())
    print(f"stages of the {wall:.2f} s (stage clocks, summed over robots):")
    for name, sec in stages.items():
        print(f"  {sec:8.2f} s {100 * sec / wall:5.1f} %  {name}")
    print(f"  {rest:8.2f} s {100 * rest / wall:5.1f} %  the rest: arena, agents, gossip, pools, persistence")


def step_tick(world, agents) -> None:
    """One tick: every due robot's agent stepped on its observation, its command applied, as the
    arena node does it."""
    from arena_sim.world import Command
    from epuck_agent.observation import Observation, RadioPacket

    tick = world.tick
    for rid in world.due_robots():
        o = world.observation(rid)
        obs = Observation(o.tick, rid, o.ground, o.ground_white_ticks, o.ground_black_ticks, o.proximity, o.radio,
                          o.resumed)
        c = agents[rid].step(obs)
        # stamped with the true sender and tick, as the arena node does
        outbox = tuple(RadioPacket(rid, p.kind, p.payload, tick) for p in c.outbox)
        repeat = tuple(RadioPacket(rid, p.kind, p.payload, tick) for p in c.repeat)
        world.apply(rid, Command(c.left, c.right, outbox, c.sleep_until_tick, c.wake_on_radio,
                                 c.wake_on_proximity, sum(1 << i for i in c.wake_proximity_sensors),
                                 c.wake_when_clear, repeat, c.repeat_from_tick, c.repeat_period_ticks,
                                 c.repeat_until_tick, c.resume_before_tick, c.resume_left, c.resume_right,
                                 c.radio_from_tick, c.radio_kinds))
    world.step_tick()


def run(world, agents, backends, ticks: int):
    for _ in range(ticks):
        step_tick(world, agents)
    opinions = [a.opinion for a in agents]
    heights = [b.chain.height for b in backends]
    return opinions, heights


def trajectory_digest(world, agents, backends) -> str:
    """What must not change when only speed does, in 12 hex digits."""
    import hashlib

    poses = sorted((rid, round(x, 9), round(y, 9), round(th, 9)) for rid, (x, y, th) in world.arena.poses().items())
    state = (poses, [a.opinion for a in agents], [a.decision_count for a in agents], world.radio_stats(),
             [b.chain.head_hash.hex() for b in backends])
    return hashlib.sha256(repr(state).encode()).hexdigest()[:12]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--robots", type=int, default=20)
    parser.add_argument("--approach", default="poi", choices=("classical", "pow", "poi", "poa"))
    parser.add_argument("--rule", default="dc", help="dmmd, dmvd, dc; the estimate task: averaging, wmsr "
                        "(classical), economy (a chain: the token economy)")
    parser.add_argument("--contract", choices=("strobel", "economy"), default="strobel",
                        help="the decision task's contract (economy: a ticket per vote)")
    parser.add_argument("--byzantine", type=int, default=0)
    parser.add_argument("--byzantine-style", type=int, default=5)
    parser.add_argument("--difficulty", type=float, default=0.52)
    parser.add_argument("--sim-time", type=float, default=60.0)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--profile", default=None, help="parameter profile (config/profiles/NAME.yaml)")
    parser.add_argument("--cprofile", default=None, help="write a cProfile of the stepping loop here")
    parser.add_argument("--build-stats", action="store_true",
                        help="count candidate blocks built, how many share a parent and transaction list "
                             "with another robot's (what sharing their execution could save), and how many "
                             "end on the canonical chain")
    parser.add_argument("--engines", choices=("testkit", "plan"), default="testkit",
                        help="engine settings: the engines' defaults (testkit; the digests of earlier notes) "
                             "or the run plan's (plan: PoW difficulty, PoI/PoA periods, as a sweep run has them)")
    parser.add_argument("--pow-work-scale", type=int, default=None,
                        help="chain.pow_work_scale with --engines plan (default: the sweep default; 1: "
                             "the unscaled difficulty and hash budgets)")
    parser.add_argument("--pow-timing", choices=("searched", "drawn"), default=None,
                        help="chain.pow_timing (--engines plan; default: the config default, drawn)")
    parser.add_argument("--peer-model", choices=("radio", "geth"), default=None,
                        help="chain.peer_model (default: the profile's): chain traffic over the radio or over "
                             "geth peer links (arena_sim.peer_links)")
    parser.add_argument("--stages", action="store_true",
                        help="split a chain run's stepping time into building, sealing, checking, executing "
                             "and contract reads (the chains' stage clocks) and the rest")
    args = parser.parse_args(argv)
    builds = _count_builds() if args.build_stats else None
    views = _time_views() if args.stages else None
    t0 = time.perf_counter()
    world, agents, backends = build(args)
    setup_s = time.perf_counter() - t0
    ticks = int(round(args.sim_time * 10))
    r0, t1 = resource.getrusage(resource.RUSAGE_SELF), time.perf_counter()
    if args.cprofile:
        import cProfile

        prof = cProfile.Profile()
        opinions, heights = prof.runcall(run, world, agents, backends, ticks)
        prof.dump_stats(args.cprofile)
    else:
        opinions, heights = run(world, agents, backends, ticks)
    wall = time.perf_counter() - t1
    r1 = resource.getrusage(resource.RUSAGE_SELF)
    cpu = r1.ru_utime + r1.ru_stime - r0.ru_utime - r0.ru_stime
    print(f"in-process {args.approach} {args.rule}, {args.robots} robots, {args.sim_time:.0f} simulated s: "
          f"stepping {wall:.2f} s wall, {cpu:.2f} s CPU, x{args.sim_time / wall:.1f} real time; "
          f"set-up {setup_s:.2f} s; "
          f"load average {' '.join(f'{x:.1f}' for x in os.getloadavg())}")
    print(f"end state: white {opinions.count(0)} of {len(opinions)}, chain heights {heights}")
    print(f"agent steps: {sum(a.steps for a in agents)}; "
          f"trajectory digest {trajectory_digest(world, agents, backends)} "
          "(final poses, opinions, decisions, radio counters, chain heads: equal digests, same run)")
    if views is not None and backends:
        print_stages(wall, backends, views)
    if builds is not None and backends:
        chain0 = backends[0].chain
        canonical = set()
        for n in range(1, chain0.height + 1):
            h = chain0.get_header(chain0.canonical_hash(n))
            canonical.add((h.block_number, bytes(h.parent_hash), bytes(h.coinbase)))
        built = builds["built"]
        print(f"candidate blocks built: {len(built)}; distinct (parent, transaction list): {len(builds['keys'])}; "
              f"transactions executed in them: {builds['txs']}; on robot 0's final canonical chain: "
              f"{sum(1 for h in built if h in canonical)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
