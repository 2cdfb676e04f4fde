"""The dashboard in a real browser: headless Chromium (Debian) driven by Selenium.

One dashboard process serves a temporary DIR on a free loopback port; sweeps are started from
its form and run as the normal ``sweep`` (real ROS runs, ``arena.pace`` slows them so they can be
watched). The page is read the way a user reads it: the queue table, the live arena, the results
table and the Plotly figures. A screenshot is saved (tmp dir, and results/dashboard-screenshot.png).
"""
from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest

from dashboard_server import free_port, wait_for

ROOT = Path(__file__).resolve().parents[2]
DOMAIN = 48  # the sweep's worker uses 49
CHROMIUM, CHROMEDRIVER = "/usr/bin/chromium", "/usr/bin/chromedriver"
SMALL_SWEEP = {"robots": "3", "approach": "classical", "rule": "dc", "max_time": "60", "repetitions": "2",
               "jobs": "1"}
WATCHABLE = "arena.pace=5"  # five times real time: a run lasts a few wall seconds


_wait = wait_for


class Dashboard:
    def __init__(self, out_dir: Path) -> None:
        self.out_dir = out_dir
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                   PYTHONUNBUFFERED="1",
                   PYTHONPATH=os.pathsep.join([str(p) for p in sorted((ROOT / "src").iterdir()) if p.is_dir()]
                                              + [os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep))
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "experiment_manager.dashboard.cli", "--out", str(out_dir), "--port", str(self.port)],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env, cwd=ROOT, start_new_session=True)
        self.token = None
        lines = []
        deadline = time.monotonic() + 60
        while self.token is None and time.monotonic() < deadline:
            line = self.proc.stdout.readline()
            if not line:
                break
            lines.append(line)
            found = re.search(r"open http://127\.0\.0\.1:\d+/\?token=(\S+)", line)
            if found:
                self.token = found.group(1)
        assert self.token, "the dashboard printed no token:\n" + "".join(lines)
        _wait(self._up, 30, "the dashboard to answer")

    def _up(self) -> bool:
        try:
            return self.get("/api/state") is not None
        except OSError:
            return False

    def get(self, path: str):
        with urllib.request.urlopen(self.url + path, timeout=10) as resp:
            return json.loads(resp.read())

    def post(self, path: str, body: dict, token=None):
        headers = {"Content-Type": "application/json"}
        if token is not None:
            headers["X-Dashboard-Token"] = token
        req = urllib.request.Request(self.url + path, data=json.dumps(body).encode(), headers=headers, method="POST")
        try:
            with urllib.request.urlopen(req, timeout=30) as resp:
                return resp.status, json.loads(resp.read())
        except urllib.error.HTTPError as exc:
            return exc.code, json.loads(exc.read())

    def stop(self) -> None:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGINT)  # uvicorn stops, then the sweep it started
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
        self.proc.stdout.close()


@pytest.fixture(scope="module")
def dashboard(tmp_path_factory):
    dash = Dashboard(tmp_path_factory.mktemp("dashboard") / "out")
    yield dash
    dash.stop()


@pytest.fixture(scope="module")
def browser():
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for arg in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--disable-gpu",
                "--window-size=1400,2600"):
        options.add_argument(arg)
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    yield driver
    driver.quit()


def _open(browser, dashboard, with_token: bool = True) -> None:
    browser.get(dashboard.url + (f"/?token={dashboard.token}" if with_token else "/"))
    _wait(lambda: browser.execute_script("return document.body.dataset.polled"), 20, "the page's first poll")


def _fill_form(browser, values: dict, set_lines: str = "") -> None:
    from selenium.webdriver.common.by import By

    for key, value in values.items():
        field = browser.find_element(By.ID, f"field-{key}")
        field.clear()
        field.send_keys(value)
    area = browser.find_element(By.ID, "field-set")
    area.clear()
    if set_lines:
        area.send_keys(set_lines)
    browser.find_element(By.ID, "start").click()


def _form_message(browser) -> str:
    from selenium.webdriver.common.by import By

    return _wait(lambda: browser.find_element(By.ID, "form-message").text, 20, "the form's answer")


def _queue(browser) -> dict:
    return browser.execute_script(
        "const o = {}; document.querySelectorAll('#queue-table tbody tr').forEach("
        "r => o[r.dataset.runId] = r.dataset.state); return o;")


def _summary(browser) -> str:
    from selenium.webdriver.common.by import By

    return browser.find_element(By.ID, "sweep-summary").text


