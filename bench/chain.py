#!/usr/bin/env python3
"""Seal, verify and import cost per consensus engine, empty and 10-tx blocks, with and
without the process-wide execution cache.

    .venv/bin/python bench/chain.py [--robots 8] [--blocks 10] [--engines poi,poa,pow]
                                    [--contract native|counter] [--pow-difficulty 16384]

All figures are CPU time of the calling thread (``time.thread_time``), in milliseconds per
block (median over blocks, mean over receiving robots), so that other processes on the
machine do not inflate them; the wall-clock figure is printed for reference.

Columns:
  build    executing the block's transactions at the sealer (header, txs, state root)
  seal     the engine's seal only (PoI/PoA: one secp256k1 signature; PoW: nonce search at
           --pow-difficulty, single core)
  engine   the engine's verify() alone at a receiver (seal recovery, certificate, timestamp
           rule, signer limit, difficulty), fresh engine without an author cache
  checks   everything a receiver does before execution: size, RLP decode, py-evm header
           rules, tx root, tx chain ids, engine verify, tx signature recovery (skipped on a
           cache hit: the cached execution recovered them from exactly this body)
  exec     EVM execution + result comparison (cache hit: copying and hash-checking the
           cached trie nodes, comparing roots)
  import   whole RobotChain.import_block (checks + exec + persist + fork choice + mempool)

Two more sections (``--sections table,rate,micro``, all by default), both driving a swarm of
RobotChains tick by tick the way the robots do (``RobotChain.mine(now, hash_budget)`` on every
robot every tick, a sealed block imported by every other robot at once):
  rate     CPU per sealed block, whole swarm (every mine/build/seal/import call), PoI and PoA
           at their block period and PoW at the difficulty that gives the same mean block
           interval with the robots' hash budget (difficulty = robots x budget x ticks/s x period);
           also the chain's seal/build/verify/exec counters alone, and seal + every receiver's
           whole import_block without the sealer's building (the speed goal's "seal + verify +
           import"); --rate-exec-cache off: every receiver executes the block (process
           isolation) instead of copying the sealer's execution (a composed run)
  micro    the thesis's micro-test (section 8.5, Tables 32 and 34): a counter contract
           incremented by 100 transactions sent one after the other, each sent when the
           previous one is in a block: mean time to inclusion (simulated s) and CPU (per tx,
           and as the share of one core the swarm would use running at real time)
The load average is printed with each section: other processes make the wall figures noisy;
the CPU figures are per thread and much less so.
"""
from __future__ import annotations

import argparse
import os
import statistics
import time

import rlp

from poi_chain.chain import decode_block
from poi_chain.engines import make_engine
from poi_chain.execcache import ExecutionCache
from poi_chain.genesis import DECISION_CONTRACT_ADDRESS
from poi_chain.testing import COUNTER_RUNTIME, make_swarm, sign_tx


def load_contract(kind: str):
    """(runtime code, calldata(i) function, gas per tx, label)."""
    if kind == "native":
        try:
            from poi_chain.contract import DecisionContract, load_artifact

            art = load_artifact("native")
            dc = DecisionContract(art)

            def calldata(i: int) -> bytes:
                return dc.publish_calldata(1 + i % 2, 5000 + i % 5000)

            return art.runtime_bytecode, calldata, 300_000, "native decision contract publish()"
        except Exception as exc:  # pragma: no cover - depends on the contract build
            print(f"(native contract unavailable: {type(exc).__name__}: {exc}; using counter)")
    return COUNTER_RUNTIME, (lambda i: (i + 1).to_bytes(32, "big")), 100_000, "counter contract (SSTORE x2)"


class Timed:
    """Wrap engine.seal to measure it alone."""

    def __init__(self, engine):
        self.engine = engine
        self.inner = engine.seal
        self.last = 0.0
        engine.seal = self

    def __call__(self, header, budget=None):
        t0 = time.thread_time()
        try:
            return self.inner(header, budget)
        finally:
            self.last = time.thread_time() - t0


