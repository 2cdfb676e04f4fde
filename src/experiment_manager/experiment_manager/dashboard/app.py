"""The dashboard's web application (FastAPI): one page, a JSON API it polls, downloads.

Every user polls the same files (``views``), so all see one state. On a loopback address reading
needs nothing; starting a sweep, pausing, resuming, cancelling a run and building the report need
the token printed at start-up, sent as the ``X-Dashboard-Token`` header (a header, not a cookie:
another site's page cannot send it). Bound to another address (``allow_remote``) every read needs
the token too. GET requests change nothing: the report is built by ``POST /api/report`` and
``GET /download/report.zip`` serves the last one built.
"""
from __future__ import annotations

import hmac
import os
import tempfile
from pathlib import Path
from typing import Any, Dict

from fastapi import Body, Depends, FastAPI, Header, HTTPException
from fastapi.responses import FileResponse, JSONResponse, StreamingResponse
from fastapi.staticfiles import StaticFiles

from experiment_manager.dashboard import views
from experiment_manager.dashboard.safe_files import file_chunks
from experiment_manager.dashboard.sweeps import SweepBusyError, SweepFormError, SweepLauncher, form_fields
from experiment_manager.sweep.status import read_status

STATIC_DIR = Path(__file__).parent / "static"
TOKEN_HEADER = "X-Dashboard-Token"
MAX_BODY_FIELDS = 64
MAX_BODY_BYTES = 64 * 1024  # a form is a few hundred bytes; more is refused before it is read whole
LOOPBACK_NAMES = ("127.0.0.1", "localhost", "::1", "[::1]")


class BodyTooLarge(Exception):
    """A request body above MAX_BODY_BYTES."""


class LimitBody:
    """ASGI middleware: 413 for a body above ``limit`` bytes, declared or streamed (nothing is kept)."""

    def __init__(self, app: Any, limit: int = MAX_BODY_BYTES) -> None:
        self.app = app
        self.limit = limit

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        declared = dict(scope.get("headers") or []).get(b"content-length", b"0")
        if not declared.isdigit() or int(declared) > self.limit:
            return await JSONResponse({"error": f"request body: more than {self.limit} bytes"}, 413)(
                scope, receive, send)
        seen = 0

        async def limited_receive() -> Any:
            nonlocal seen
            message = await receive()
            seen += len(message.get("body", b""))
            if seen > self.limit:
                raise BodyTooLarge()
            return message

        try:
            await self.app(scope, limited_receive, send)
        except BodyTooLarge:
            await JSONResponse({"error": f"request body: more than {self.limit} bytes"}, 413)(scope, receive, send)


def plotly_js_path() -> Path:
    """plotly.min.js as the ``plotly`` package ships it (served from here: no CDN)."""
    import plotly

    return Path(plotly.__file__).parent / "package_data" / "plotly.min.js"


class RemoteNotAllowed(ValueError):
    """A non-loopback address without ``allow_remote``."""


def is_loopback(host: str) -> bool:
    import ipaddress

    if host in LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def _stream(fd: int, media_type: str, filename: str) -> StreamingResponse:
    return StreamingResponse(file_chunks(fd), media_type=media_type,
                             headers={"Content-Disposition": f'attachment; filename="{filename}"'})


