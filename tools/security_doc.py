"""The model behind docs/security.md: claims made by ``@pytest.mark.security`` marks, the
test results that back them, measured rows, and the Markdown rendered from them.

Pure functions only (no pytest, no wall clock): ``tools/security_table.py`` collects the
claims and runs the tests, this module turns them into the document and checks a document
against the current marks.  The document embeds the data it was rendered from, so a check can
tell a stale table (marks changed since) from a hand-edited one (text differs from its data).

A mark claims one cell (attack x engine -> outcome) per engine::

    @pytest.mark.security(finding="2", attack="64 junk orphans", engine="poi",
                          outcome="rejected: rule `wrong_author`")

``engine`` may be a list of engines (one cell each) and defaults to ``"{engine}"``, the test's
own ``engine`` parameter; ``outcome`` may be a mapping engine -> outcome; ``attack``, ``engine``
and ``outcome`` may name any parameter of a parametrized test in braces (``"{target}"``).
"""
from __future__ import annotations

import dataclasses
import json
import re
from typing import Iterable, Mapping, Optional

import yaml

#: the table's columns, in order: the three consensus engines, then engine-independent code
#: (decoders, gossip queues, keys: one proof holds for every engine) and the swarm controller
ENGINES = ("poi", "pow", "poa", "all", "controller")
MARK_KEYS = ("finding", "attack", "engine", "outcome")
STATUSES = ("passed", "failed", "error", "crashed", "skipped", "not run")
MEASURED_KEYS = ("attack", "engine", "measured", "command")
MEASURED_OPTIONAL = ("finding", "source")
DATA_OPEN = "<!-- security-cells\n"
DATA_CLOSE = "\n-->\n"

MARKER_HELP = ("security(finding, attack, engine, outcome): this test proves the cell "
               "attack x engine -> outcome of docs/security.md (tools/security_table.py)")


class SecurityMarkError(ValueError):
    """A ``security`` mark that cannot be turned into table cells."""

    def __init__(self, nodeid: str, problem: str):
        super().__init__(f"{nodeid}: bad @pytest.mark.security: {problem}")
        self.nodeid, self.problem = nodeid, problem


class MeasuredRowError(ValueError):
    """A malformed row (or file) of docs/security-measured.yaml."""


@dataclasses.dataclass(frozen=True, order=True)
class Claim:
    finding: str
    attack: str
    engine: str
    outcome: str
    nodeid: str


# ---------------------------------------------------------------------------- marks -> claims
def _fill(nodeid: str, what: str, template: str, params: Mapping[str, object]) -> str:
    if not isinstance(template, str) or not template.strip():
        raise SecurityMarkError(nodeid, f"{what} must be a non-empty string, got {template!r}")
    try:
        return template.format_map({k: str(v) for k, v in params.items()})
    except (KeyError, IndexError) as exc:
        raise SecurityMarkError(nodeid, f"{what} {template!r} names {exc} which is no parameter "
                                        f"of this test (parameters: {sorted(params)})") from None
    except ValueError as exc:
        raise SecurityMarkError(nodeid, f"{what} {template!r}: {exc}") from None


def claims_from_mark(nodeid: str, args: tuple, kwargs: Mapping[str, object],
                     params: Optional[Mapping[str, object]] = None) -> list[Claim]:
    """The cells one mark on one test (case) claims."""
    params = dict(params or {})
    if args:
        raise SecurityMarkError(nodeid, f"takes keyword arguments only ({', '.join(MARK_KEYS)})")
    unknown = sorted(set(kwargs) - set(MARK_KEYS))
    if unknown:
        raise SecurityMarkError(nodeid, f"unknown argument(s) {unknown}; expected {list(MARK_KEYS)}")
    for key in ("finding", "attack", "outcome"):
        if key not in kwargs:
            raise SecurityMarkError(nodeid, f"missing {key}=")
    finding = kwargs["finding"]
    if isinstance(finding, bool) or not isinstance(finding, (str, int)):
        raise SecurityMarkError(nodeid, f"finding must be a string or a number, got {finding!r}")
    finding = _fill(nodeid, "finding", str(finding), params)
    attack = _fill(nodeid, "attack", kwargs["attack"], params)
    engine_arg = kwargs.get("engine", "{engine}")
    engines = [engine_arg] if isinstance(engine_arg, str) else engine_arg
    if not isinstance(engines, (list, tuple)) or not engines:
        raise SecurityMarkError(nodeid, f"engine must be a string or a list of them, got {engine_arg!r}")
    engines = [_fill(nodeid, "engine", e, params) for e in engines]
    for e in engines:
        if e not in ENGINES:
            raise SecurityMarkError(nodeid, f"engine {e!r} is not one of {list(ENGINES)}")
    if len(set(engines)) != len(engines):
        raise SecurityMarkError(nodeid, f"engine lists {engines} twice")
    outcome = kwargs["outcome"]
    claims = []
    for e in engines:
        if isinstance(outcome, Mapping):
            bad = sorted(set(map(str, outcome)) - set(ENGINES))
            if bad:
                raise SecurityMarkError(nodeid, f"outcome names unknown engine(s) {bad}")
            if e not in outcome:
                raise SecurityMarkError(nodeid, f"outcome has no entry for engine {e!r}")
            text = _fill(nodeid, f"outcome[{e}]", outcome[e], params)
        else:
            text = _fill(nodeid, "outcome", outcome, params)
        claims.append(Claim(finding, attack, e, text, nodeid))
    return claims


