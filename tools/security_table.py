#!/usr/bin/env python3
"""Write docs/security.md, one table attack x engine -> outcome, from the tests that prove it.

    source .venv/bin/activate
    python tools/security_table.py           # run the marked tests (-m security), write the doc
    python tools/security_table.py --check   # run them: does the doc match the marks and this run?
    python tools/security_table.py --measured-only   # new measured rows, the recorded test results kept

Every ``@pytest.mark.security(finding=..., attack=..., engine=..., outcome=...)`` on a test
claims cells (see tools/security_doc.py); a cell shows its outcome only when every test claiming
it passed in this run, otherwise FAILED / NOT PROVED, so the table never says more than the
tests do.  The tests run in a child interpreter, so a test that kills it (a segfault, an
abort) is recorded as crashed, not taken for proof.  ``--check`` runs them too: the doc is
right only if every marked test passed in this very run and the doc records them all as
passed.  Measured rows come from docs/security-measured.yaml.  Exit status: 0 all proved (or
check clean), 1 some test did not pass (the doc is still written) or the check found drift,
2 a mark, the measured file or the collection is broken (nothing is written).
"""
from __future__ import annotations

import argparse
import datetime
import json
import pathlib
import shlex
import signal
import subprocess
import sys
from typing import Optional

import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import security_doc as doc

ROOT = pathlib.Path(__file__).resolve().parents[1]


class TimeLimitExceeded(Exception):
    """A marked test ran past --test-timeout (a hang must not stop the table)."""


class SecurityCollector:
    """pytest plugin: the claims of the selected tests and how each test ended."""

    def __init__(self, test_timeout_s: int = 0, record_to: Optional[pathlib.Path] = None):
        self.test_timeout_s = test_timeout_s
        self.record_to = record_to
        self.claims: list[doc.Claim] = []
        self.mark_errors: list[str] = []
        self.collect_errors: list[str] = []
        self.results: dict[str, str] = {}

    def pytest_configure(self, config):
        config.addinivalue_line("markers", doc.MARKER_HELP)

    def pytest_collectreport(self, report):
        if report.failed:
            self.collect_errors.append(f"{report.nodeid}: {report.longreprtext.strip().splitlines()[-1:]}")

    def pytest_collection_finish(self, session):
        for item in session.items:  # after -m deselection
            callspec = getattr(item, "callspec", None)
            params = callspec.params if callspec is not None else {}
            for mark in item.iter_markers("security"):
                try:
                    self.claims.extend(doc.claims_from_mark(item.nodeid, mark.args, mark.kwargs, params))
                except doc.SecurityMarkError as exc:
                    self.mark_errors.append(str(exc))

    @pytest.hookimpl(hookwrapper=True)
    def pytest_runtest_call(self, item):
        if not self.test_timeout_s:
            yield
            return

        def expire(_signum, _frame):
            raise TimeLimitExceeded(f"{item.nodeid} ran longer than {self.test_timeout_s} s")

        old = signal.signal(signal.SIGALRM, expire)
        signal.alarm(self.test_timeout_s)
        try:
            yield
        finally:
            signal.alarm(0)
            signal.signal(signal.SIGALRM, old)

    def pytest_runtest_logstart(self, nodeid, location):
        self._record({"start": nodeid})

    def pytest_runtest_logfinish(self, nodeid, location):
        self._record({"result": nodeid, "status": self.results.get(nodeid, "not run")})

    def _record(self, entry: dict) -> None:
        # one line a test, flushed: if the interpreter dies in a test (a segfault), the
        # parent still knows which test was running
        if self.record_to is not None:
            with open(self.record_to, "a", encoding="utf-8") as f:
                f.write(json.dumps(entry) + "\n")

    def pytest_runtest_logreport(self, report):
        # a test is passed only if setup, call and teardown all were; the worst phase wins
        if report.failed:
            status = "failed" if report.when == "call" else "error"
        elif report.skipped:
            status = "skipped"
        elif report.when == "call":
            status = "passed"
        else:
            return
        rank = {"passed": 0, "skipped": 1, "error": 2, "failed": 3}
        old = self.results.get(report.nodeid)
        if old is None or rank[status] > rank[old]:
            self.results[report.nodeid] = status


def run_pytest(tests: pathlib.Path, files: list[str], collect_only: bool,
               test_timeout_s: int = 0, record_to: Optional[pathlib.Path] = None,
               extra: tuple = ()) -> SecurityCollector:
    collector = SecurityCollector(test_timeout_s, record_to)
    # node ids relative to the repository (test/<package>/test_x.py::...), or to the directory above
    # a test directory elsewhere
    rootdir = ROOT if tests.resolve().is_relative_to(ROOT) else tests.resolve().parent
    args = ["-m", "security", "-p", "no:cacheprovider", "--rootdir", str(rootdir), *extra, *files]
    args[:0] = ["--collect-only", "-qq"] if collect_only else ["-q"]
    pytest.main(args, plugins=[collector])
    return collector


