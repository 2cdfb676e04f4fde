#!/usr/bin/env python3
"""``make mutation``: mutation testing (mutmut) of the modules where a silent regression costs
most, each against its own selection of tests; writes docs/testing.md.

    python tools/mutation.py [--only NAME ...] [--budget-s 900]

mutmut edits the source it mutates, so every module is tested in a throw-away copy of the
tree (the working tree is never touched).  A module's run stops after ``--budget-s``; the
mutants not reached by then are reported as not checked.  Surviving mutants are listed with
their diff; tools/mutation_triage.yaml says for each one why it survives (an equivalent
mutant) or which test now kills it, and the report shows that next to it.
"""
from __future__ import annotations

import argparse
import dataclasses
import datetime
import os
import pathlib
import re
import shutil
import subprocess
import sys
import tarfile
import tempfile

import yaml

ROOT = pathlib.Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "testing.md"
TRIAGE = ROOT / "tools" / "mutation_triage.yaml"
STATUSES = ("killed", "survived", "timeout", "suspicious", "skipped", "untested")


@dataclasses.dataclass(frozen=True)
class Module:
    name: str
    path: str          # what mutmut mutates
    tests: tuple       # the tests that must kill its mutants


MODULES = (
    Module("decision rules", "src/epuck_agent/epuck_agent/decision.py",
           ("test/test_agent_decision.py", "test/test_agent_decision_contract.py")),
    Module("revocation", "src/poi_chain/poi_chain/revocation.py",
           ("test/test_controller_revocation.py", "test/test_security_revocation.py",
            "test/test_revocation_mutants.py")),
    Module("agreement", "src/experiment_manager/experiment_manager/stats/agreement.py",
           ("test/test_experiment_results.py",)),
    Module("wire", "src/poi_chain/poi_chain/wire.py",
           ("test/test_security_wire.py", "test/test_chain_shared_decoding.py")),
    Module("contract client and rules", "src/poi_chain/poi_chain/contract/client.py",
           ("test/test_contract_client.py", "test/test_contract_rules_table.py")),
    Module("engines (verify)", "src/poi_chain/poi_chain/engines/",
           ("test/test_chain_poi.py", "test/test_chain_pow_poa.py")),
)


def copy_tree(dest: pathlib.Path) -> None:
    skip = {".git", ".venv", ".ros", ".pytest_cache", "results", "build", "install", "log", ".mutmut-cache"}

    def keep(info: tarfile.TarInfo):
        parts = pathlib.PurePosixPath(info.name).parts  # "./src/x" -> ("src", "x")
        return None if (parts and parts[0] in skip) or "__pycache__" in parts \
            or any(p.startswith(".hypothesis") for p in parts) else info

    archive = dest.parent / "tree.tar"
    with tarfile.open(archive, "w") as tar:
        tar.add(ROOT, arcname=".", filter=keep)
    with tarfile.open(archive) as tar:
        tar.extractall(dest, filter="fully_trusted")
    archive.unlink()


def mutmut(tree: pathlib.Path, *args: str, timeout: float | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mutmut", *args], cwd=tree, capture_output=True,
                          text=True, timeout=timeout)


def run_module(module: Module, budget_s: float) -> dict:
    work = pathlib.Path(tempfile.mkdtemp(prefix="mutation-"))
    tree = work / "tree"
    tree.mkdir()
    try:
        copy_tree(tree)
        # no plugin autoload: seconds a run saved, and these tests need none
        runner = (f"env PYTEST_DISABLE_PLUGIN_AUTOLOAD=1 {sys.executable} -m pytest -x -q -p no:cacheprovider "
                  + " ".join(module.tests))
        started = datetime.datetime.now()
        timed_out = False
        try:
            mutmut(tree, "run", "--paths-to-mutate", module.path, "--runner", runner, "--tests-dir", "test",
                   "--no-progress", timeout=budget_s)
        except subprocess.TimeoutExpired:
            timed_out = True
        took = (datetime.datetime.now() - started).total_seconds()
        ids = {s: [int(i) for i in mutmut(tree, "result-ids", s).stdout.split()] for s in STATUSES}
        survivors = [(i, mutmut(tree, "show", str(i)).stdout.strip()) for i in ids["survived"]]
        return {"module": module, "ids": ids, "survivors": survivors, "took_s": took, "stopped": timed_out}
    finally:
        shutil.rmtree(work, ignore_errors=True)


