"""What the page shows, as JSON: the queue, the live runs, the results and their figures.

Rows come from the results store through ``report.load_results_dir`` and the figures' numbers from
``stats.summarize`` with the report's own choice of settings (``report._base_summaries``), so the
dashboard and ``report`` cannot disagree; only the drawing differs (Plotly in the browser instead
of matplotlib PNGs). No web framework here.
"""
from __future__ import annotations

import io
import json
import os
import re
import threading
import zipfile
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence

from experiment_manager.dashboard.files import FeedFileError, read_json
from experiment_manager.dashboard.live_feed import live_path
from experiment_manager.dashboard.live_state import describe_end
from experiment_manager.dashboard.status import read_status
from experiment_manager.results import CSV_NAME, RESULT_COLUMNS, SQLITE_NAME

RUN_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,200}$")
BAGS_DIR = "bags"
MAX_ZIP_BYTES = 2 * 1024 ** 3  # a bag folder larger than this is not zipped on request


class UnknownRunError(LookupError):
    """No such run (or no such artefact of it) in the results directory."""


def results_version(out_dir: Path) -> str:
    """Changes whenever a row lands (size and mtime of the store's files)."""
    parts = []
    for name in (SQLITE_NAME, CSV_NAME):
        try:
            st = (Path(out_dir) / name).stat()
            parts.append(f"{st.st_size}.{st.st_mtime_ns}")
        except FileNotFoundError:
            parts.append("-")
    return ":".join(parts)


def sweep_state(out_dir: Path) -> Dict[str, Any]:
    """The queue and the live runs: what every user's page polls."""
    try:
        status = read_status(out_dir)
        error = None
    except FeedFileError as exc:
        status, error = None, str(exc)
    live: List[Dict[str, Any]] = []
    if status is not None:
        runs = status["runs"]
        shown = [r for r in runs if r.get("state") == "running"]
        ended = sorted((r for r in runs if r.get("state") in ("done", "failed") and r.get("ended_at")),
                       key=lambda r: r["ended_at"])
        shown += ended[-1:]  # the last run to finish, so its end stays visible
        for run in shown:
            run_id = str(run.get("run_id"))
            if not RUN_ID.match(run_id):
                continue
            try:
                doc = read_json(live_path(out_dir, run_id))
            except FeedFileError:
                doc = None
            if isinstance(doc, dict):
                doc["state"] = run.get("state")
                doc["end_text"] = describe_end(doc.get("end"))
                live.append(doc)
    return {"sweep": status, "status_error": error, "live": live, "results_version": results_version(out_dir)}


def _colours() -> Dict[str, str]:
    from matplotlib.colors import to_hex

    from experiment_manager.report import _COLOURS

    return {k: to_hex(v) for k, v in _COLOURS.items()}


def results_view(out_dir: Path) -> Dict[str, Any]:
    """Rows, the exit-probability and consensus-time figures (Plotly JSON), and which runs have a bag."""
    from experiment_manager.report import ReportError, load_results_dir
    from experiment_manager.stats import summarize

    try:
        rows, _ = load_results_dir(out_dir)
    except ReportError:
        rows = []
    summaries = summarize(rows)
    bags = set(_bag_runs(out_dir))
    for row in rows:
        row["has_bag"] = row.get("run_id") in bags
    figures = []
    for n in sorted({s.robots for s in summaries}):
        figures.append({"robots": n, "exit_probability": exit_probability_figure(summaries, n),
                        "consensus_time": consensus_time_figure(summaries, n)})
    return {"columns": list(RESULT_COLUMNS), "rows": rows, "figures": figures,
            "version": results_version(out_dir), "has_csv": (Path(out_dir) / CSV_NAME).exists()}


def _base(summaries: Sequence[Any], robots: int):
    from experiment_manager.report import _base_summaries, _ordered
    from experiment_manager.sweep_config import APPROACHES, RULES

    base = _base_summaries(summaries, robots)
    return base, _ordered({s.rule for s in base}, RULES), _ordered({s.approach for s in base}, APPROACHES)


