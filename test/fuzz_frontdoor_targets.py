"""Fuzz targets of the researcher's front door: the sweep-file loader, ``--set`` lines, and the
dashboard's JSON endpoints (a real dashboard on a loopback port).

Run by ``test/experiment_manager/test_security_fuzz_frontdoor.py`` in a subprocess, so that a crash fails the test::

    python test/fuzz_frontdoor_targets.py TARGET EXAMPLES

Bounded per input: the process's address space is capped (``RLIMIT_AS``), and before every
input the CPU limit (``RLIMIT_CPU``) is set a few seconds above what the process has used, so an
input that spins is killed by SIGXCPU; CPU per input (``time.process_time``) is also asserted
under a bound. Inputs are hypothesis-generated (``derandomize=True``, a fixed number, no
database). Each target checks: only the typed refusal of its entry point (``SweepConfigError``;
HTTP 4xx, never 500), replies bounded in size, an accepted grid within its bound. On success it
prints one JSON line (examples, outcome counts, max CPU per input in ms) and exits 0.
"""
from __future__ import annotations

import json
import math
import pathlib
import re
import resource
import sys
import tempfile
import time
from collections import Counter

from hypothesis import HealthCheck, Phase, given, settings, strategies as st

HERE = pathlib.Path(__file__).resolve().parent
for pkg in sorted((HERE.parent / "src").iterdir()):
    if (pkg / "setup.py").exists() and str(pkg) not in sys.path:
        sys.path.insert(0, str(pkg))
sys.path.insert(0, str(HERE))

MEMORY_BYTES = 3 * 1024 ** 3
CPU_HARD_PER_INPUT_S = 5  # SIGXCPU beyond it
CPU_BOUND_S = 1.0  # asserted per input (generous: a security bound, not a speed goal)
#: an accepted form is checked like the sweep checks it (every setting's node configuration)
FORM_CPU_BOUND_S = 4.0
MAX_REPLY_BYTES = 64 * 1024
ALLOWED_STATUS = {200, 400, 403, 404, 409, 413, 422}


def cap_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_BYTES, MEMORY_BYTES))


def arm_cpu_limit() -> None:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    soft = math.ceil(usage.ru_utime + usage.ru_stime) + CPU_HARD_PER_INPUT_S
    resource.setrlimit(resource.RLIMIT_CPU, (soft, resource.RLIM_INFINITY))


class Tally:
    def __init__(self, cpu_bound_s: float = CPU_BOUND_S) -> None:
        self.outcomes: Counter = Counter()
        self.max_cpu_s = 0.0
        self.cpu_bound_s = cpu_bound_s

    def run(self, fn, *args) -> None:
        arm_cpu_limit()
        t0 = time.process_time()
        outcome = fn(*args)
        cpu = time.process_time() - t0
        assert cpu < self.cpu_bound_s, f"{cpu:.3f} s CPU for one input ({outcome})"
        self.max_cpu_s = max(self.max_cpu_s, cpu)
        self.outcomes[outcome] += 1

    def summary(self, target: str) -> dict:
        return {"target": target, "examples": sum(self.outcomes.values()), "outcomes": dict(self.outcomes),
                "max_cpu_ms": round(self.max_cpu_s * 1000, 1)}


def fuzz(n: int):
    return settings(max_examples=n, derandomize=True, database=None, deadline=None,
                    phases=[Phase.explicit, Phase.generate], suppress_health_check=list(HealthCheck))


# ---------------------------------------------------------------------------------------
# inputs
# ---------------------------------------------------------------------------------------
def _keys():
    from experiment_manager.spec.keys import DEFAULTS
    from experiment_manager.spec.sections import SECTION_SCHEMA

    top = [k for k in DEFAULTS if k not in SECTION_SCHEMA]
    nested = [f"{s}.{k}" for s, keys in SECTION_SCHEMA.items() for k in keys]
    return top, nested


SCALARS = st.one_of(st.none(), st.booleans(), st.integers(min_value=-2 ** 70, max_value=2 ** 70),
                    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=40),
                    st.sampled_from(["1e30", "1e-9", "100000", "20000", "-1", "0", "[[0]]", "dc,dmvd",
                                     "poi,pow", "0.52,0.92", "thesis-code", "../../etc/passwd.yaml", "null"]))
JSON_VALUES = st.recursive(SCALARS, lambda inner: st.one_of(st.lists(inner, max_size=6),
                                                           st.dictionaries(st.text(max_size=12), inner, max_size=6)),
                           max_leaves=20)
