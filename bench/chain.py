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
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "src", "poi_chain"))

import rlp  # noqa: E402

from poi_chain.chain import decode_block  # noqa: E402
from poi_chain.engines import make_engine  # noqa: E402
from poi_chain.execcache import ExecutionCache  # noqa: E402
from poi_chain.genesis import DECISION_CONTRACT_ADDRESS  # noqa: E402
from poi_chain.testkit import COUNTER_RUNTIME, make_swarm, sign_tx  # noqa: E402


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
            v0, e0, h0 = c.verify_cpu_s, c.exec_cpu_s, c.exec_cache_hits
            w0, t0 = time.perf_counter(), time.thread_time()
            c.import_block(raw, t)
            per["import"].append(time.thread_time() - t0)
            per["import_wall"].append(time.perf_counter() - w0)
            per["checks"].append(c.verify_cpu_s - v0)
            per["exec"].append(c.exec_cpu_s - e0)
            hits += c.exec_cache_hits - h0
        for k, v in per.items():
            rows[k].append(statistics.fmean(v))
        rows["hits"].append(hits)
    heads = {c.head_hash for c in chains}
    assert len(heads) == 1
    out = {k: statistics.median(v) * 1000 for k, v in rows.items() if k != "hits"}
    out["hits"] = sum(rows["hits"])
    out["receivers"] = (args.robots - 1) * args.blocks
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--robots", type=int, default=8)
    ap.add_argument("--blocks", type=int, default=10)
    ap.add_argument("--engines", default="poi,poa,pow")
    ap.add_argument("--contract", choices=("native", "counter"), default="native")
    ap.add_argument("--pow-difficulty", type=int, default=2**14)
    ap.add_argument("--txs", default="0,10")
    args = ap.parse_args(argv)
    contract = load_contract(args.contract)
    print(f"robots={args.robots} blocks={args.blocks} txs: {contract[3]}; pow difficulty={args.pow_difficulty}")
    print("CPU ms per block (median); import/checks/exec = mean over receiving robots")
    hdr = f"{'engine':6} {'txs':>3} {'cache':>5} | {'build':>7} {'seal':>7} | {'engine':>6} {'checks':>7} {'exec':>7} {'import':>7} {'wall':>7} | hits"
    print(hdr)
    print("-" * len(hdr))
    for engine in args.engines.split(","):
        for ntx in (int(x) for x in args.txs.split(",")):
            for use_cache in (False, True):
                r = run(engine, ntx, use_cache, args, contract)
                print(
                    f"{engine:6} {ntx:>3} {'on' if use_cache else 'off':>5} | {r['build']:7.2f} {r['seal']:7.2f} | "
                    f"{r['engine']:6.2f} {r['checks']:7.2f} {r['exec']:7.2f} {r['import']:7.2f} {r['import_wall']:7.2f} | "
                    f"{r['hits']}/{r['receivers']}",
                    flush=True,
                )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