def _click(browser, selector: str) -> bool:
    """Click the element, False if the page redrew it between finding and clicking (it polls)."""
    from selenium.common.exceptions import StaleElementReferenceException
    from selenium.webdriver.common.by import By

    try:
        browser.find_element(By.CSS_SELECTOR, selector).click()
        return True
    except StaleElementReferenceException:
        return False


def test_starting_a_sweep_needs_the_token(dashboard, browser):
    # the API: no token, a wrong token
    assert dashboard.post("/api/sweeps", {"values": SMALL_SWEEP})[0] == 403
    status, body = dashboard.post("/api/sweeps", {"values": SMALL_SWEEP}, token="not-the-token")
    assert status == 403 and "token" in body["detail"]
    for path, body in (("/api/pause", {}), ("/api/resume", {}), ("/api/cancel", {"run_id": "x"})):
        assert dashboard.post(path, body)[0] == 403, path
    # the page opened without the token: the form is refused and nothing starts
    _open(browser, dashboard, with_token=False)
    _fill_form(browser, SMALL_SWEEP)
    assert "refused" in _form_message(browser) and "token" in _form_message(browser)
    state = dashboard.get("/api/state")
    assert state["sweep"] is None and state["process"] == {"started": False}
    assert not (dashboard.out_dir / "dashboard" / "control.json").exists()


def test_hostile_requests_are_refused(dashboard):
    # a huge body, declared or not, is refused before it is read whole
    status, body = dashboard.post("/api/sweeps", {"values": {"robots": "3" * 100_000}}, token=dashboard.token)
    assert status == 413 and "request body" in body["error"]
    # another host name for our loopback address (a DNS-rebinding page) reads nothing
    req = urllib.request.Request(dashboard.url + "/api/state", headers={"Host": "attacker.example"})
    with pytest.raises(urllib.error.HTTPError) as info:
        urllib.request.urlopen(req, timeout=10)
    assert info.value.code == 400
    # downloads name only the directory's own files
    for path in ("/download/bags/..%2Fsecret.key.zip", "/download/bags/nope.zip", "/download/results.csv"):
        with pytest.raises(urllib.error.HTTPError) as info:
            urllib.request.urlopen(dashboard.url + path, timeout=10)
        assert info.value.code == 404, path
    assert dashboard.get("/api/state")["sweep"] is None


def test_a_bad_value_is_refused_with_the_key_named(dashboard, browser):
    from selenium.webdriver.common.by import By

    _open(browser, dashboard)
    _fill_form(browser, {**SMALL_SWEEP, "difficulty": "1.5"})
    message = _form_message(browser)
    assert message.startswith("refused: difficulty:"), message
    assert "invalid" in browser.find_element(By.ID, "field-difficulty").get_attribute("class")
    _open(browser, dashboard)
    _fill_form(browser, SMALL_SWEEP, "agent.no_such_key=1")
    assert "agent.no_such_key" in _form_message(browser)
    assert "invalid" in browser.find_element(By.ID, "field-set").get_attribute("class")
    assert dashboard.get("/api/state")["sweep"] is None  # nothing started