#: YAML that no mapping of keys would produce: anchors, aliases, deep nests, tags, odd scalars
YAML_SNIPPETS = st.sampled_from([
    "a: &a [1, 2]\nb: *a\n", "robots: &r 3\nrepetitions: *r\n", "agent: " + "[" * 60 + "]" * 60 + "\n",
    "agent: {front_sensors: " + "{a: " * 40 + "1" + "}" * 41 + "\n", "robots: !!python/object:os.system x\n",
    "robots: 9" + "9" * 5000 + "\n", "? [a, b]\n: 1\n", "--- 1\n--- 2\n", "%YAML 1.1\n---\nrobots: 3\n",
    "repetitions: 1000000000\n", "robots: 3\ndifficulty: [" + ", ".join(["0.5"] * 100) + "]\n",
    "\ufeffrobots: 3\n", "robots: 3\x00\n", "max_time: .inf\n", "max_time: .nan\n"])


def yaml_documents():
    top, nested = _keys()
    key = st.one_of(st.sampled_from(top), st.text(max_size=20))
    section = st.dictionaries(st.sampled_from([k.split(".", 1)[1] for k in nested]) | st.text(max_size=10),
                              JSON_VALUES, max_size=4)
    mapping = st.dictionaries(key, JSON_VALUES, max_size=6).flatmap(
        lambda d: st.fixed_dictionaries({s: section for s in ("agent", "arena", "chain")}).map(
            lambda secs: {**d, **{k: v for k, v in secs.items() if v}}))
    as_yaml = mapping.map(lambda d: __import__("yaml").safe_dump(d, default_flow_style=None))
    return st.one_of(as_yaml, YAML_SNIPPETS, st.text(max_size=300), st.tuples(as_yaml, YAML_SNIPPETS).map("".join))


# ---------------------------------------------------------------------------------------
# sweep files and --set lines
# ---------------------------------------------------------------------------------------
def _load(loader) -> str:
    from experiment_manager.spec.axes import count_runs
    from experiment_manager.spec.errors import SweepConfigError
    from experiment_manager.spec.limits import MAX_RUNS

    try:
        spec = loader()
    except SweepConfigError as exc:
        assert len(str(exc)) < 2000, f"an unbounded message: {len(str(exc))} characters"
        words = str(exc).split(":", 1)[0].split()
        key = words[0] if words else ""
        return "rejected:" + (key if re.fullmatch(r"[a-z_.\[\]0-9-]{1,60}", key) else "other")
    assert count_runs(spec) <= MAX_RUNS
    return "accepted"


def target_sweep_file(n: int) -> dict:
    from experiment_manager.spec.load import load_sweep

    t = Tally()
    folder = pathlib.Path(tempfile.mkdtemp(prefix="fuzz-sweep-"))
    path = folder / "sweep.yaml"
    load_sweep()  # imports and schemas before the first measured input

    @fuzz(n)
    @given(yaml_documents())
    def check(text: str) -> None:
        path.write_text(text, encoding="utf-8", errors="surrogatepass")
        t.run(_load, lambda: load_sweep(str(path)))

    check()
    return t.summary("sweep_file")


def target_set_lines(n: int) -> dict:
    from types import SimpleNamespace

    from experiment_manager.spec.arguments import overrides_from_args
    from experiment_manager.spec.errors import SweepConfigError
    from experiment_manager.spec.load import load_sweep

    _, nested = _keys()
    line = st.one_of(st.tuples(st.sampled_from(nested) | st.text(max_size=20),
                               st.one_of(st.text(max_size=60), YAML_SNIPPETS, SCALARS.map(str))).map("=".join),
                     st.text(max_size=80))
    t = Tally()
    load_sweep()

    def once(lines):
        try:
            overrides = overrides_from_args(SimpleNamespace(set_params=lines))
        except SweepConfigError:
            return "rejected:--set"
        return _load(lambda: load_sweep(None, overrides))

    @fuzz(n)
    @given(st.lists(line, max_size=4))
    def check(lines) -> None:
        t.run(once, lines)

    check()
    return t.summary("set_lines")


# ---------------------------------------------------------------------------------------
# the dashboard's JSON endpoints
# ---------------------------------------------------------------------------------------
def _status_documents():
    run = st.one_of(JSON_VALUES, st.fixed_dictionaries({
        "run_id": st.one_of(st.sampled_from(["run-a", "run-b", "../x"]), st.text(max_size=10)),
        "state": st.sampled_from(["pending", "running", "done", "failed", "cancelled", "x"]),
        "max_time": SCALARS, "sim_time_s": SCALARS, "summary": SCALARS, "approach": SCALARS, "rule": SCALARS,
        "difficulty": SCALARS, "byzantine": SCALARS, "started_at": SCALARS, "ended_at": SCALARS}))
    return st.one_of(JSON_VALUES, st.fixed_dictionaries({
        "version": st.sampled_from([1, 1, 2, "1"]), "pid": SCALARS, "state": SCALARS, "paused": SCALARS,
        "started_at": SCALARS, "updated_at": SCALARS, "eta_s": SCALARS, "runs": st.lists(run, max_size=8)}))


