"""The dashboard's web application (FastAPI): one page, a JSON API it polls, downloads.

Every user polls the same files (``views``), so all see one state. Reading needs nothing; starting
a sweep, pausing, resuming and cancelling a queued run need the token printed at start-up, sent as
the ``X-Dashboard-Token`` header (a header, not a cookie: another site's page cannot send it).
"""
from __future__ import annotations

import hmac
import os
import tempfile
from pathlib import Path
from typing import Any, Dict

from fastapi import Body, Depends, FastAPI, Header, HTTPException
from fastapi.responses import FileResponse, JSONResponse, Response, StreamingResponse
from fastapi.staticfiles import StaticFiles

from experiment_manager.dashboard import views
from experiment_manager.dashboard.status import read_status
from experiment_manager.dashboard.sweeps import SweepBusyError, SweepFormError, SweepLauncher, form_fields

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


def create_app(out_dir: "os.PathLike[str] | str", token: str, launcher: SweepLauncher = None,
               host: str = "127.0.0.1") -> FastAPI:
    from starlette.middleware.trustedhost import TrustedHostMiddleware

    out_dir = Path(out_dir).resolve()
    launcher = launcher or SweepLauncher(out_dir)
    app = FastAPI(title="PoI Swarm dashboard", docs_url=None, redoc_url=None, openapi_url=None)
    if host in LOOPBACK_NAMES:  # bound to this machine: another name is a DNS-rebinding page
        app.add_middleware(TrustedHostMiddleware, allowed_hosts=["127.0.0.1", "localhost", "[::1]"])
    app.add_middleware(LimitBody)
    results_cache: Dict[str, Any] = {}
    app.state.launcher = launcher
    app.state.out_dir = out_dir

    def require_token(x_dashboard_token: str = Header(default="")) -> None:
        if not hmac.compare_digest(x_dashboard_token.encode("utf-8", "replace"), token.encode()):
            raise HTTPException(status_code=403, detail=f"missing or wrong token: the {TOKEN_HEADER} header must "
                                                        "hold the token the dashboard printed at start-up")

    @app.get("/", include_in_schema=False)
    def index() -> FileResponse:
        return FileResponse(STATIC_DIR / "index.html", media_type="text/html")

    @app.get("/vendor/plotly.min.js", include_in_schema=False)
    def plotly_js() -> FileResponse:
        return FileResponse(plotly_js_path(), media_type="application/javascript")

    app.mount("/static", StaticFiles(directory=STATIC_DIR), name="static")

    @app.get("/api/form")
    def form() -> Dict[str, Any]:
        return {"fields": form_fields(), "out": str(out_dir)}

    @app.get("/api/state")
    def state() -> Dict[str, Any]:
        data = views.sweep_state(out_dir)
        data["out"] = str(out_dir)
        data["process"] = launcher.process_info()
        return data

    @app.get("/api/results")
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
        run_id = body.get("run_id")
        status = read_status(out_dir)
        pending = {r.get("run_id") for r in (status or {}).get("runs", []) if r.get("state") == "pending"}
        if not isinstance(run_id, str) or run_id not in pending:
            return JSONResponse({"error": f"run_id: {str(run_id)[:80]!r} is not a queued run of the sweep",
                                 "key": "run_id"}, status_code=404)
        launcher.control.cancel(run_id)
        return JSONResponse({"cancelled": run_id})

    @app.get("/download/results.csv")
    def results_csv() -> FileResponse:
        path = out_dir / "results.csv"
        if not path.is_file():
            raise HTTPException(status_code=404, detail=f"no results.csv in {out_dir} yet")
        return FileResponse(path, media_type="text/csv", filename="results.csv")

    @app.get("/download/report.zip")
    def report() -> Response:
        from experiment_manager.report import ReportError

        try:
            data = views.report_zip(out_dir)
        except ReportError as exc:
            raise HTTPException(status_code=404, detail=str(exc)) from None
        return Response(data, media_type="application/zip",
                        headers={"Content-Disposition": 'attachment; filename="report.zip"'})

    @app.get("/download/bags/{run_id}.zip")
    def bag(run_id: str) -> StreamingResponse:
        try:
            folder = views.bag_folder(out_dir, run_id)
            tmp = tempfile.TemporaryFile()
            views.zip_folder(folder, run_id, tmp)
        except views.UnknownRunError as exc:
            raise HTTPException(status_code=404, detail=str(exc)) from None
        tmp.seek(0)

        def chunks():
            with tmp:
                while block := tmp.read(1 << 20):
                    yield block

        return StreamingResponse(chunks(), media_type="application/zip",
                                 headers={"Content-Disposition": f'attachment; filename="{run_id}.zip"'})

    return app