def run(engine: str, ntx: int, use_cache: bool, args, contract) -> dict:
    code, calldata, gas, _ = contract
    params = {"difficulty": args.pow_difficulty, "hash_budget": 10**9} if engine == "pow" else {}
    if engine == "poi":
        params["n"] = args.robots
    cache = ExecutionCache() if use_cache else None
    s = make_swarm(engine, args.robots, seed="bench", contract_code=code, exec_cache=cache, engine_params=params)
    chains = s.chains
    timers = [Timed(c.engine) for c in chains]
    probe_params = {k: v for k, v in params.items() if k != "hash_budget"}
    nonces = [0] * args.robots
    t = 0
    rows = {k: [] for k in ("build", "seal", "engine", "checks", "exec", "import", "import_wall", "hits")}
    for b in range(args.blocks):
        for j in range(ntx):
            i = (b * ntx + j) % args.robots
            raw_tx = sign_tx(s.keys[i], nonce=nonces[i], to=DECISION_CONTRACT_ADDRESS,
                             data=calldata(b * ntx + j), gas=gas, chain_id=s.genesis.chain_id)
            nonces[i] += 1
            for c in chains:
                c.add_transaction(raw_tx)
        pending = producer = None
        while pending is None:
            t += 1
            for k, c in enumerate(chains):
                t0 = time.thread_time()
                pending = c.build_block(t)
                dt = time.thread_time() - t0
                if pending is not None:
                    producer = k
                    break
        rows["build"].append(dt)
        raw = chains[producer].seal(pending, budget=10**9)
        assert raw is not None
        rows["seal"].append(timers[producer].last)
        assert len(decode_block(raw).transactions) == ntx
        per = {k: [] for k in ("engine", "checks", "exec", "import", "import_wall")}
        hits = 0
        for k, c in enumerate(chains):
            if k == producer:
                continue
            blk = rlp.decode(raw, sedes=c.vm_class.get_block_class())
            parent = c.get_header(blk.header.parent_hash)
            probe = make_engine(engine, **probe_params)
            t0 = time.thread_time()
            probe.verify(blk.header, parent, c.view, t)
            per["engine"].append(time.thread_time() - t0)
            v0, e0, h0 = c.stats.verify_cpu_s, c.stats.exec_cpu_s, c.stats.exec_cache_hits
            w0, t0 = time.perf_counter(), time.thread_time()
            c.import_block(raw, t)
            per["import"].append(time.thread_time() - t0)
            per["import_wall"].append(time.perf_counter() - w0)
            per["checks"].append(c.stats.verify_cpu_s - v0)
            per["exec"].append(c.stats.exec_cpu_s - e0)
            hits += c.stats.exec_cache_hits - h0
        for k, v in per.items():
            rows[k].append(statistics.fmean(v))
        rows["hits"].append(hits)
    heads = {c.head_hash for c in chains}
    assert len(heads) == 1
    out = {k: statistics.median(v) * 1000 for k, v in rows.items() if k != "hits"}
    out["hits"] = sum(rows["hits"])
    out["receivers"] = (args.robots - 1) * args.blocks
    return out


TICKS_PER_S = 10  # the arena's default tick rate


def loadavg() -> str:
    try:
        return "load average %.2f %.2f %.2f" % os.getloadavg()
    except OSError:  # pragma: no cover
        return "load average ?"


class TickedSwarm:
    """Robots mining tick by tick: every robot's mine() each tick, sealed blocks imported by all."""

    def __init__(self, engine: str, robots: int, *, period_s: int, hash_budget: int, pow_difficulty: int,
                 code: bytes, seed: str = "bench", exec_cache: bool = True) -> None:
        if engine == "poi":
            params = {"n": robots, "min_gap_s": period_s}
        elif engine == "poa":
            params = {"period_s": period_s}
        else:
            params = {"difficulty": pow_difficulty, "hash_budget": hash_budget}
        self.swarm = make_swarm(engine, robots, seed=seed, contract_code=code,
                                exec_cache=ExecutionCache() if exec_cache else None, engine_params=params)
        self.chains = self.swarm.chains
        self.hash_budget = hash_budget
        self.tick = 0
        self.blocks = 0
        self.cpu_s = 0.0  # thread CPU of every mine/import/add_transaction call
        self.import_cpu_s = 0.0  # of the import_block calls alone (every receiver of every block)

    @property
    def now(self) -> float:
        return self.tick / TICKS_PER_S

    def send(self, raw_tx: bytes) -> bytes:
        t0 = time.thread_time()
        tx_hash = b""
        for c in self.chains:
            tx_hash = c.add_transaction(raw_tx)
        self.cpu_s += time.thread_time() - t0
        return tx_hash

    def step(self) -> None:
        self.tick += 1
        now = self.now
        t0 = time.thread_time()
        for i, c in enumerate(self.chains):
            raw = c.mine(now, self.hash_budget)
            if raw is None:
                continue
            self.blocks += 1
            t_import = time.thread_time()
            for k, other in enumerate(self.chains):
                if k != i:
                    other.import_block(raw, now)
            self.import_cpu_s += time.thread_time() - t_import
        self.cpu_s += time.thread_time() - t0


def equal_rate_difficulty(args) -> int:
    return args.robots_rate * args.hash_budget * TICKS_PER_S * args.rate_period_s


