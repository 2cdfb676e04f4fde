"""The dashboard draws a white robot white and a black robot black.

The truth is the interface, not the dashboard's own tables: the values of GroundColour.WHITE
and GroundColour.BLACK as msg/msg/GroundColour.msg defines them, fed to the live state the
dashboard serves (``LiveRunState``), and a luminance threshold on the colour the page's own
JavaScript (``arenaFigure`` of static/dashboard.js, run in headless Chromium) gives each robot
marker and floor tile.
"""
from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

from colour_truth import ground_colour_constants, luminance as _luminance
from experiment_manager.live.state import LiveRunState

ROOT = Path(__file__).resolve().parents[2]
DASHBOARD_JS = ROOT / "src" / "experiment_manager" / "experiment_manager" / "dashboard" / "static" / "dashboard.js"
CHROMIUM, CHROMEDRIVER = "/usr/bin/chromium", "/usr/bin/chromedriver"


def rgb(css: str) -> tuple:
    """(r, g, b) in 0..1 of a CSS colour #rgb, #rrggbb or rgb(r, g, b)."""
    css = css.strip().lower()
    if re.fullmatch(r"#[0-9a-f]{3}", css):
        return tuple(int(c * 2, 16) / 255 for c in css[1:])
    if re.fullmatch(r"#[0-9a-f]{6}", css):
        return tuple(int(css[i:i + 2], 16) / 255 for i in (1, 3, 5))
    m = re.fullmatch(r"rgba?\(\s*(\d+)\s*,\s*(\d+)\s*,\s*(\d+)\s*(,\s*[\d.]+\s*)?\)", css)
    assert m, f"not a CSS colour: {css!r}"
    return tuple(int(m.group(i)) / 255 for i in (1, 2, 3))


def luminance(colour: tuple) -> float:
    return _luminance(*colour)


def heatmap_colour(trace: dict, z: float) -> tuple:
    """The colour Plotly gives ``z`` on the trace's colour scale (linear between its stops)."""
    t = min(1.0, max(0.0, (z - trace["zmin"]) / (trace["zmax"] - trace["zmin"])))
    stops = [(float(p), rgb(c)) for p, c in trace["colorscale"]]
    for (p0, c0), (p1, c1) in zip(stops, stops[1:]):
        if p0 <= t <= p1:
            f = 0.0 if p1 == p0 else (t - p0) / (p1 - p0)
            return tuple(a + f * (b - a) for a, b in zip(c0, c1))
    raise AssertionError(f"{t} outside the colour scale {trace['colorscale']}")


@pytest.fixture(scope="module")
def browser():
    if not (os.path.exists(CHROMIUM) and os.path.exists(CHROMEDRIVER)):
        pytest.fail(f"{CHROMIUM} and {CHROMEDRIVER} are installed by tools/setup.sh")
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for arg in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--disable-gpu"):
        options.add_argument(arg)
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    yield driver
    driver.quit()


def arena_figure(browser, doc: dict) -> dict:
    """``arenaFigure(doc)`` of the page's script, evaluated by Chromium."""
    browser.get("about:blank")
    return browser.execute_script(DASHBOARD_JS.read_text() + "\nreturn arenaFigure(arguments[0]);", doc)


@pytest.fixture(scope="module")
def figure(browser):
    """Robot 0 on GroundColour.WHITE, robot 1 on BLACK, as the dashboard's live state serves
    them; the floor one white and one black tile."""
    c = ground_colour_constants()
    live = LiveRunState("r1", [0, 1], with_chain=False, tiles=[[c["WHITE"], c["BLACK"]]],
                        arena_size_m=1.0, max_time_s=60)
    live.on_poses(10, [0, 1], [0.25, 0.75], [0.5, 0.5], [0.0, 1.0])
    for rid, name in ((0, "WHITE"), (1, "BLACK")):
        live.on_state(rid, 10, c[name], 0.5, 1, False)
    return arena_figure(browser, live.to_dict())


def test_a_white_robot_is_drawn_white_and_a_black_robot_black(figure):
    (markers,) = [t for t in figure["data"] if t.get("mode") == "markers+text"]
    white, black = (rgb(c) for c in markers["marker"]["color"])  # robots 0 and 1, in id order
    assert markers["customdata"][0][0] == 0 and markers["customdata"][1][0] == 1
    assert luminance(white) > 0.8, white
    assert luminance(black) < 0.2, black


def test_a_white_tile_is_drawn_lighter_than_a_black_one(figure):
    (heatmap,) = [t for t in figure["data"] if t["type"] == "heatmap"]
    c = ground_colour_constants()
    (row,) = heatmap["z"]
    white, black = (heatmap_colour(heatmap, z) for z in row)
    assert row == [c["WHITE"], c["BLACK"]]
    assert luminance(white) > luminance(black) + 0.1, (white, black)
    assert luminance(white) > 0.8, white