def test_a_sweep_from_the_form_is_watched_live_and_lands_in_the_results(dashboard, browser, tmp_path):
    from selenium.webdriver.common.by import By

    _open(browser, dashboard)
    _fill_form(browser, SMALL_SWEEP, WATCHABLE)
    assert _form_message(browser) == "started: 2 run(s)"
    queue = _wait(lambda: len(_queue(browser)) == 2 and _queue(browser), 30, "two runs in the queue")
    assert all(s in ("pending", "running", "done") for s in queue.values())

    # a run live: its arena with the three robots drawn, its opinion counts growing
    live = _wait(lambda: browser.execute_script(
        "for (const c of document.querySelectorAll('.live-card')) {"
        "  const a = document.getElementById(c.querySelector('.arena').id);"
        "  const o = document.getElementById(c.querySelector('.opinions').id);"
        "  if (c.dataset.state === 'running' && a.data && a.data[2].x.length === 3 && o.data[0].x.length > 2)"
        "    return {run: c.dataset.runId, tiles: a.data[0].z.length, fills: a.data[2].marker.color};"
        "} return null;"), 60, "a running run drawn live")
    assert live["tiles"] == 20 and set(live["fills"]) <= {"#ffffff", "#000000"}
    # ... until it reaches consensus
    end = _wait(lambda: browser.execute_script(
        "const c = [...document.querySelectorAll('.live-card')].find(c => c.dataset.runId === arguments[0]);"
        "return c && c.dataset.end;", live["run"]), 60, "the watched run's end")
    assert end.startswith("consensus on white at "), end

    # every run done, its row in the results table and the figures drawn from them
    _wait(lambda: _summary(browser).startswith("finished: 2/2 done"), 90, "the sweep to finish")
    rows = _wait(lambda: browser.execute_script(
        "const rows = [...document.querySelectorAll('#results-table tbody tr')];"
        "return rows.length === 2 && rows.map(r => r.dataset.runId);"), 20, "two result rows")
    assert live["run"] in rows and set(rows) == set(queue)
    headers = [th.text for th in browser.find_elements(By.CSS_SELECTOR, "#results-table thead th")]
    consensus = browser.find_elements(By.CSS_SELECTOR, "#results-table tbody tr td:nth-child(%d)"
                                      % (headers.index("correct") + 1))
    assert [td.text for td in consensus] == ["1", "1"]
    exit_p = browser.execute_script("const f = document.getElementById('fig-exit-3');"
                                    "return f && f.data.map(t => [t.name, t.x, t.y]);")
    assert exit_p == [["classical", [0.52], [1]]]
    times = browser.execute_script("return document.getElementById('fig-time-3').data[0].y.length")
    assert times == 2

    shot = tmp_path / "dashboard-screenshot.png"
    browser.find_element(By.ID, "live-section").location_once_scrolled_into_view
    assert browser.save_screenshot(str(shot)) and shot.stat().st_size > 10_000
    (ROOT / "results").mkdir(exist_ok=True)
    shutil.copy(shot, ROOT / "results" / "dashboard-screenshot.png")  # results/ is gitignored

    # another user (a second tab, no token) sees the same state
    first = _summary(browser)
    browser.switch_to.new_window("tab")
    try:
        _open(browser, dashboard, with_token=False)
        _wait(lambda: len(browser.find_elements(By.CSS_SELECTOR, "#results-table tbody tr")) == 2, 20,
              "the second tab's results")
        assert _summary(browser) == first
    finally:
        browser.close()
        browser.switch_to.window(browser.window_handles[0])

    # the downloads: results.csv with both rows
    with urllib.request.urlopen(dashboard.url + "/download/results.csv", timeout=10) as resp:
        lines = resp.read().decode().splitlines()
    assert lines[0].startswith("run_id,") and sorted(line.split(",")[0] for line in lines[1:]) == sorted(rows)


def test_pause_resume_and_cancel_a_queued_run(dashboard, browser):
    from selenium.webdriver.common.by import By

    _open(browser, dashboard)
    _fill_form(browser, {**SMALL_SWEEP, "repetitions": "3", "seed": "7"}, WATCHABLE)
    assert _form_message(browser) == "started: 3 run(s)"
    _wait(lambda: "running" in _queue(browser).values(), 60, "the first run to start")
    browser.find_element(By.ID, "pause").click()  # while the first run runs (it lasts seconds)
    _wait(lambda: _summary(browser).startswith("paused:") and " 0 running" in _summary(browser), 60,
          "the sweep to pause after its running run")
    queue = _queue(browser)
    assert sorted(queue.values()) == ["done", "pending", "pending"], queue
    last = sorted(queue)[-1]
    assert last.split("-")[-2] == "r02"
    _wait(lambda: _click(browser, f"#queue-table tr[data-run-id='{last}'] button.cancel"), 20, "the cancel button")
    _wait(lambda: _queue(browser).get(last) == "cancelled", 20, "the cancelled run")
    # the sweep wrote the cancel while paused: it had polled its control file and started nothing
    assert sorted(_queue(browser).values()) == ["cancelled", "done", "pending"]
    waiting = next(run_id for run_id, state in _queue(browser).items() if state == "pending")
    resumed_at = time.time()
    browser.find_element(By.ID, "resume").click()
    _wait(lambda: _summary(browser).startswith("finished: 2/3 done"), 90, "the sweep to finish")
    assert sorted(_queue(browser).values()) == ["cancelled", "done", "done"]
    # ... and the run that waited started only once resumed (the sweep's clock is this machine's)
    started = {r["run_id"]: r["started_at"] for r in dashboard.get("/api/state")["sweep"]["runs"]}
    assert started[waiting] >= resumed_at - 0.01, (started[waiting], resumed_at)
    ran = {r["run_id"] for r in dashboard.get("/api/results")["rows"]}
    assert last not in ran and len(ran) == 4  # the earlier sweep's two rows and these two
    # a cancelled (not queued) run cannot be cancelled again
    assert dashboard.post("/api/cancel", {"run_id": last}, token=dashboard.token)[0] == 404