def run_rate(args) -> None:
    """CPU per sealed block for the whole swarm, every engine at the same mean block interval."""
    difficulty = equal_rate_difficulty(args)
    print(f"\n== CPU per sealed block at an equal block rate ({loadavg()})")
    print(f"{args.robots_rate} robots, {args.rate_time:.0f} simulated s, one counter tx per simulated s; "
          f"execution cache {args.rate_exec_cache}; "
          f"PoI/PoA period {args.rate_period_s} s; PoW difficulty {difficulty} = robots x hash budget "
          f"{args.hash_budget} x {TICKS_PER_S} ticks/s x {args.rate_period_s} s")
    hdr = (f"{'engine':6} | {'blocks':>6} {'interval s':>10} | {'CPU ms/block':>12} {'CPU s total':>11} | vs PoW       "
           f"| {'seal+build+verify+exec ms/block':>31} | vs PoW       | {'seal+import ms/block':>20} | vs PoW")
    print(hdr)
    print("-" * len(hdr))
    figures = {}
    for engine in args.engines.split(","):
        ts = TickedSwarm(engine, args.robots_rate, period_s=args.rate_period_s, hash_budget=args.hash_budget,
                         pow_difficulty=difficulty, code=COUNTER_RUNTIME, exec_cache=args.rate_exec_cache == "on")
        nonces = [0] * args.robots_rate
        sent = 0
        while ts.tick < args.rate_time * TICKS_PER_S:
            if ts.tick % TICKS_PER_S == 0:  # one transaction per simulated second, senders in turn
                i = sent % args.robots_rate
                ts.send(sign_tx(ts.swarm.keys[i], nonce=nonces[i], to=DECISION_CONTRACT_ADDRESS,
                                data=(sent + 1).to_bytes(32, "big"), gas=100_000, chain_id=ts.swarm.genesis.chain_id))
                nonces[i] += 1
                sent += 1
            ts.step()
        heads = {c.head_hash for c in ts.chains}
        assert len(heads) == 1, f"{engine}: the robots disagree on the head"
        per_block = ts.cpu_s / max(ts.blocks, 1)
        # the chain's own counters: sealing (PoW: all hashing), building, checks, execution
        work = sum(c.stats.seal_cpu_s + c.stats.build_cpu_s + c.stats.verify_cpu_s + c.stats.exec_cpu_s
                   for c in ts.chains)
        # the speed goal's measure: sealing plus every receiver's whole import (verify, execution
        # or cache hit, persistence, fork choice), without the sealer's building of the block
        sealing = sum(c.stats.seal_cpu_s for c in ts.chains) + ts.import_cpu_s
        blocks = max(ts.blocks, 1)
        figures[engine] = (ts.blocks, per_block, ts.cpu_s, work / blocks, sealing / blocks)
    pow_figures = figures.get("pow")

    def versus(engine: str, value: float, index: int) -> str:
        if pow_figures is None or engine == "pow" or not value:
            return f"{'-':12}"
        return f"{pow_figures[index] / value:6.1f}x less"

    for engine, (blocks, per_block, total, work, sealing) in figures.items():
        interval = args.rate_time / blocks if blocks else float("nan")
        print(f"{engine:6} | {blocks:6d} {interval:10.2f} | {per_block * 1000:12.2f} {total:11.2f} | "
              f"{versus(engine, per_block, 1)} | {work * 1000:31.2f} | {versus(engine, work, 3)} | "
              f"{sealing * 1000:20.2f} | {versus(engine, sealing, 4)}", flush=True)
    print("(CPU ms/block: every call of the swarm, idle ticks included; the second figure: the chain's "
          "seal/build/verify/exec counters only; the third: seal + every receiver's import_block, "
          "the sealer's building left out, with the execution cache as above)")