def _live_documents():
    return st.one_of(JSON_VALUES, st.fixed_dictionaries({
        "run_id": st.sampled_from(["run-a", "run-b"]), "tick": SCALARS, "time_s": SCALARS, "max_time_s": SCALARS,
        "arena_size_m": SCALARS, "tiles": st.one_of(JSON_VALUES, st.lists(st.lists(st.integers(0, 2), max_size=4),
                                                                           max_size=4)),
        "robots": st.one_of(JSON_VALUES, st.lists(st.dictionaries(
            st.sampled_from(["id", "x", "y", "theta", "opinion", "byzantine", "quality"]), SCALARS), max_size=3)),
        "counts": JSON_VALUES, "samples": JSON_VALUES, "with_chain": SCALARS, "chain": JSON_VALUES,
        "end": JSON_VALUES, "ignored": SCALARS}))


def _json_text(value) -> str:
    try:
        return json.dumps(value, allow_nan=True)
    except (ValueError, TypeError):
        return "null"


def target_dashboard(n: int) -> dict:
    from dashboard_server import TOKEN, Served
    from experiment_manager.dashboard.sweeps import FORM_KEYS, SweepLauncher

    out = pathlib.Path(tempfile.mkdtemp(prefix="fuzz-dashboard-")) / "out"
    out.mkdir()
    # an accepted form starts `true` instead of a sweep: the fuzz is about the checks, not the runs
    dash = Served(out, launcher=SweepLauncher(out, python="/bin/true"))
    # warm up (imports of the chain engines on the first chain form) before anything is measured
    _post_raw(dash, "/api/sweeps", json.dumps({"values": {"approach": "poi,pow,poa", "repetitions": "1"}}).encode())
    form = st.one_of(JSON_VALUES, st.dictionaries(st.sampled_from(FORM_KEYS) | st.text(max_size=10), JSON_VALUES,
                                                  max_size=5))
    body = st.one_of(JSON_VALUES, st.fixed_dictionaries({"values": form, "set": st.one_of(
        JSON_VALUES, st.lists(st.text(max_size=60) | YAML_SNIPPETS, max_size=3).map("\n".join))}))
    request = st.one_of(
        st.tuples(st.just("POST"), st.just("/api/sweeps"), body, st.just("")),
        st.tuples(st.just("POST"), st.sampled_from(["/api/cancel", "/api/pause", "/api/resume", "/api/report"]),
                  st.one_of(JSON_VALUES, st.fixed_dictionaries({"run_id": SCALARS})), st.just("")),
        st.tuples(st.just("GET"), st.sampled_from(["/api/state", "/api/results", "/download/report.zip",
                                                   "/download/results.csv", "/download/bags/run-a.zip"]),
                  st.none(), st.one_of(_status_documents().map(lambda d: "status:" + _json_text(d)),
                                       _live_documents().map(lambda d: "live:" + _json_text(d)),
                                       st.text(max_size=50).map(lambda x: "status:" + x))))
    t = Tally(FORM_CPU_BOUND_S)

    def once(method, path, payload, planted):
        if planted:  # a status or live file of the fuzzer's making in DIR, read by the next GET
            kind, text = planted.split(":", 1)
            target = out / "sweep-status.json" if kind == "status" else out / "live" / "run-a.json"
            target.parent.mkdir(exist_ok=True)
            target.write_text(text, encoding="utf-8", errors="surrogatepass")
        if payload is None:
            status, raw, _ = dash.request(method, path, token=TOKEN)
        else:  # the body as the fuzzer made it (NaN, deep nests and all), not re-encoded by a client
            status, raw, _ = _post_raw(dash, path, _json_text(payload).encode())
        assert status in ALLOWED_STATUS, f"{method} {path}: HTTP {status}: {raw[:300]!r}"
        assert len(raw) <= MAX_REPLY_BYTES or path.startswith("/download"), f"{path}: {len(raw)} bytes"
        if path == "/api/state":
            state = json.loads(raw)
            assert isinstance(state["live"], list) and (state["sweep"] is None or isinstance(state["sweep"], dict))
        return f"{path}:{status}"

    try:
        @fuzz(n)
        @given(request)
        def check(req) -> None:
            t.run(once, *req)

        check()
    finally:
        dash.stop()
    return t.summary("dashboard")


def _post_raw(dash, path: str, data: bytes):
    import urllib.error
    import urllib.request

    from dashboard_server import TOKEN

    req = urllib.request.Request(dash.url + path, data=data, method="POST",
                                 headers={"Content-Type": "application/json", "X-Dashboard-Token": TOKEN})
    try:
        with urllib.request.urlopen(req, timeout=60) as resp:
            return resp.status, resp.read(), dict(resp.headers)
    except urllib.error.HTTPError as exc:
        return exc.code, exc.read(), dict(exc.headers)


TARGETS = {"sweep_file": target_sweep_file, "set_lines": target_set_lines, "dashboard": target_dashboard}


def main(argv) -> int:
    target, examples = argv[1], int(argv[2])
    cap_memory()
    summary = TARGETS[target](examples)
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