def create_app(out_dir: "os.PathLike[str] | str", token: str, launcher: SweepLauncher = None,
               host: str = "127.0.0.1", allow_remote: bool = False) -> FastAPI:
    from starlette.middleware.trustedhost import TrustedHostMiddleware

    local = is_loopback(host)
    if not local and not allow_remote:
        raise RemoteNotAllowed(f"--host: {host[:80]!r} is not a loopback address: anyone who reaches it could "
                               "read the results; pass --allow-remote to serve it (every read then needs the token)")
    out_dir = Path(out_dir).resolve()
    launcher = launcher or SweepLauncher(out_dir)
    app = FastAPI(title="PoI Swarm dashboard", docs_url=None, redoc_url=None, openapi_url=None)
    if local:  # bound to this machine: another name is a DNS-rebinding page
        app.add_middleware(TrustedHostMiddleware, allowed_hosts=["127.0.0.1", "localhost", "[::1]"])
    app.add_middleware(LimitBody)
    results_cache: Dict[str, Any] = {}
    app.state.launcher = launcher
    app.state.out_dir = out_dir

    def require_token(x_dashboard_token: str = Header(default="")) -> None:
        if not hmac.compare_digest(x_dashboard_token.encode("utf-8", "replace"), token.encode()):
            raise HTTPException(status_code=403, detail=f"missing or wrong token: the {TOKEN_HEADER} header must "
                                                        "hold the token the dashboard printed at start-up")

    def read_access(x_dashboard_token: str = Header(default="")) -> None:
        if not local:  # served beyond this machine: reading the results needs the token too
            require_token(x_dashboard_token)

    reads = [Depends(read_access)]

    @app.get("/", include_in_schema=False)
    def index() -> FileResponse:
        return FileResponse(STATIC_DIR / "index.html", media_type="text/html")

    @app.get("/vendor/plotly.min.js", include_in_schema=False)
    def plotly_js() -> FileResponse:
        return FileResponse(plotly_js_path(), media_type="application/javascript")

    app.mount("/static", StaticFiles(directory=STATIC_DIR), name="static")

    @app.get("/api/form", dependencies=reads)
    def form() -> Dict[str, Any]:
        return {"fields": form_fields(), "out": str(out_dir)}

    @app.get("/api/state", dependencies=reads)
    def state() -> Dict[str, Any]:
        data = views.sweep_state(out_dir)
        data["out"] = str(out_dir)
        data["process"] = launcher.process_info()
        return data

    @app.get("/api/results", dependencies=reads)
    def results() -> Dict[str, Any]:
        version = views.results_version(out_dir)
        if results_cache.get("version") != version:  # many pages, one computation per new row
            view = views.results_view(out_dir)
            results_cache.clear()
            results_cache.update(view, version=version)
        return dict(results_cache)

    @app.post("/api/sweeps", dependencies=[Depends(require_token)])
    def start_sweep(body: Dict[str, Any] = Body(...)) -> JSONResponse:
        values = body.get("values", {})
        if not isinstance(values, dict) or len(values) > MAX_BODY_FIELDS:
            return JSONResponse({"error": "values: expected a mapping of sweep keys", "key": "values"}, 400)
        try:
            run_ids = launcher.start(values, body.get("set", "") or "")
        except SweepFormError as exc:
            return JSONResponse({"error": str(exc), "key": exc.key}, status_code=400)
        except SweepBusyError as exc:
            return JSONResponse({"error": str(exc), "key": None}, status_code=409)
        return JSONResponse({"runs": len(run_ids), "run_ids": run_ids})

    @app.post("/api/pause", dependencies=[Depends(require_token)])
    def pause() -> Dict[str, Any]:
        launcher.control.set_paused(True)
        return {"paused": True}

    @app.post("/api/resume", dependencies=[Depends(require_token)])
    def resume() -> Dict[str, Any]:
        launcher.control.set_paused(False)
        return {"paused": False}

    @app.post("/api/cancel", dependencies=[Depends(require_token)])
    def cancel(body: Dict[str, Any] = Body(...)) -> JSONResponse:
        """A queued run is dropped from the queue, a running one stopped (its nodes killed)."""
        run_id = body.get("run_id") if isinstance(body, dict) else None
        try:
            status = read_status(out_dir)
        except ValueError:
            status = None
        runs = (status or {}).get("runs", [])
        live = {r.get("run_id") for r in runs if isinstance(r, dict) and r.get("state") in ("pending", "running")}
        if not isinstance(run_id, str) or run_id not in live:
            return JSONResponse({"error": f"run_id: {str(run_id)[:80]!r} is not a queued or running run of the sweep",
                                 "key": "run_id"}, status_code=404)
        launcher.control.cancel(run_id)
        return JSONResponse({"cancelled": run_id})

    @app.post("/api/report", dependencies=[Depends(require_token)])
    def build_report() -> JSONResponse:
        # matplotlib: loaded only when a report or a figure is made
        from experiment_manager.report.generate import ReportError

        try:
            path = views.build_report_zip(out_dir)
        except (ReportError, views.UnknownRunError) as exc:
            return JSONResponse({"error": str(exc)[:500], "key": None}, status_code=404)
        return JSONResponse({"report": "/download/report.zip", "bytes": path.stat().st_size})

    def serve_file(opener: Any, media_type: str, filename: str) -> StreamingResponse:
        try:
            return _stream(opener(out_dir), media_type, filename)
        except views.UnknownRunError as exc:
            raise HTTPException(status_code=404, detail=str(exc)) from None

    @app.get("/download/results.csv", dependencies=reads)
    def results_csv() -> StreamingResponse:
        return serve_file(views.open_results_csv, "text/csv", "results.csv")

    @app.get("/download/report.zip", dependencies=reads)
    def report() -> StreamingResponse:
        return serve_file(views.open_report_zip, "application/zip", "report.zip")

    @app.get("/download/bags/{run_id}.zip", dependencies=reads)
    def bag(run_id: str) -> StreamingResponse:
        tmp = tempfile.TemporaryFile()
        try:
            views.zip_bag(out_dir, run_id, tmp)
        except views.UnknownRunError as exc:
            tmp.close()
            raise HTTPException(status_code=404, detail=str(exc)) from None
        tmp.seek(0)

        def chunks():
            with tmp:
                while block := tmp.read(1 << 20):
                    yield block

        return StreamingResponse(chunks(), media_type="application/zip",
                                 headers={"Content-Disposition": f'attachment; filename="{run_id}.zip"'})

    return app