def exit_probability_figure(summaries: Sequence[Any], robots: int) -> Dict[str, Any]:
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    base, rules, approaches = _base(summaries, robots)
    colours = _colours()
    fig = make_subplots(rows=1, cols=max(1, len(rules)), shared_yaxes=True,
                        subplot_titles=[r.upper() for r in rules])
    for col, rule in enumerate(rules, start=1):
        for approach in approaches:
            pts = sorted((s for s in base if s.rule == rule and s.approach == approach), key=lambda s: s.difficulty)
            if not pts:
                continue
            fig.add_trace(go.Scatter(
                x=[s.difficulty for s in pts], y=[s.exit_probability for s in pts], mode="lines+markers",
                name=approach, legendgroup=approach, showlegend=col == 1,
                line={"color": colours.get(approach)},
                error_y={"type": "data", "symmetric": False,
                         "array": [s.ci_high - s.exit_probability for s in pts],
                         "arrayminus": [s.exit_probability - s.ci_low for s in pts]},
                customdata=[[s.successes, s.runs] for s in pts],
                hovertemplate="d=%{x}<br>P=%{y:.2f} (%{customdata[0]}/%{customdata[1]})"), row=1, col=col)
        fig.update_xaxes(title_text="difficulty (black / white tiles)", range=[0, 1], row=1, col=col)
    fig.update_yaxes(range=[-0.03, 1.05], row=1, col=1, title_text="exit probability (95 % Wilson CI)")
    fig.update_layout(title=f"Exit probability, {robots} robots", height=340, margin={"t": 60, "b": 40})
    return json.loads(fig.to_json())  # plain JSON types (no numpy arrays) for the API


def consensus_time_figure(summaries: Sequence[Any], robots: int) -> Dict[str, Any]:
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    base, rules, approaches = _base(summaries, robots)
    colours = _colours()
    fig = make_subplots(rows=max(1, len(rules)), cols=1, shared_xaxes=True,
                        subplot_titles=[r.upper() for r in rules])
    for row, rule in enumerate(rules, start=1):
        for approach in approaches:
            xs: List[str] = []
            ys: List[float] = []
            for s in sorted((s for s in base if s.rule == rule and s.approach == approach), key=lambda s: s.difficulty):
                xs += [f"{s.difficulty:g}"] * len(s.times_s)
                ys += list(s.times_s)
            if ys:
                fig.add_trace(go.Box(x=xs, y=ys, name=approach, legendgroup=approach, showlegend=row == 1,
                                     marker={"color": colours.get(approach)}), row=row, col=1)
        fig.update_yaxes(title_text="time to correct consensus (s)", row=row, col=1)
    fig.update_layout(title=f"Consensus time, {robots} robots", boxmode="group",
                      height=220 * max(1, len(rules)) + 80, margin={"t": 60, "b": 40})
    fig.update_xaxes(title_text="difficulty (black / white tiles)", type="category", row=max(1, len(rules)), col=1)
    return json.loads(fig.to_json())  # plain JSON types (no numpy arrays) for the API


# --------------------------------------------------------------------------------------------
# Downloads
# --------------------------------------------------------------------------------------------
def _bag_runs(out_dir: Path) -> List[str]:
    try:
        names = os.listdir(Path(out_dir) / BAGS_DIR)
    except OSError:
        return []
    return sorted(n for n in names if RUN_ID.match(n) and (Path(out_dir) / BAGS_DIR / n).is_dir())


def bag_folder(out_dir: Path, run_id: str) -> Path:
    """The bag folder of ``run_id``; UnknownRunError unless it is one of DIR/bags' own entries."""
    if not isinstance(run_id, str) or not RUN_ID.match(run_id) or run_id not in _bag_runs(out_dir):
        raise UnknownRunError(f"run_id: no bag for {run_id[:80]!r} in {Path(out_dir) / BAGS_DIR}")
    return Path(out_dir) / BAGS_DIR / run_id


def zip_folder(folder: Path, arcroot: str, sink: Any) -> None:
    """Every regular file under ``folder`` (no symlinks followed) into a zip written to ``sink``."""
    total = 0
    with zipfile.ZipFile(sink, "w", compression=zipfile.ZIP_STORED) as zf:
        for root, dirs, files in os.walk(folder, followlinks=False):
            dirs.sort()
            for name in sorted(files):
                path = Path(root) / name
                if path.is_symlink() or not path.is_file():
                    continue
                total += path.stat().st_size
                if total > MAX_ZIP_BYTES:
                    raise UnknownRunError(f"{folder}: more than {MAX_ZIP_BYTES} bytes, fetch it from the disk")
                zf.write(path, f"{arcroot}/{path.relative_to(folder)}")


_report_lock = threading.Lock()


def report_zip(out_dir: Path) -> bytes:
    """``report`` run on DIR (its report.md and figures, in DIR/report), zipped."""
    from experiment_manager.report import generate_report

    with _report_lock:  # two users asking at once get one report each, not a half-written one
        result = generate_report(out_dir)
        buf = io.BytesIO()
        zip_folder(Path(result.out_dir), "report", buf)
    return buf.getvalue()
