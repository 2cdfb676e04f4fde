// PoI Swarm dashboard: polls /api/state every second; every user sees the same files.
"use strict";

const POLL_MS = 1000;
const RESULT_COLUMNS_SHOWN = ["run_id", "approach", "rule", "robots", "difficulty", "byzantine",
  "consensus", "consensus_opinion", "correct", "consensus_time_s", "end_reason", "sim_time_s",
  "wall_s", "blocks", "forks"];
let resultsVersion = null;
let liveIds = new Map();   // run_id -> element id suffix
let liveCount = 0;

function el(tag, attrs, ...children) {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (k === "class") node.className = v; else if (k === "text") node.textContent = v;
    else node.setAttribute(k, v);
  }
  for (const c of children) node.append(c);
  return node;
}

function fmtDuration(s) {
  if (s === null || s === undefined || !isFinite(s)) return "?";
  s = Math.round(s);
  const h = Math.floor(s / 3600), m = Math.floor((s % 3600) / 60), sec = s % 60;
  return `${h}:${String(m).padStart(2, "0")}:${String(sec).padStart(2, "0")}`;
}

function token() { return document.getElementById("token").value.trim(); }

// Reads carry the token too: a dashboard served beyond this machine (--allow-remote) needs it.
async function getJson(path) {
  const resp = await fetch(path, {headers: {"X-Dashboard-Token": token()}});
  if (!resp.ok) throw new Error(`${path}: HTTP ${resp.status}`);
  return resp.json();
}

// A download through fetch, so that the token goes in its header, never in a URL.
async function download(path, filename) {
  const resp = await fetch(path, {headers: {"X-Dashboard-Token": token()}});
  if (!resp.ok) {
    let text = `HTTP ${resp.status}`;
    try { const d = await resp.json(); text = d.detail || d.error || text; } catch (e) { /* not JSON */ }
    say("download-message", "download refused: " + text, false);
    return;
  }
  const url = URL.createObjectURL(await resp.blob());
  const a = el("a", {href: url, download: filename});
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 60000);
}

function downloadLink(path, filename, text) {
  const a = el("a", {href: path, text});
  a.addEventListener("click", ev => { ev.preventDefault(); download(path, filename); });
  return a;
}

async function post(path, body) {
  const resp = await fetch(path, {method: "POST", headers: {"Content-Type": "application/json",
    "X-Dashboard-Token": token()}, body: JSON.stringify(body || {})});
  let data = {};
  try { data = await resp.json(); } catch (e) { /* empty body */ }
  return {ok: resp.ok, status: resp.status, data};
}

function say(id, text, ok) {
  const m = document.getElementById(id);
  m.textContent = text;
  m.className = "message " + (ok ? "ok" : "error");
}

function errorText(r) {
  return r.data.error || r.data.detail || `HTTP ${r.status}`;
}

// ---------------------------------------------------------------- form
async function buildForm() {
  const form = await getJson("/api/form");
  document.getElementById("out-dir").textContent = form.out;
  const box = document.getElementById("form-fields");
  for (const f of form.fields) {
    const input = el("input", {id: "field-" + f.key, name: f.key, placeholder: f.default, title: f.help});
    box.append(el("label", {title: f.help}, f.key, input));
  }
  document.getElementById("sweep-form").addEventListener("submit", startSweep);
}

async function startSweep(ev) {
  ev.preventDefault();
  document.querySelectorAll(".invalid").forEach(n => n.classList.remove("invalid"));
  const values = {};
  document.querySelectorAll("#form-fields input").forEach(i => { if (i.value.trim()) values[i.name] = i.value.trim(); });
  const r = await post("/api/sweeps", {values, set: document.getElementById("field-set").value});
  if (r.ok) {
    say("form-message", `started: ${r.data.runs} run(s)`, true);
  } else {
    say("form-message", "refused: " + errorText(r), false);
    const key = r.data.key || "";
    const field = document.getElementById("field-" + key) ||
      (key.includes(".") || key === "set" ? document.getElementById("field-set") : null);
    if (field) field.classList.add("invalid");
  }
  poll();
}

