"""``ros2 run experiment_manager dashboard [--out DIR] [--port 8080] [--host 127.0.0.1]``."""
from __future__ import annotations

import argparse
import secrets
import sys
from pathlib import Path
from typing import List, Optional

from experiment_manager.sweep_config import DEFAULTS


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ros2 run experiment_manager dashboard",
        description="Serve the sweep dashboard: queue, live runs, results and figures of DIR in a browser.")
    parser.add_argument("--out", metavar="DIR", default=DEFAULTS["out"],
                        help=f"results directory to show and to start sweeps in (default: {DEFAULTS['out']})")
    parser.add_argument("--port", type=int, default=8080, help="TCP port (default: 8080)")
    parser.add_argument("--host", default="127.0.0.1",
                        help="address to bind (default: 127.0.0.1, this machine only)")
    return parser


def main(argv: Optional[List[str]] = None) -> int:
    from rclpy.utilities import remove_ros_args

    argv = remove_ros_args(sys.argv if argv is None else ["dashboard", *argv])[1:]
    args = build_parser().parse_args(argv)
    if not 0 < args.port < 65536:
        print(f"dashboard: --port: invalid value {args.port}: expected 1..65535", file=sys.stderr)
        return 2
    out_dir = Path(args.out).resolve()
    out_dir.mkdir(parents=True, exist_ok=True)
    import uvicorn

    from experiment_manager.dashboard.app import create_app

    token = secrets.token_urlsafe(18)
    app = create_app(out_dir, token, host=args.host)
    shown = f"[{args.host}]" if ":" in args.host else args.host
    print(f"dashboard: results directory {out_dir}")
    print(f"dashboard: token (needed to start, pause, resume and cancel): {token}")
    print(f"dashboard: open http://{shown}:{args.port}/?token={token}", flush=True)
    try:
        uvicorn.run(app, host=args.host, port=args.port, log_level="warning")
    finally:
        app.state.launcher.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
