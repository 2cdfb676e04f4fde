"""``ros2 run experiment_manager dashboard [--out DIR] [--port 8080] [--host 127.0.0.1 [--allow-remote]]``."""
from __future__ import annotations

import argparse
import secrets
import sys
from pathlib import Path
from typing import List, Optional

from experiment_manager.spec.keys import DEFAULTS


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ros2 run experiment_manager dashboard",
        description="Serve the sweep dashboard: queue, live runs, results and figures of DIR in a browser.")
    parser.add_argument("--out", metavar="DIR", default=DEFAULTS["out"],
                        help=f"results directory to show and to start sweeps in (default: {DEFAULTS['out']})")
    parser.add_argument("--port", type=int, default=8080, help="TCP port (default: 8080)")
    parser.add_argument("--host", default="127.0.0.1",
                        help="address to bind (default: 127.0.0.1, this machine only); another address "
                             "needs --allow-remote")
    parser.add_argument("--allow-remote", action="store_true",
                        help="serve on a --host that is not a loopback address; every read then needs the "
                             "token too (the page sends it)")
    return parser


def main(argv: Optional[List[str]] = None) -> int:
    from rclpy.utilities import remove_ros_args

    argv = remove_ros_args(sys.argv if argv is None else ["dashboard", *argv])[1:]
    args = build_parser().parse_args(argv)
    if not 0 < args.port < 65536:
        print(f"dashboard: --port: invalid value {args.port}: expected 1..65535", file=sys.stderr)
        return 2
    # fastapi and uvicorn: loaded only when the server starts (not for --help or a refused flag)
    from experiment_manager.dashboard.app import RemoteNotAllowed, create_app
    from experiment_manager.dashboard.server import server_config

    out_dir = Path(args.out).resolve()
    token = secrets.token_urlsafe(18)
    try:
        app = create_app(out_dir, token, host=args.host, allow_remote=args.allow_remote)
    except RemoteNotAllowed as exc:
        print(f"dashboard: {exc}", file=sys.stderr)
        return 2
    out_dir.mkdir(parents=True, exist_ok=True)
    import uvicorn

    shown = f"[{args.host}]" if ":" in args.host else args.host
    print(f"dashboard: results directory {out_dir}")
    print(f"dashboard: token (needed to start, pause, resume and cancel): {token}")
    print(f"dashboard: open http://{shown}:{args.port}/?token={token}", flush=True)
    try:
        uvicorn.Server(server_config(app, args.host, args.port)).run()
    finally:
        app.state.launcher.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