async function control(path, body) {
  const r = await post(path, body);
  say("control-message", r.ok ? "ok" : "refused: " + errorText(r), r.ok);
  poll();
}

// ---------------------------------------------------------------- queue
function renderQueue(sweep, proc) {
  const summary = document.getElementById("sweep-summary");
  const tbody = document.querySelector("#queue-table tbody");
  if (!sweep) {
    summary.textContent = proc && proc.started && proc.log_tail ? "sweep: " + proc.log_tail : "no sweep in this directory yet";
    tbody.replaceChildren();
    return;
  }
  const c = sweep.counts;
  let state = sweep.state;
  if (state === "running" && !sweep.alive) state = "stopped";
  if (state === "running" && sweep.paused) state = "paused";
  const eta = state === "finished" ? "0:00:00" : fmtDuration(sweep.eta_s);
  summary.textContent = `${state}: ${c.done}/${sweep.total} done, ${c.running} running, ` +
    `${c.pending} pending, ${c.failed} failed, ${c.cancelled} cancelled | ETA ${eta}`;
  const notes = [];
  if (sweep.runs_hidden) notes.push(`${sweep.runs_hidden} more run(s) not listed`);
  if (sweep.skipped) notes.push(`${sweep.skipped} status entr(ies) of another shape skipped`);
  document.getElementById("queue-note").textContent = notes.join("; ");
  summary.dataset.state = state;
  const rows = sweep.runs.map(run => {
    const frac = run.state === "done" ? 1 : (run.sim_time_s || 0) / (run.max_time || 1);
    const bar = el("span", {class: "bar"}, el("div", {style: `width:${Math.min(100, 100 * frac).toFixed(1)}%`}));
    const sim = run.state === "running" ? ` ${Math.round(run.sim_time_s || 0)}/${Math.round(run.max_time)} s` : "";
    const cell = el("td");
    if (run.state === "pending" || run.state === "running") {
      const b = el("button", {type: "button", class: "cancel", text: run.state === "running" ? "stop" : "cancel"});
      b.addEventListener("click", () => control("/api/cancel", {run_id: run.run_id}));
      cell.append(b);
    }
    return el("tr", {"data-run-id": run.run_id, "data-state": run.state},
      el("td", {text: run.run_id}), el("td", {class: "state", text: run.state}),
      el("td", {}, bar, sim), el("td", {text: run.summary || ""}), cell);
  });
  tbody.replaceChildren(...rows);
}

// ---------------------------------------------------------------- live runs
function liveSuffix(runId) {
  if (!liveIds.has(runId)) liveIds.set(runId, String(++liveCount));
  return liveIds.get(runId);
}

function arenaFigure(doc) {
  const n = doc.tiles.length, size = doc.arena_size_m, step = size / Math.max(1, n);
  const centres = Array.from({length: n}, (_, i) => (i + 0.5) * step);
  const robots = doc.robots.filter(r => r.x !== null);
  const heading = {x: [], y: []};
  for (const r of robots) {
    heading.x.push(r.x, r.x + 0.06 * Math.cos(r.theta), null);
    heading.y.push(r.y, r.y + 0.06 * Math.sin(r.theta), null);
  }
  const fill = r => r.opinion === "black" ? "#000000" : (r.opinion === "white" ? "#ffffff" : "#ff9800");
  return {
    data: [
      {type: "heatmap", z: doc.tiles, x: centres, y: centres, zmin: 0, zmax: 1.6, showscale: false,
       colorscale: [[0, "#fafafa"], [1, "#9e9e9e"]], hoverinfo: "skip"},
      {type: "scatter", mode: "lines", x: heading.x, y: heading.y, line: {color: "#1e88e5", width: 2},
       hoverinfo: "skip", showlegend: false},
      {type: "scatter", mode: "markers+text", x: robots.map(r => r.x), y: robots.map(r => r.y),
       text: robots.map(r => r.byzantine ? "B" : ""), textfont: {color: "#d32f2f", size: 11},
       textposition: "top center",
       marker: {size: 13, color: robots.map(fill),
                line: {color: robots.map(r => r.byzantine ? "#d32f2f" : "#1e88e5"),
                       width: robots.map(r => r.byzantine ? 3 : 1.5)}},
       customdata: robots.map(r => [r.id, r.opinion, r.byzantine ? "Byzantine" : ""]),
       hovertemplate: "robot %{customdata[0]}: %{customdata[1]} %{customdata[2]}<extra></extra>",
       showlegend: false}],
    layout: {title: {text: `t = ${doc.time_s.toFixed(1)} s`, font: {size: 12}},
             xaxis: {range: [0, size], constrain: "domain"}, yaxis: {range: [0, size], scaleanchor: "x"},
             margin: {l: 30, r: 10, t: 30, b: 25}, height: 360, width: 360}};
}

