"""``ros2 run experiment_manager chain-rpc (--run RUN_DIR | --bag BAG | --live) --robot N [--port 8545]``.

Rebuilds robot N's chain from a finished run's bag, or follows it in a running run (``--live``:
:mod:`.live`), and serves Ethereum JSON-RPC (read methods only) on loopback; ``--diff A B``
prints where robots A's and B's canonical chains part in a bag.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import List, Optional

DEFAULT_PORT = 8545
LIVE_WAIT_S = 60.0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ros2 run experiment_manager chain-rpc",
        description="Serve one robot's chain, rebuilt from a run's bag, over Ethereum JSON-RPC (read only), "
                    "or compare two robots' chains.")
    source = parser.add_mutually_exclusive_group()  # one of the three: main() says which is missing
    source.add_argument("--run", metavar="RUN_DIR", help="a recorded run's directory DIR/runs/<run_id> "
                                                        "(its bag is DIR/bags/<run_id>)")
    source.add_argument("--bag", metavar="BAG", help="a run's bag (rosbag2 directory or .mcap/.db3 file)")
    parser.add_argument("--live", action="store_true",
                        help="follow robot N's chain in a running run on this ROS_DOMAIN_ID; with --run RUN_DIR "
                             "its genesis comes from RUN_DIR/params.yaml (any run), without it from the robot's "
                             "parameter service (a run with --isolation process)")
    what = parser.add_mutually_exclusive_group(required=True)
    what.add_argument("--robot", type=int, metavar="N", help="the robot whose chain to serve")
    what.add_argument("--diff", type=int, nargs=2, metavar=("A", "B"),
                      help="print where robots A's and B's canonical chains part, then exit")
    parser.add_argument("--port", type=int, default=DEFAULT_PORT,
                        help=f"TCP port (default: {DEFAULT_PORT}; 0: any free port, printed)")
    parser.add_argument("--host", default="127.0.0.1",
                        help="address to bind (default: 127.0.0.1, this machine only); another address "
                             "needs --allow-remote")
    parser.add_argument("--allow-remote", action="store_true", help="serve on a non-loopback --host")
    parser.add_argument("--abi-out", metavar="FILE",
                        help="also write the decision contract's ABI (JSON) to FILE, for web3 / ethers")
    parser.add_argument("--wait", type=float, default=LIVE_WAIT_S, metavar="SECONDS",
                        help=f"--live: how long to wait for robot N's node (default: {LIVE_WAIT_S:g})")
    return parser


def _args(argv: Optional[List[str]]) -> List[str]:
    argv = list(sys.argv[1:] if argv is None else argv)
    if "--ros-args" in argv:  # `ros2 run ... --ros-args ...`: only then is rclpy needed
        from rclpy.utilities import remove_ros_args

        argv = remove_ros_args(["chain-rpc", *argv])[1:]
    return argv


def main(argv: Optional[List[str]] = None) -> int:
    args = build_parser().parse_args(_args(argv))
    given = [name for name, value in (("--run", args.run), ("--bag", args.bag), ("--live", args.live)) if value]
    if len(given) != 1 and given != ["--run", "--live"]:
        print(f"chain-rpc: give exactly one of --run RUN_DIR, --bag BAG or --live [--run RUN_DIR] (given: "
              f"{' '.join(given) or 'none'}): --live follows a running robot, the others read a finished run's bag",
              file=sys.stderr)
        return 2
    if not 0 <= args.port < 65536:
        print(f"chain-rpc: --port: invalid value {args.port}: expected 0..65535", file=sys.stderr)
        return 2
    from experiment_manager.dashboard.app import is_loopback

    if not args.diff and not is_loopback(args.host) and not args.allow_remote:
        print(f"chain-rpc: --host: {args.host[:80]!r} is not a loopback address: anyone who reaches it could "
              "read the chain; pass --allow-remote to serve it anyway", file=sys.stderr)
        return 2
    if args.live:
        if args.diff:
            print("chain-rpc: --diff compares a bag's chains: use it with --run or --bag", file=sys.stderr)
            return 2
        if not 0 < args.wait <= 3600:
            print(f"chain-rpc: --wait: invalid value {args.wait:g}: expected 0 < SECONDS <= 3600", file=sys.stderr)
            return 2
        return _serve_live(args)
    from experiment_manager.bags.io import BagError
    from experiment_manager.rpc.rebuild import RebuildError, bag_of_run, fork_report, read_run_chains, rebuild

    try:
        bag = bag_of_run(args.run) if args.run else Path(args.bag)
        run = read_run_chains(bag)
        if args.diff:
            from poi_chain.execcache import ExecutionCache

            cache = ExecutionCache()  # the robots share most blocks: execute each once
            a, b = (rebuild(run, r, exec_cache=cache) for r in args.diff)
            print(fork_report(a, b).text())
            return 0
        rebuilt = rebuild(run, args.robot)
    except (BagError, RebuildError) as exc:
        print(f"chain-rpc: {exc}", file=sys.stderr)
        return 2
    if args.abi_out:
        Path(args.abi_out).write_text(json.dumps(rebuilt.artifact.abi, indent=1) + "\n", encoding="utf-8")
    from experiment_manager.rpc.handlers import ChainMethods

    description = f"replay of run {run.run_id}, robot {args.robot}"
    table = ChainMethods(rebuilt.chain, description).table()
    return _serve(args, table, _banner(description, rebuilt.chain, rebuilt.contract_address))


def _serve_live(args) -> int:
    from experiment_manager.rpc.handlers import ChainMethods
    from experiment_manager.rpc.live import LiveChain, LiveError, locked_table

    live = LiveChain(args.robot)
    try:
        try:
            params = (live.run_parameters(Path(args.run), args.wait) if args.run
                      else live.robot_parameters(args.wait))
            live.attach(params)
        except LiveError as exc:
            print(f"chain-rpc: --live: {exc}", file=sys.stderr)
            return 2
        if args.abi_out:
            Path(args.abi_out).write_text(json.dumps(live.artifact.abi, indent=1) + "\n", encoding="utf-8")
        from poi_chain.genesis import DECISION_CONTRACT_ADDRESS

        description = f"live follower of robot {args.robot}"
        chain = live.follower.chain
        table = locked_table(ChainMethods(chain, description).table(), live.lock)
        with live.lock:
            banner = _banner(description, chain, DECISION_CONTRACT_ADDRESS)
        return _serve(args, table, banner)
    finally:
        live.close()


def _banner(description: str, chain, contract_address: bytes) -> str:
    from eth_utils import to_checksum_address

    return (f"chain-rpc: {description}: blocks 0..{chain.height}, head 0x{chain.head_hash.hex()}, "
            f"chain id {chain.chain_id}, contract {to_checksum_address(contract_address)}")


def _serve(args, table, banner: str) -> int:
    """Bind, say where, serve ``table`` until interrupted."""
    from experiment_manager.rpc.server import RpcApp, bind, make_dispatcher, serve

    app = RpcApp(make_dispatcher(table))
    try:
        sock = bind(args.host, args.port)
    except OSError as exc:
        print(f"chain-rpc: cannot listen on {args.host}:{args.port}: {exc.strerror}", file=sys.stderr)
        return 2
    host, port = sock.getsockname()[:2]
    shown = f"[{host}]" if ":" in host else host
    print(banner)
    print(f"chain-rpc: serving http://{shown}:{port}", flush=True)
    try:
        serve(app, sock)
    except KeyboardInterrupt:
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