def diff_key(diff: str) -> str:
    """A survivor's identity across runs: its file and its -/+ lines (ids change with the source)."""
    lines = [l for l in diff.splitlines() if l[:1] in "-+" and not l.startswith(("---", "+++"))]
    path = next((l[4:].strip() for l in diff.splitlines() if l.startswith("--- ")), "")
    return path + "\n" + "\n".join(l.rstrip() for l in lines)


def load_triage() -> dict:
    if not TRIAGE.exists():
        return {}
    rows = yaml.safe_load(TRIAGE.read_text()) or []
    return {r["file"] + "\n" + r["diff"].rstrip("\n"): r for r in rows}


def render(results: list, triage: dict, command: str) -> str:
    out = ["# Testing: mutation score", "",
           "<!-- GENERATED by tools/mutation.py (make mutation); triage in tools/mutation_triage.yaml -->", "",
           f"Generated by `{command}` on {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M UTC} "
           "with mutmut 2.5.1. Each module's mutants run against its own tests (below); a mutant "
           "is killed when a test fails on it. Score = killed / (killed + survived + suspicious); "
           "timed-out mutants count as killed (the tests noticed), `not checked` ones ran out of the "
           "module's time budget.", "",
           "| Module | Tests | Mutants | Killed | Survived | Not checked | Score |", "|---|---|---|---|---|---|---|"]
    for r in results:
        ids = r["ids"]
        killed = len(ids["killed"]) + len(ids["timeout"])
        survived = len(ids["survived"]) + len(ids["suspicious"])
        total = sum(len(v) for v in ids.values())
        unchecked = len(ids["untested"]) + len(ids["skipped"])
        score = f"{100 * killed / (killed + survived):.1f} %" if killed + survived else "-"
        m = r["module"]
        out.append(f"| {m.name} (`{m.path}`) | {', '.join(f'`{t}`' for t in m.tests)} | {total} | {killed} | "
                   f"{survived} | {unchecked}{' (budget)' if r['stopped'] else ''} | {score} |")
    skipped = [m for m in MODULES if m.name not in {r["module"].name for r in results}]
    if skipped:
        out += ["", "Not run for this report (`make mutation` runs them): "
                + ", ".join(f"{m.name} (`{m.path}`)" for m in skipped) + "."]
    out += ["", "The contract's rules are tested by mutation too: `test/test_contract_mutants.py` "
            "(in `make mutation`) compiles every broken contract of `test/data/strobel_mutants.yaml` "
            "and shows that `test/test_contract_rules_table.py` fails on each.", "",
            "## Surviving mutants", ""]
    for r in results:
        if not r["survivors"]:
            continue
        out += [f"### {r['module'].name}", ""]
        for i, diff in r["survivors"]:
            t = triage.get(diff_key(diff))
            verdict = f"**{t['verdict']}**: {t['why']}" if t else "**not triaged yet**"
            body = [l for l in diff.splitlines() if l[:1] in "-+@" and not l.startswith(("---", "+++"))]
            out += [f"- mutant {i}: {verdict}", "", "  ```diff", *[f"  {l}" for l in body], "  ```", ""]
    return "\n".join(out).rstrip() + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", nargs="*", metavar="NAME", help="modules whose name contains one of these")
    ap.add_argument("--budget-s", type=float, default=900, help="time budget per module (s)")
    ap.add_argument("--doc", type=pathlib.Path, default=DOC)
    args = ap.parse_args(argv)
    chosen = [m for m in MODULES if not args.only or any(o in m.name for o in args.only)]
    results = []
    for m in chosen:
        r = run_module(m, args.budget_s)
        ids = r["ids"]
        print(f"{m.name}: " + ", ".join(f"{len(v)} {k}" for k, v in ids.items() if v)
              + f" in {r['took_s']:.0f} s" + (" (budget reached)" if r["stopped"] else ""), flush=True)
        results.append(r)
    command = "python tools/mutation.py" + (" --only " + " ".join(repr(o) for o in args.only) if args.only else "") \
        + (f" --budget-s {args.budget_s:g}" if args.budget_s != 900 else "")
    text = render(results, load_triage(), command)
    args.doc.write_text(text)
    untriaged = text.count("**not triaged yet**")
    print(f"wrote {args.doc}: {untriaged} surviving mutant(s) not triaged")
    return 0


if __name__ == "__main__":
    sys.exit(main())