function opinionFigure(doc) {
  const t = doc.samples.map(s => s[0]);
  const data = [
    {type: "scatter", mode: "lines", name: "white", x: t, y: doc.samples.map(s => s[1]), line: {color: "#90a4ae", width: 2}},
    {type: "scatter", mode: "lines", name: "black", x: t, y: doc.samples.map(s => s[2]), line: {color: "#000", width: 2}}];
  if (doc.samples.some(s => s[3] > 0))
    data.push({type: "scatter", mode: "lines", name: "Byzantine", x: t, y: doc.samples.map(s => s[3]),
               line: {color: "#d32f2f", dash: "dot"}});
  return {data, layout: {title: {text: "opinions (non-Byzantine robots)", font: {size: 12}},
    xaxis: {title: "simulated s", range: [0, Math.max(doc.max_time_s, 1)]},
    yaxis: {title: "robots", rangemode: "tozero"}, margin: {l: 45, r: 10, t: 30, b: 40}, height: 360, width: 480,
    legend: {orientation: "h"}}};
}

function chainTable(doc) {
  const head = el("tr", {}, ...["robot", "engine", "height", "head", "forks", "reorgs", "rejected", "reasons",
    "equivocations", "sealed"].map(h => el("th", {text: h})));
  const rows = doc.chain.map(c => el("tr", {},
    ...[c.robot_id, c.engine, c.height, c.head.slice(0, 12), c.forks, c.reorgs, c.rejected,
        Object.entries(c.reasons).map(([k, v]) => `${k}: ${v}`).join(", "), c.equivocations, c.sealed]
      .map(v => el("td", {text: String(v)}))));
  return el("table", {class: "chain"}, el("thead", {}, head), el("tbody", {}, ...rows));
}

function renderLive(docs, hidden, skipped) {
  const notes = [];
  if (hidden) notes.push(`${hidden} more running run(s) not drawn`);
  if (skipped && skipped.live) notes.push(`${skipped.live} live view(s) of another shape skipped`);
  document.getElementById("live-note").textContent = notes.join("; ");
  const box = document.getElementById("live");
  if (!docs.length) { box.replaceChildren(el("p", {class: "hint", text: "no run is running"})); liveIds.clear(); return; }
  const keep = new Set(docs.map(d => d.run_id));
  for (const card of [...box.querySelectorAll(".live-card")]) if (!keep.has(card.dataset.runId)) card.remove();
  box.querySelectorAll("p.hint").forEach(p => p.remove());
  for (const doc of docs) {
    const sfx = liveSuffix(doc.run_id);
    let card = document.getElementById("live-" + sfx);
    if (!card) {
      card = el("div", {class: "live-card", id: "live-" + sfx, "data-run-id": doc.run_id},
        el("h3", {}, el("span", {class: "title", text: doc.run_id}), " ", el("span", {class: "end"})),
        el("div", {class: "live-plots"}, el("div", {class: "arena", id: "arena-" + sfx}),
                                         el("div", {class: "opinions", id: "opinions-" + sfx})),
        el("div", {class: "chain-box"}));
      box.append(card);
    }
    const c = doc.counts;
    const counts = ` white ${c.white}, black ${c.black}` + (c.byzantine ? `, Byzantine ${c.byzantine}` : "");
    card.querySelector(".end").textContent = (doc.end_text ? doc.end_text + " |" : doc.state + " |") + counts;
    card.dataset.end = doc.end_text || "";
    card.dataset.state = doc.state || "";
    const a = arenaFigure(doc), o = opinionFigure(doc);
    Plotly.react("arena-" + sfx, a.data, a.layout, {displayModeBar: false, staticPlot: false});
    Plotly.react("opinions-" + sfx, o.data, o.layout, {displayModeBar: false});
    const chainBox = card.querySelector(".chain-box");
    chainBox.replaceChildren(doc.with_chain ? chainTable(doc) : el("span", {class: "hint", text: "classical run: no chain"}));
  }
}