def run_marked_tests(tests: pathlib.Path, files: list[str], test_timeout_s: int) -> dict[str, str]:
    """Run the marked tests in a child interpreter; how each ended.  A test during which the
    child died (a segfault, an abort) is ``crashed``, and a new child runs the tests after it."""
    import tempfile

    results: dict[str, str] = {}
    with tempfile.TemporaryDirectory(prefix="security-table-") as tmp:
        for attempt in range(1, 1000):
            record = pathlib.Path(tmp) / f"results-{attempt}.jsonl"
            deselect = [a for t in results for a in ("--deselect", t)]
            proc = subprocess.run([sys.executable, str(pathlib.Path(__file__).resolve()), "--record", str(record),
                                   "--tests", str(tests), "--test-timeout", str(test_timeout_s), *deselect,
                                   *files])
            running = None
            for line in (record.read_text().splitlines() if record.exists() else []):
                entry = json.loads(line)
                if "start" in entry:
                    running = entry["start"]
                else:
                    results[entry["result"]] = entry["status"]
                    running = None
            if proc.returncode in (0, 1, 5) and running is None:  # 5: nothing left to run
                break
            how = f"signal {-proc.returncode}" if proc.returncode < 0 else f"exit status {proc.returncode}"
            print(f"security_table: the test run died ({how}) in {running or 'no test'}", file=sys.stderr)
            if running is None:
                break  # died outside any test: what did not report stays "not run"
            results[running] = "crashed"
    return results


def git_commit() -> str:
    def git(*a):
        return subprocess.run(["git", "-C", str(ROOT), *a], capture_output=True, text=True).stdout.strip()

    commit = git("rev-parse", "--short", "HEAD") or "unknown"
    dirty = git("status", "--porcelain", "--untracked-files=no")
    return commit + (" + uncommitted changes" if dirty else "")


def rel(path: pathlib.Path) -> str:
    try:
        return str(path.resolve().relative_to(ROOT))
    except ValueError:
        return str(path)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true",
                    help="run the marked tests and compare with the doc: the marks match it, every "
                         "marked test passed in this run, and the doc records just that")
    ap.add_argument("--measured-only", action="store_true",
                    help="collect only; rewrite the doc with the measured rows of --measured, keeping "
                         "its recorded test results and their date and commit (refused when the marks "
                         "changed since: then the tests must run)")
    ap.add_argument("--tests", type=pathlib.Path, default=ROOT / "test", help="test directory")
    ap.add_argument("--doc", type=pathlib.Path, default=ROOT / "docs" / "security.md")
    ap.add_argument("--measured", type=pathlib.Path, default=ROOT / "docs" / "security-measured.yaml")
    ap.add_argument("--test-timeout", type=int, default=900, metavar="S",
                    help="fail a marked test that runs longer than S seconds (0: no limit)")
    ap.add_argument("--record", type=pathlib.Path, help=argparse.SUPPRESS)  # the child of run_marked_tests
    ap.add_argument("--deselect", action="append", default=[], help=argparse.SUPPRESS)
    ap.add_argument("files", nargs="*", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.record is not None:
        child = run_pytest(args.tests, args.files, collect_only=False, test_timeout_s=args.test_timeout,
                           record_to=args.record, extra=[a for t in args.deselect for a in ("--deselect", t)])
        return 0 if all(v == "passed" for v in child.results.values()) else 1

    try:
        measured = doc.load_measured(args.measured.read_text() if args.measured.exists() else "",
                                     rel(args.measured))
    except doc.MeasuredRowError as exc:
        print(f"security_table: {exc}", file=sys.stderr)
        return 2
    files = doc.marked_files(sorted(args.tests.rglob("test_*.py")))  # test/<package>/test_*.py
    if not files:
        print(f"security_table: no test under {args.tests} carries a security mark", file=sys.stderr)
        return 2
    collector = run_pytest(args.tests, files, collect_only=True)
    broken = collector.mark_errors + [f"collection error: {e}" for e in collector.collect_errors]
    if broken:
        print("security_table: " + "\n  ".join(["nothing written:"] + broken), file=sys.stderr)
        return 2
    if not args.measured_only:
        collector.results = run_marked_tests(args.tests, files, args.test_timeout)

    if args.check:
        text = args.doc.read_text() if args.doc.exists() else ""
        problems = doc.check(text, collector.claims, measured)
        problems += doc.check_results(text, collector.claims, collector.results)
        for p in problems:
            print(f"security_table --check: {p}", file=sys.stderr)
        if problems:
            print("security_table --check: run `python tools/security_table.py` to regenerate",
                  file=sys.stderr)
        return 1 if problems else 0

    if args.measured_only:
        data = doc.embedded_data(args.doc.read_text() if args.doc.exists() else "")
        stale = doc.check(doc.render(data), collector.claims, data["measured"]) if data else ["no data"]
        if stale:
            print("security_table --measured-only: " + "; ".join(stale) + ": run `python tools/security_table.py`",
                  file=sys.stderr)
            return 2
        data["measured"] = list(measured)
        args.doc.write_text(doc.render(data))
        print(f"security_table: wrote {rel(args.doc)}: {len(measured)} measured rows; test results of "
              f"{data['meta'].get('date')} ({data['meta'].get('commit')}) kept")
        return 0

    command = "python tools/security_table.py"
    extra = [f"--{k} {shlex.quote(rel(getattr(args, k)))}" for k, default in
             (("tests", ROOT / "test"), ("doc", ROOT / "docs" / "security.md"),
              ("measured", ROOT / "docs" / "security-measured.yaml"))
             if getattr(args, k).resolve() != default]
    meta = {"command": " ".join([command, *extra]), "commit": git_commit(),
            "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")}
    data = doc.make_data(meta, collector.claims, collector.results, measured)
    args.doc.parent.mkdir(parents=True, exist_ok=True)
    args.doc.write_text(doc.render(data))
    not_passed = sorted(t for t, s in data["results"].items() if s != "passed")
    print(f"security_table: wrote {rel(args.doc)}: {len(data['claims'])} cells claimed by "
          f"{len(data['results'])} tests, {len(not_passed)} not passed")
    for t in not_passed:
        print(f"  {data['results'][t]}: {t}")
    return 1 if not_passed else 0


if __name__ == "__main__":
    sys.exit(main())