def run_micro(args) -> None:
    """The thesis's micro-test: 100 counter increments, each waited for, per engine."""
    print(f"\n== thesis micro-test: {args.micro_txs} counter increments, one after the other ({loadavg()})")
    print(f"{args.robots_micro} robots mining; PoI/PoA period {args.period_s} s; PoW difficulty "
          f"{args.micro_pow_difficulty}, hash budget {args.hash_budget}/tick/robot; thesis (Tables 32, 34): "
          f"PoI 3001 ms, PoW 3261 ms to inclusion; PoI 79.6 % CPU on a Raspberry Pi 3, PoW crashed it")
    hdr = (f"{'engine':6} | {'mean incl. s':>12} {'max s':>6} {'blocks':>6} | {'CPU ms/tx':>9} "
           f"{'CPU % of a core, swarm, real time':>33} | counter")
    print(hdr)
    print("-" * len(hdr))
    for engine in args.engines.split(","):  # ("real time": CPU s / simulated s, all robots on one core)
        ts = TickedSwarm(engine, args.robots_micro, period_s=args.period_s, hash_budget=args.hash_budget,
                         pow_difficulty=args.micro_pow_difficulty, code=COUNTER_RUNTIME)
        sender = ts.swarm.keys[0]
        waits = []
        for n in range(args.micro_txs):
            raw = sign_tx(sender, nonce=n, to=DECISION_CONTRACT_ADDRESS, data=(n + 1).to_bytes(32, "big"),
                          gas=100_000, chain_id=ts.swarm.genesis.chain_id)
            sent_at = ts.now
            tx_hash = ts.send(raw)
            while ts.chains[0].tx_location(tx_hash) is None:
                ts.step()
            waits.append(ts.now - sent_at)
        counter = ts.chains[0].storage_of(DECISION_CONTRACT_ADDRESS, 0)
        assert counter == args.micro_txs, f"{engine}: counter {counter}, expected {args.micro_txs}"
        usage = 100.0 * ts.cpu_s / ts.now
        print(f"{engine:6} | {statistics.fmean(waits):12.2f} {max(waits):6.1f} {ts.blocks:6d} | "
              f"{ts.cpu_s / args.micro_txs * 1000:9.2f} {usage:32.1f}% | {counter}", flush=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--robots", type=int, default=8)
    ap.add_argument("--blocks", type=int, default=10)
    ap.add_argument("--engines", default="poi,poa,pow")
    ap.add_argument("--contract", choices=("native", "counter"), default="native")
    ap.add_argument("--pow-difficulty", type=int, default=2**14)
    ap.add_argument("--txs", default="0,10,50")
    ap.add_argument("--sections", default="table,rate,micro", help="table, rate, micro (comma-separated)")
    ap.add_argument("--period-s", type=int, default=1, help="PoI/PoA block period (the robots' chain_block_period_s)")
    ap.add_argument("--hash-budget", type=int, default=400, help="PoW hashes per robot per tick (chain_hash_budget)")
    ap.add_argument("--robots-rate", type=int, default=10, help="robots in the equal-rate section")
    ap.add_argument("--rate-period-s", type=int, default=10,
                    help="block interval of the equal-rate section (10 s: the sweeps' PoW, difficulty 400000)")
    ap.add_argument("--rate-exec-cache", choices=("on", "off"), default="on",
                    help="the process-wide execution cache in the equal-rate section: on (a composed run: "
                         "a receiver copies the sealer's execution) or off (process isolation: every "
                         "receiver executes the block)")
    ap.add_argument("--rate-time", type=float, default=200.0, help="simulated seconds in the equal-rate section")
    ap.add_argument("--robots-micro", type=int, default=10, help="robots mining in the micro-test")
    ap.add_argument("--micro-txs", type=int, default=100)
    ap.add_argument("--micro-pow-difficulty", type=int, default=400_000,
                    help="PoW difficulty in the micro-test (default: the sweeps' chain.pow_difficulty)")
    args = ap.parse_args(argv)
    import rlp.codec

    # pyrlp's Rust backend (requirements.lock) takes about a fifth off a PoI run; say which ran
    print(f"rlp codec: {'rusty-rlp (Rust)' if getattr(rlp.codec, 'rusty_rlp', None) else 'pure Python'}")
    sections = set(args.sections.split(","))
    if "rate" in sections:
        run_rate(args)
    if "micro" in sections:
        run_micro(args)
    if "table" not in sections:
        return 0
    print(f"\n== seal / verify / import per block ({loadavg()})")
    contract = load_contract(args.contract)
    print(f"robots={args.robots} blocks={args.blocks} txs: {contract[3]}; pow difficulty={args.pow_difficulty}")
    print("CPU ms per block (median); import/checks/exec = mean over receiving robots")
    hdr = (f"{'engine':6} {'txs':>3} {'cache':>5} | {'build':>7} {'seal':>7} | "
           f"{'engine':>6} {'checks':>7} {'exec':>7} {'import':>7} {'wall':>7} | hits")
    print(hdr)
    print("-" * len(hdr))
    for engine in args.engines.split(","):
        for ntx in (int(x) for x in args.txs.split(",")):
            for use_cache in (False, True):
                r = run(engine, ntx, use_cache, args, contract)
                print(
                    f"{engine:6} {ntx:>3} {'on' if use_cache else 'off':>5} | {r['build']:7.2f} {r['seal']:7.2f} | "
                    f"{r['engine']:6.2f} {r['checks']:7.2f} {r['exec']:7.2f} {r['import']:7.2f} "
                    f"{r['import_wall']:7.2f} | "
                    f"{r['hits']}/{r['receivers']}",
                    flush=True,
                )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
