#!/usr/bin/env python3
"""``make mutation``: mutation testing (mutmut) of the modules where a silent regression costs
most, each against its own selection of tests; writes docs/testing.md.

    python tools/mutation.py [--only NAME ...] [--budget-s 900] [--render-only]

mutmut edits the source it mutates, so every module is tested in a throw-away copy of the
tree (the working tree is never touched).  A module's run stops after ``--budget-s``; the
mutants not reached by then are reported as not checked.  Surviving mutants are listed with
their diff; tools/mutation_triage.yaml says for each one why it survives (an equivalent
mutant) or which test now kills it, and the report shows that next to it.

Each module's last measurement (its counts, survivors, tests and the command that made it) is
kept in tools/mutation_results.yaml, so ``--only`` re-measures some modules and the report
still shows every module, each with the command and date of its own measurement.
"""
from __future__ import annotations

import argparse
import dataclasses
import datetime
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
RESULTS = ROOT / "tools" / "mutation_results.yaml"
STATUSES = ("killed", "survived", "timeout", "suspicious", "skipped", "untested")


@dataclasses.dataclass(frozen=True)
class Module:
    name: str
    path: str          # what mutmut mutates (files joined by commas)
    tests: tuple       # the tests that must kill its mutants
    scope: tuple = ()  # if given, only mutants inside functions of these names are run


# The validating side of the consensus engines: what decides whether a received block is
# accepted.  Mining (prepare, seal, the nonce search) is left out of their mutation run.
VERIFY_SCOPE = ("verify", "verify_seal", "check_header_standalone", "_check_identity",
                "signer_limit_violation", "_check_poi_extra", "_check_poa_extra", "poi_difficulty",
                "target_gap", "noise", "_slot", "_offset_of", "priority_offset", "thesis_code_offset",
                "pow_digest", "in_turn_signer", "expected_difficulty", "recently_signed")


MODULES = (
    Module("decision rules", "src/epuck_agent/epuck_agent/decision.py",
           ("test/epuck_agent/test_agent_decision.py", "test/epuck_agent/test_agent_decision_contract.py")),
    Module("revocation", "src/poi_chain/poi_chain/revocation.py",
           ("test/swarm_controller/test_controller_revocation.py", "test/poi_chain/test_security_revocation.py",
            "test/poi_chain/test_revocation_mutants.py")),
    # test_agreement_mutants.py pins every criterion, ordering, table and CSV column on summaries
    # built by hand, in about a second; of test_experiment_compare.py the two quickest (the
    # tolerance edges, and the hand-made data through one report); the others render a report
    # each (7 s) for what those check already, and the thesis export takes 76 s
    Module("agreement", "src/experiment_manager/experiment_manager/stats/agreement.py",
           ("test/experiment_manager/test_agreement_mutants.py",
            "test/experiment_manager/test_experiment_compare.py::test_median_tolerance_edges",
            "test/experiment_manager/test_experiment_compare.py::test_pooled_tolerances_orderings_and_summary")),
    Module("wire", "src/poi_chain/poi_chain/wire.py",
           ("test/poi_chain/test_wire_mutants.py", "test/poi_chain/test_security_wire.py",
            "test/poi_chain/test_chain_shared_decoding.py")),
    # test_contract_rules_table.py takes 80 s (every hand-worked case on the EVM) and checks the
    # compiled contract, whose own mutants test_contract_mutants.py runs; the client's calldata,
    # decoders and pure-Python rule mirrors are what these tests pin (the mirrors against the EVM)
    Module("contract client and rules", "src/poi_chain/poi_chain/contract/client.py",
           ("test/poi_chain/test_contract_client.py", "test/poi_chain/test_contract_client_mutants.py",
            "test/poi_chain/test_contract_native.py::test_dmmd_majority_of_all_current_opinions",
            "test/poi_chain/test_contract_native.py::test_dmmd_tie_keeps_own",
            "test/poi_chain/test_contract_native.py::test_dmvd_and_dc_with_one_other_robot",
            "test/poi_chain/test_contract_native.py::test_alone_keeps_own",
            "test/poi_chain/test_contract_native.py::test_pseudo_random_other_matches_reference",
            "test/poi_chain/test_contract_strobel.py::test_no_votes_in_stable_block_keeps_own",
            "test/poi_chain/test_contract_strobel.py::test_dmmd_majority_of_two_samples_plus_own",
            "test/poi_chain/test_contract_strobel.py::test_rules_match_reference_over_mixed_votes")),
    Module("engines (verify)", "src/poi_chain/poi_chain/engines/poi.py,src/poi_chain/poi_chain/engines/pow.py,"
           "src/poi_chain/poi_chain/engines/poa.py",
           ("test/poi_chain/test_engines_mutants.py", "test/poi_chain/test_poi_offset_rule.py",
            "test/poi_chain/test_chain_poi.py", "test/poi_chain/test_chain_pow_poa.py"), scope=VERIFY_SCOPE),
)