# ---------------------------------------------------------------------------- measured rows
def load_measured(text: str, source: str = "docs/security-measured.yaml") -> list[dict]:
    """Rows of the measured section; an empty or comment-only file has none."""
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise MeasuredRowError(f"{source}: not YAML: {exc}") from None
    if doc is None:
        return []
    if not isinstance(doc, dict) or set(doc) != {"measured"}:
        raise MeasuredRowError(f"{source}: expected a mapping with the one key 'measured'")
    rows = doc["measured"] or []
    if not isinstance(rows, list):
        raise MeasuredRowError(f"{source}: 'measured' must be a list of rows")
    out = []
    for i, row in enumerate(rows):
        where = f"{source}: row {i + 1}"
        if not isinstance(row, dict):
            raise MeasuredRowError(f"{where}: must be a mapping")
        missing = [k for k in MEASURED_KEYS if k not in row]
        unknown = sorted(set(row) - set(MEASURED_KEYS) - set(MEASURED_OPTIONAL))
        if missing or unknown:
            raise MeasuredRowError(f"{where}: missing {missing}, unknown {unknown}")
        clean = {}
        for k in MEASURED_KEYS + MEASURED_OPTIONAL:
            if k in row:
                v = row[k]
                if isinstance(v, bool) or not isinstance(v, (str, int, float)) or not str(v).strip():
                    raise MeasuredRowError(f"{where}: {k} must be a non-empty string, got {v!r}")
                clean[k] = str(v)
        if clean["engine"] not in ENGINES:
            raise MeasuredRowError(f"{where}: engine {clean['engine']!r} is not one of {list(ENGINES)}")
        out.append(clean)
    return out


# ---------------------------------------------------------------------------- rendering
def _finding_key(finding: str):
    if finding == "identity":
        return (0, 0, finding)
    if finding.isdigit():
        return (1, int(finding), finding)
    return (2, 0, finding)