// ---------------------------------------------------------------- results
function cellText(v) {
  if (v === null || v === undefined) return "";
  if (typeof v === "number" && !Number.isInteger(v)) return v.toFixed(2);
  return String(v);
}

async function loadResults() {
  const res = await getJson("/api/results");
  document.getElementById("results-count").textContent = `${res.rows.length} run(s)`;
  const cols = RESULT_COLUMNS_SHOWN.filter(c => res.columns.includes(c));
  const thead = document.querySelector("#results-table thead");
  thead.replaceChildren(el("tr", {}, ...cols.map(c => el("th", {text: c})), el("th", {text: "bag"})));
  const rows = res.rows.map(row => {
    const bag = el("td");
    if (row.has_bag) bag.append(downloadLink(`/download/bags/${encodeURIComponent(row.run_id)}.zip`, `${row.run_id}.zip`, "bag"));
    return el("tr", {"data-run-id": row.run_id}, ...cols.map(c => el("td", {text: cellText(row[c])})), bag);
  });
  document.querySelector("#results-table tbody").replaceChildren(...rows);
  const figs = document.getElementById("figures");
  const wanted = new Set();
  for (const f of res.figures) {
    for (const [kind, fig] of [["exit", f.exit_probability], ["time", f.consensus_time]]) {
      const id = `fig-${kind}-${f.robots}`;
      wanted.add(id);
      let div = document.getElementById(id);
      if (!div) { div = el("div", {class: "figure", id}); figs.append(div); }
      Plotly.react(div, fig.data, fig.layout, {displayModeBar: false, responsive: true});
    }
  }
  for (const div of [...figs.children]) if (!wanted.has(div.id)) div.remove();
}

// ---------------------------------------------------------------- polling
let polling = false;
async function poll() {
  if (polling) return;
  polling = true;
  try {
    const st = await getJson("/api/state");
    // each part on its own: one that cannot be drawn leaves the others (and the results) shown
    for (const [what, draw] of [["queue", () => renderQueue(st.sweep, st.process)],
                                ["live", () => renderLive(st.live, st.live_hidden, st.skipped)]]) {
      try { draw(); } catch (e) { console.error(what, e); }
    }
    if (st.results_version !== resultsVersion) {
      try { await loadResults(); resultsVersion = st.results_version; } catch (e) { console.error("results", e); }
    }
    document.body.dataset.polled = String(Date.now());
  } catch (e) {
    console.error(e);
  } finally {
    polling = false;
  }
}

async function buildReport() {
  say("download-message", "building the report…", true);
  const r = await post("/api/report");
  if (!r.ok) { say("download-message", "refused: " + errorText(r), false); return; }
  say("download-message", `report built (${r.data.bytes} bytes)`, true);
  await download("/download/report.zip", "report.zip");
}

window.addEventListener("DOMContentLoaded", async () => {
  const fromUrl = new URLSearchParams(location.search).get("token");
  const tokenInput = document.getElementById("token");
  tokenInput.value = fromUrl || sessionStorage.getItem("poi-dashboard-token") || "";
  tokenInput.addEventListener("change", () => sessionStorage.setItem("poi-dashboard-token", token()));
  if (fromUrl) sessionStorage.setItem("poi-dashboard-token", fromUrl);
  document.getElementById("pause").addEventListener("click", () => control("/api/pause"));
  document.getElementById("resume").addEventListener("click", () => control("/api/resume"));
  document.getElementById("build-report").addEventListener("click", buildReport);
  document.getElementById("download-csv").addEventListener("click", ev => {
    ev.preventDefault(); download("/download/results.csv", "results.csv"); });
  await buildForm();
  await poll();
  setInterval(poll, POLL_MS);
});