# mutmut imports mutmut_config from its working directory: the copy gets one that skips the
# mutants outside a module's scope (reported as outside the scope, not as survivors)
SCOPE_CONFIG = """import ast, functools

SCOPE = {scope!r}


@functools.lru_cache(maxsize=None)
def _lines(filename):
    tree = ast.parse(open(filename).read())
    return frozenset(n for f in ast.walk(tree)
                     if isinstance(f, (ast.FunctionDef, ast.AsyncFunctionDef)) and f.name in SCOPE
                     for n in range(f.lineno, f.end_lineno + 1))


def pre_mutation(context):
    if context.current_line_index + 1 not in _lines(context.filename):
        context.skip = True
"""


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
        if module.scope:
            (tree / "mutmut_config.py").write_text(SCOPE_CONFIG.format(scope=tuple(module.scope)))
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
        survivors = [{"id": i, "diff": mutmut(tree, "show", str(i)).stdout.strip()} for i in ids["survived"]]
        return {"name": module.name, "path": module.path, "tests": list(module.tests), "scope": list(module.scope),
                "counts": {s: len(v) for s, v in ids.items()}, "survivors": survivors,
                "took_s": round(took), "stopped": timed_out}
    finally:
        shutil.rmtree(work, ignore_errors=True)


def load_results() -> dict:
    """The last measurement of each module, by name."""
    if not RESULTS.exists():
        return {}
    return {r["name"]: r for r in yaml.safe_load(RESULTS.read_text()) or []}


class _BlockDumper(yaml.SafeDumper):
    """Diffs as literal blocks, so the file reads like the diffs it holds."""


_BlockDumper.add_representer(
    str, lambda d, v: d.represent_scalar("tag:yaml.org,2002:str", v, style="|" if "\n" in v else None))


def save_results(results: dict) -> None:
    order = [m.name for m in MODULES]
    rows = sorted(results.values(), key=lambda r: order.index(r["name"]) if r["name"] in order else len(order))
    RESULTS.write_text("# GENERATED by tools/mutation.py: each module's last measurement (rendered into "
                       "docs/testing.md)\n" + yaml.dump(rows, Dumper=_BlockDumper, sort_keys=False, width=110))


def diff_key(diff: str) -> str:
    """A survivor's identity across runs: its file and its -/+ lines (ids change with the source)."""
    lines = [line for line in diff.splitlines() if line[:1] in "-+" and not line.startswith(("---", "+++"))]
    path = next((line[4:].strip() for line in diff.splitlines() if line.startswith("--- ")), "")
    return path + "\n" + "\n".join(line.rstrip() for line in lines)


def load_triage() -> dict:
    if not TRIAGE.exists():
        return {}
    rows = yaml.safe_load(TRIAGE.read_text()) or []
    # ``hunk`` (the diff's first line number) tells apart two mutants with the same -/+ lines
    return {r["file"] + "\n" + r["diff"].rstrip("\n") + (f"\n@{r['hunk']}" if "hunk" in r else ""): r
            for r in rows}


def triage_of(diff: str, triage: dict):
    hunk = re.search(r"^@@ -(\d+)", diff, flags=re.M)
    return triage.get(diff_key(diff) + f"\n@{hunk.group(1)}" if hunk else "") or triage.get(diff_key(diff))


