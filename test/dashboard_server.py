"""A real dashboard (its FastAPI app under the project's uvicorn configuration) on a free loopback
port, served from a thread of the test process, and a small urllib client for it."""
from __future__ import annotations

import json
import socket
import threading
import time
import urllib.error
import urllib.request
from pathlib import Path
from typing import Any, Dict, Optional, Tuple

TOKEN = "test-token-0123456789"


def wait_for(predicate, timeout: float, what: str, interval: float = 0.2):
    """``predicate()``'s first true value, polled until ``timeout`` seconds (then AssertionError)."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what}")
        time.sleep(interval)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Served:
    """``create_app(out_dir, TOKEN, **kw)`` served by uvicorn on 127.0.0.1 until ``stop()``."""

    def __init__(self, out_dir: Path, host: str = "127.0.0.1", **kw: Any) -> None:
        import uvicorn

        from experiment_manager.dashboard.app import create_app
        from experiment_manager.dashboard.server import server_config

        self.out_dir = Path(out_dir)
        self.app = create_app(out_dir, TOKEN, host=host, **kw)
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.server = uvicorn.Server(server_config(self.app, "127.0.0.1", self.port))
        self.thread = threading.Thread(target=self.server.run, daemon=True)
        self.thread.start()
        deadline = time.monotonic() + 30
        while not self.server.started:
            if time.monotonic() > deadline or not self.thread.is_alive():
                raise AssertionError("the dashboard server did not start")
            time.sleep(0.02)

    def request(self, method: str, path: str, body: Any = None, token: Optional[str] = None,
                headers: Optional[Dict[str, str]] = None) -> Tuple[int, bytes, Dict[str, str]]:
        hdrs = dict(headers or {})
        data = None
        if body is not None:
            data = json.dumps(body).encode()
            hdrs["Content-Type"] = "application/json"
        if token is not None:
            hdrs["X-Dashboard-Token"] = token
        req = urllib.request.Request(self.url + path, data=data, headers=hdrs, method=method)
        try:
            with urllib.request.urlopen(req, timeout=120) as resp:
                return resp.status, resp.read(), dict(resp.headers)
        except urllib.error.HTTPError as exc:
            return exc.code, exc.read(), dict(exc.headers)

    def get_json(self, path: str, token: Optional[str] = None) -> Tuple[int, Any]:
        status, raw, _ = self.request("GET", path, token=token)
        return status, json.loads(raw)

    def post_json(self, path: str, body: Any = None, token: Optional[str] = TOKEN) -> Tuple[int, Any, int]:
        status, raw, _ = self.request("POST", path, body if body is not None else {}, token=token)
        return status, json.loads(raw), len(raw)

    def stop(self) -> None:
        self.server.should_exit = True
        self.thread.join(timeout=30)
        self.app.state.launcher.stop()


def store_rows(out_dir: Path, n: int = 2) -> None:
    """``n`` result rows of a small dc sweep in ``out_dir``'s results store (what a dashboard serves)."""
    from experiment_manager.results.store import ResultStore, row_from_run
    from experiment_manager.run.outcome import RunOutcome, outcome_columns
    from experiment_manager.spec.grid import expand_grid
    from experiment_manager.spec.load import load_sweep

    runs = expand_grid(load_sweep(None, {"robots": 3, "rule": "dc", "max_time": 60, "repetitions": n,
                                         "out": str(out_dir)}))
    with ResultStore(out_dir) as store:
        for i, run in enumerate(runs):
            outcome = RunOutcome(end_tick=200 + i, time_s=20.0 + i, consensus=True, opinion=0, reason="consensus",
                                 final_white=3, final_black=0, wall_s=2.0)
            store.append(row_from_run(run, **outcome_columns(outcome)))