def _md(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def cell_text(claims: list[Claim], results: Mapping[str, str]) -> str:
    """The outcome the cell's tests prove, or why they do not prove it on this run."""
    outcomes = "; ".join(sorted({c.outcome for c in claims}))
    statuses = {results.get(c.nodeid, "not run") for c in claims}
    if statuses == {"passed"}:
        return outcomes
    if statuses & {"failed", "error", "crashed"}:
        return f"**FAILED** (claimed: {outcomes})"
    return f"**NOT PROVED** ({', '.join(sorted(statuses - {'passed'}))}; claimed: {outcomes})"


def _proved_by(claims: Iterable[Claim]) -> str:
    cases: dict[str, set[str]] = {}
    for c in claims:
        cases.setdefault(c.nodeid.split("[", 1)[0], set()).add(c.nodeid)
    parts = []
    for base in sorted(cases):
        ids = sorted(cases[base])
        if len(ids) == 1:
            parts.append(f"`{ids[0]}`")
        else:
            parts.append(f"`{base}` ({len(ids)} cases)")
    return "<br>".join(parts)


def render(data: Mapping) -> str:
    """docs/security.md: a pure function of ``data`` (meta, claims, results, measured)."""
    meta, results = data["meta"], data["results"]
    claims = sorted(Claim(**c) for c in data["claims"])
    rows: dict[tuple, list[Claim]] = {}
    for c in claims:
        rows.setdefault((c.finding, c.attack), []).append(c)
    tests = sorted({c.nodeid for c in claims})
    counts = {s: sum(1 for t in tests if results.get(t, "not run") == s) for s in STATUSES}
    summary = ", ".join(f"{n} {s}" for s, n in counts.items() if n)
    out = [
        "# Security: attacks and outcomes",
        "",
        "<!-- GENERATED by tools/security_table.py from the @pytest.mark.security marks of the",
        "     tests and their results; do not edit: change a test or its mark and run the command. -->",
        "",
        f"Generated by `{meta['command']}` on {meta['date']} at commit `{meta['commit']}`",
        f"from {len(tests)} marked tests ({summary or 'none'}); "
        "`python tools/security_table.py --check` (run by `test/repo/test_security_table.py`) "
        "tells whether the marks still match this file.",
        "",
        "Each cell is what the attack gets against that engine, as asserted by the tests in its "
        "row (`Proved by`). A cell reads **FAILED** when a test claiming it failed in the run "
        "that made this file, **NOT PROVED** when it did not run or was skipped; an empty cell "
        "means no test claims it. Columns `poi`, `pow`, `poa` are the consensus engines; `all` is "
        "engine-independent code (decoders, gossip queues, keys), proved once for every engine; "
        "`controller` is the swarm controller and the robot's side of it. `Finding` is the "
        "finding of issue 9 (`identity`: the identity checks that held before it).",
        "",
        "| Finding | Attack | " + " | ".join(ENGINES) + " | Proved by |",
        "|---|---|" + "---|" * len(ENGINES) + "---|",
    ]
    for (finding, attack) in sorted(rows, key=lambda k: (_finding_key(k[0]), k[1].casefold(), k[1])):
        row = rows[(finding, attack)]
        cells = []
        for e in ENGINES:
            mine = [c for c in row if c.engine == e]
            cells.append(_md(cell_text(mine, results)) if mine else "")
        out.append(f"| {_md(finding)} | {_md(attack)} | " + " | ".join(cells)
                   + f" | {_proved_by(row)} |")
    bad = [t for t in tests if results.get(t, "not run") != "passed"]
    if bad:
        out += ["", "## Tests that did not pass", ""]
        out += [f"- `{t}`: {results.get(t, 'not run')}" for t in bad]
    out += [
        "",
        "## Measured",
        "",
        "<!-- Rows below come from docs/security-measured.yaml (attack experiments, issue 10):",
        "     each names the command that reproduces its figure. -->",
        "",
    ]
    measured = data.get("measured") or []
    if measured:
        out += ["| Finding | Attack | Engine | Measured | Command | Source |",
                "|---|---|---|---|---|---|"]
        for m in measured:
            out.append(f"| {_md(m.get('finding', ''))} | {_md(m['attack'])} | {m['engine']} | "
                       f"{_md(m['measured'])} | `{_md(m['command'])}` | {_md(m.get('source', ''))} |")
    else:
        out.append("No measured rows yet (docs/security-measured.yaml is empty).")
    payload = json.dumps({k: data[k] for k in ("meta", "claims", "results", "measured")},
                         sort_keys=True, indent=1).replace(">", "\\u003e")
    out += ["", DATA_OPEN.rstrip("\n"), payload, DATA_CLOSE.strip("\n"), ""]
    return "\n".join(out)


def make_data(meta: Mapping[str, str], claims: Iterable[Claim], results: Mapping[str, str],
              measured: list[dict]) -> dict:
    claims = sorted(set(claims))
    return {"meta": dict(meta), "claims": [dataclasses.asdict(c) for c in claims],
            "results": {c.nodeid: results.get(c.nodeid, "not run") for c in claims},
            "measured": list(measured)}


def embedded_data(doc: str) -> Optional[dict]:
    start = doc.find(DATA_OPEN)
    end = doc.find(DATA_CLOSE, start + 1)
    if start < 0 or end < 0:
        return None
    try:
        return json.loads(doc[start + len(DATA_OPEN):end])
    except json.JSONDecodeError:
        return None


def check(doc: str, claims: Iterable[Claim], measured: list[dict]) -> list[str]:
    """Why ``doc`` is not the document of the current marks and measured rows ([] if it is)."""
    data = embedded_data(doc)
    if data is None:
        return ["docs/security.md holds no generated data: run python tools/security_table.py"]
    problems = []
    try:
        if render(data) != doc:
            problems.append("docs/security.md differs from what its own data renders (edited by hand?)")
    except (KeyError, TypeError) as exc:
        return [f"docs/security.md: generated data is damaged ({exc!r})"]
    recorded = {Claim(**c) for c in data["claims"]}
    current = set(claims)
    for c in sorted(current - recorded):
        problems.append(f"new claim not in docs/security.md: {c}")
    for c in sorted(recorded - current):
        problems.append(f"docs/security.md claims what no mark claims now: {c}")
    if data.get("measured") != measured:
        problems.append("docs/security-measured.yaml changed since docs/security.md was made")
    return problems


def check_results(doc: str, claims: Iterable[Claim], results: Mapping[str, str]) -> list[str]:
    """Why ``doc`` says more (or other) than the tests of this run proved ([] if nothing):
    every claiming test must have passed now, and the doc must record exactly that."""
    tests = sorted({c.nodeid for c in claims})
    problems = [f"{t} did not pass in this run: {results.get(t, 'not run')}"
                for t in tests if results.get(t, "not run") != "passed"]
    data = embedded_data(doc)
    if data is not None:
        recorded = data.get("results", {})
        stale = sorted(t for t in tests if t in recorded and recorded[t] != results.get(t, "not run"))
        for t in stale:
            problems.append(f"docs/security.md records {t} as {recorded[t]}, this run: "
                            f"{results.get(t, 'not run')}")
    return problems


def marked_files(paths: Iterable, marker: str = "mark.security") -> list[str]:
    """Test files that carry the mark (collecting only them keeps the check cheap)."""
    out = []
    for p in paths:
        text = p.read_text(encoding="utf-8", errors="replace")
        if re.search(r"\b" + re.escape(marker) + r"\(", text):
            out.append(str(p))
    return sorted(out)