def render(results: list, triage: dict) -> str:
    out = ["# Testing: mutation score", "",
           "<!-- GENERATED by tools/mutation.py (make mutation); triage in tools/mutation_triage.yaml, "
           "measurements in tools/mutation_results.yaml -->", "",
           "Mutation testing with mutmut 2.5.1 (`make mutation` runs every module; `python tools/mutation.py "
           "--only NAME` re-measures one). Each module's mutants run against its own tests (below); a "
           "mutant is killed when a test fails on it. Score = killed / (killed + survived); "
           "timed-out and suspicious mutants (the tests failed, slowly) count as killed, "
           "`not checked` ones ran out of the module's time budget. Each row names the command "
           "that measured it.", "",
           "| Module | Tests | Mutants | Killed | Survived | Not checked | Score | Measured by |",
           "|---|---|---|---|---|---|---|---|"]
    for r in results:
        c = r["counts"]
        # mutmut's "suspicious": the tests failed, but slowly (a loaded machine, or a slower mutant)
        killed = c.get("killed", 0) + c.get("timeout", 0) + c.get("suspicious", 0)
        survived = c.get("survived", 0)
        unchecked = c.get("untested", 0)
        total = killed + survived + unchecked  # mutants outside the module's scope not counted
        score = f"{100 * killed / (killed + survived):.1f} %" if killed + survived else "-"
        where = ", ".join(f"`{p}`" for p in r["path"].split(","))
        if r.get("scope"):
            where += (f"; only the functions {', '.join(f'`{f}`' for f in r['scope'])} "
                      f"({c.get('skipped', 0)} mutants outside them skipped before the budget ran out; "
                      "`not checked` counts the rest the budget left, in these functions or not)")
        out.append(f"| {r['name']} ({where}) | {', '.join(f'`{t}`' for t in r['tests'])} | {total} | "
                   f"{killed} | {survived} | {unchecked}{' (budget)' if r['stopped'] else ''} | {score} | "
                   f"`{r['command']}`, {r['date']}" + (f", {r['took_s']} s" if r.get("took_s") else "") + " |")
    skipped = [m for m in MODULES if m.name not in {r["name"] for r in results}]
    if skipped:
        out += ["", "Not measured yet (`make mutation` runs them): "
                + ", ".join(f"{m.name} (`{m.path}`)" for m in skipped) + "."]
    out += ["", "The contract's rules are tested by mutation too: `test/poi_chain/test_contract_mutants.py` "
            "(in `make mutation`) compiles every broken contract of `test/data/strobel_mutants.yaml` "
            "and shows that `test/poi_chain/test_contract_rules_table.py` fails on each.", "",
            "## Surviving mutants", "",
            "Each survivor of the measurement above, with its triage: `killed by` names the test "
            "written for it since (checked by applying the mutant to a copy of the tree), "
            "`equivalent` says why no input tells it from the original.", ""]
    for r in results:
        if not r["survivors"]:
            continue
        out += [f"### {r['name']}", ""]
        for sv in r["survivors"]:
            t = triage_of(sv["diff"], triage)
            verdict = f"**{t['verdict']}**: {t['why']}" if t else "**not triaged yet**"
            body = [line for line in sv["diff"].splitlines()
                    if line[:1] in "-+@" and not line.startswith(("---", "+++"))]
            out += [f"- mutant {sv['id']}: {verdict}", "", "  ```diff", *[f"  {line}" for line in body], "  ```", ""]
    return "\n".join(out).rstrip() + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", nargs="*", metavar="NAME", help="modules whose name contains one of these")
    ap.add_argument("--budget-s", type=float, default=900, help="time budget per module (s)")
    ap.add_argument("--doc", type=pathlib.Path, default=DOC)
    ap.add_argument("--render-only", action="store_true",
                    help="run nothing: rewrite the report from the stored measurements (after a triage edit)")
    args = ap.parse_args(argv)
    chosen = [m for m in MODULES if not args.only or any(o in m.name for o in args.only)]
    command = "python tools/mutation.py" + (" --only " + " ".join(repr(o) for o in args.only) if args.only else "") \
        + (f" --budget-s {args.budget_s:g}" if args.budget_s != 900 else "")
    for m in [] if args.render_only else chosen:
        r = run_module(m, args.budget_s)
        r["command"] = command
        r["date"] = f"{datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M UTC}"
        print(f"{m.name}: " + ", ".join(f"{n} {k}" for k, n in r["counts"].items() if n)
              + f" in {r['took_s']} s" + (" (budget reached)" if r["stopped"] else ""), flush=True)
        stored = load_results()  # read now: another module may have been measured meanwhile
        stored[m.name] = r
        save_results(stored)  # a later module's failure keeps this one's measurement
    # a module whose file moved since it was measured is measured again, not shown under its old path
    stored = load_results()
    current = {m.name: m.path for m in MODULES}
    shown = [stored[m.name] for m in MODULES if m.name in stored and stored[m.name]["path"] == current[m.name]]
    text = render(shown, load_triage())
    args.doc.write_text(text)
    untriaged = text.count("**not triaged yet**")
    print(f"wrote {args.doc}: {untriaged} surviving mutant(s) not triaged")
    return 0


if __name__ == "__main__":
    sys.exit(main())
