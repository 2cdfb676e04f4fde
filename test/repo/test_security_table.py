"""docs/security.md is generated from the tests' security marks and stays in step with them.

The first test asks the generator whether the committed document still holds: it runs the
marked tests (in a child interpreter) and fails unless the marks match the document, every
marked test passed in this run and the document records them as passed. The others run the
generator for real on a small test directory of their own, with a test that passes and one
that fails, to show that a failed or crashed test can only ever appear as FAILED, and that a
stale or hand-edited document, a broken mark and a broken measured file are caught.
"""
import os
import pathlib
import shutil
import subprocess
import sys
import textwrap

import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[2] / "tools"))
import security_doc as doc

ROOT = pathlib.Path(__file__).resolve().parents[2]
TOOL = ROOT / "tools" / "security_table.py"

MARK = "@pytest.mark." + "security"  # spelt apart: this file carries no mark itself


def run_tool(*args, plugins: bool = False):
    # the small suites below need no pytest plugins; loading them costs seconds a run
    env = dict(os.environ) if plugins else dict(os.environ, PYTEST_DISABLE_PLUGIN_AUTOLOAD="1")
    return subprocess.run([sys.executable, str(TOOL), *map(str, args)], capture_output=True,
                          text=True, timeout=1800, cwd=ROOT, env=env)


def test_docs_security_md_matches_the_marks():
    proc = run_tool("--check", plugins=True)
    assert proc.returncode == 0, proc.stderr[-4000:]


@pytest.fixture
def suite(tmp_path):
    """A test directory with a passing, a failing and a parametrized marked test."""
    return make_suite(tmp_path)


def make_suite(tmp_path, with_broken: bool = True):
    tests = tmp_path / "tests"
    tests.mkdir()
    (tests / "test_attacks.py").write_text(textwrap.dedent(f"""\
        import pytest

        {MARK}(finding="2", attack="junk orphan", engine="poi", outcome="rejected: rule `wrong_author`")
        def test_holds():
            assert sum([1, 1]) == 2

        {MARK}(finding="2", attack="junk orphan", engine="pow", outcome="rejected: rule `pow_target`")
        def test_broken():
            assert sum([1, 1]) == 3

        {MARK}(finding="5", attack="equivocation", outcome={{"poi": "rule `equivocation`",
                                                              "poa": "rule `equivocation` too"}})
        @pytest.mark.parametrize("engine", ["poi", "poa"])
        def test_per_engine(engine):
            assert engine in ("poi", "poa")

        def test_unmarked_is_not_run():
            raise AssertionError("only marked tests run")
        """))
    if not with_broken:
        src = tests / "test_attacks.py"
        src.write_text(src.read_text().replace("assert sum([1, 1]) == 3", "assert sum([1, 1]) == 2"))
    measured = tmp_path / "measured.yaml"
    measured.write_text("measured: []\n")
    return tests, tmp_path / "security.md", measured


@pytest.fixture(scope="module")
def generated_once(tmp_path_factory):
    """The suite, generated once: (directory, generator run)."""
    base = tmp_path_factory.mktemp("generated")
    proc = generate(make_suite(base))
    return base, proc


@pytest.fixture
def generated(generated_once, tmp_path):
    """A private copy of the generated suite (tests may edit it)."""
    base, proc = generated_once
    shutil.copytree(base, tmp_path, dirs_exist_ok=True)
    return (tmp_path / "tests", tmp_path / "security.md", tmp_path / "measured.yaml"), proc


def generate(suite):
    tests, out, measured = suite
    return run_tool("--tests", tests, "--doc", out, "--measured", measured)


def check(suite):
    tests, out, measured = suite
    return run_tool("--check", "--tests", tests, "--doc", out, "--measured", measured)


def problems(proc):
    """What ``--check`` found wrong, one line each."""
    prefix = "security_table --check: "
    return [line[len(prefix):] for line in proc.stderr.splitlines()
            if line.startswith(prefix) and "to regenerate" not in line]


BROKEN_FAILS = "tests/test_attacks.py::test_broken did not pass in this run: failed"


def row(text, attack):
    (line,) = [cand for cand in text.splitlines() if cand.startswith("| ") and f"| {attack} |" in cand]
    return [c.strip() for c in line.strip("|").split(" | ")]


def test_a_failed_test_shows_failed_in_its_cell(generated):
    suite, proc = generated
    assert proc.returncode == 1, proc.stdout + proc.stderr  # one claimed test failed
    text = suite[1].read_text()
    cols = ["finding", "attack", *doc.ENGINES, "proved by"]
    orphan = dict(zip(cols, row(text, "junk orphan")))
    assert orphan["poi"] == "rejected: rule `wrong_author`"
    assert orphan["pow"].startswith("**FAILED**") and "`pow_target`" in orphan["pow"]
    assert orphan["poa"] == "" and orphan["all"] == ""
    equivocation = dict(zip(cols, row(text, "equivocation")))
    assert equivocation["poi"] == "rule `equivocation`"
    assert equivocation["poa"] == "rule `equivocation` too"
    assert "(2 cases)" in equivocation["proved by"]
    assert "test_unmarked_is_not_run" not in text
    assert "test_broken`: failed" in text
    proc = check(suite)  # what was just written is current, but one test it claims fails
    assert proc.returncode == 1 and problems(proc) == [BROKEN_FAILS], proc.stderr


def test_hand_edits_and_stale_marks_are_caught(generated):
    suite, _proc = generated
    tests, out, measured = suite
    good = out.read_text()
    out.write_text(good.replace("**FAILED** (claimed: rejected: rule `pow_target`)",
                                "rejected: rule `pow_target`"))
    proc = check(suite)
    assert proc.returncode == 1 and "differs from what its own data renders" in proc.stderr

    out.write_text(good)
    src = tests / "test_attacks.py"
    src.write_text(src.read_text().replace('engine="pow", outcome="rejected: rule `pow_target`"',
                                           'engine="pow", outcome="rejected: rule `bad_vanity`"'))
    proc = check(suite)
    assert proc.returncode == 1
    assert "new claim not in docs/security.md" in proc.stderr and "bad_vanity" in proc.stderr
    assert "no mark claims now" in proc.stderr and "pow_target" in proc.stderr


def test_a_broken_mark_writes_nothing(suite):
    tests, out, _measured = suite
    (tests / "test_typo.py").write_text(textwrap.dedent(f"""\
        {MARK}(finding="1", attack="x", engine="pos", outcome="y")
        def test_typo():
            pass
        """).replace("@", "import pytest\n@", 1))
    proc = generate(suite)
    assert proc.returncode == 2 and not out.exists()
    assert "engine 'pos' is not one of" in proc.stderr and "test_typo.py::test_typo" in proc.stderr


def test_a_hanging_test_is_failed_not_waited_for(tmp_path):
    tests = tmp_path / "tests"
    tests.mkdir()
    (tests / "test_hang.py").write_text(textwrap.dedent(f"""\
        import pytest

        {MARK}(finding="2", attack="request flood", engine="all", outcome="served")
        def test_loops_for_ever():
            t = 0
            while t >= 0:
                t += 1
        """))
    out = tmp_path / "security.md"
    proc = run_tool("--tests", tests, "--doc", out, "--measured", tmp_path / "none.yaml",
                    "--test-timeout", 2)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert row(out.read_text(), "request flood")[5] == "**FAILED** (claimed: served)"


ONE_MEASURED_ROW = textwrap.dedent("""\
    measured:
      - attack: junk orphan flood
        engine: poi
        measured: 0 own transactions delayed over 300 s
        command: ros2 run experiment_manager sweep --config attack.yaml --out results/a
        finding: 2
    """)


def test_measured_rows_are_rendered_and_tracked(tmp_path):
    suite = make_suite(tmp_path, with_broken=False)
    tests, out, measured = suite
    measured.write_text(ONE_MEASURED_ROW)
    generate(suite)
    text = out.read_text()
    section = text[text.index("## Measured"):]
    cells = row(section, "junk orphan flood")
    assert cells[2:4] == ["poi", "0 own transactions delayed over 300 s"]
    assert cells[4] == "`ros2 run experiment_manager sweep --config attack.yaml --out results/a`"
    assert check(suite).returncode == 0
    measured.write_text("measured: []\n")
    proc = check(suite)
    assert proc.returncode == 1 and "security-measured.yaml changed" in proc.stderr
    measured.write_text("measured:\n  - attack: x\n    engine: poi\n")
    proc = generate(suite)
    assert proc.returncode == 2 and "missing ['measured', 'command']" in proc.stderr


@pytest.mark.parametrize("kwargs, params, problem", [
    (dict(attack="a", outcome="o"), {}, "missing finding="),
    (dict(finding="1", attack="a", engine="pos", outcome="o"), {}, "engine 'pos' is not one of"),
    (dict(finding="1", attack="a", engine=["poi", "poi"], outcome="o"), {}, "twice"),
    (dict(finding="1", attack="a", outcome="o"), {}, "names 'engine' which is no parameter"),
    (dict(finding="1", attack="a", engine="poi", outcome={"pow": "o"}), {}, "no entry for engine 'poi'"),
    (dict(finding="1", attack="a", engine="poi", outcome={"poi": "o", "pos": "x"}), {},
     "unknown engine(s) ['pos']"),
    (dict(finding="1", attack="", engine="poi", outcome="o"), {}, "attack must be a non-empty string"),
    (dict(finding="1", attack="a", engine="poi", outcome="o", severity="high"), {}, "unknown argument"),
    (dict(finding=True, attack="a", engine="poi", outcome="o"), {}, "finding must be"),
])
def test_bad_marks_are_named(kwargs, params, problem):
    with pytest.raises(doc.SecurityMarkError) as info:
        doc.claims_from_mark("t.py::test_x", (), kwargs, params)
    assert problem in info.value.problem and "t.py::test_x" in str(info.value)


def test_marks_fill_parameters_and_split_engines():
    claims = doc.claims_from_mark("t.py::test_x[pow-7]", (), dict(
        finding="3", attack="grind {tries} tries", engine=["{engine}", "all"],
        outcome={"pow": "costs {tries} solutions", "all": "n/a"}), {"engine": "pow", "tries": 7})
    assert claims == [doc.Claim("3", "grind 7 tries", "pow", "costs 7 solutions", "t.py::test_x[pow-7]"),
                      doc.Claim("3", "grind 7 tries", "all", "n/a", "t.py::test_x[pow-7]")]


def test_measured_only_keeps_the_recorded_results_and_refuses_stale_marks(generated):
    """New measured rows without rerunning the tests: the recorded outcomes (a FAILED cell
    too) and their date stay; once a mark changed, the tests must run again."""
    suite, _proc = generated
    tests, out, measured = suite
    before = doc.embedded_data(out.read_text())
    measured.write_text(ONE_MEASURED_ROW)
    proc = run_tool("--measured-only", "--tests", tests, "--doc", out, "--measured", measured)
    assert proc.returncode == 0, proc.stderr
    after = doc.embedded_data(out.read_text())
    assert after["results"] == before["results"] and after["meta"] == before["meta"]
    assert "FAILED" in out.read_text() and row(out.read_text(), "junk orphan flood")[3].startswith("0 own")
    assert problems(check(suite)) == [BROKEN_FAILS]
    src = tests / "test_attacks.py"
    src.write_text(src.read_text().replace("rule `pow_target`", "rule `bad_vanity`"))
    kept = out.read_text()
    proc = run_tool("--measured-only", "--tests", tests, "--doc", out, "--measured", measured)
    assert proc.returncode == 2 and "new claim" in proc.stderr and out.read_text() == kept


@pytest.mark.parametrize("crash", ["os.abort()", "os.kill(os.getpid(), signal.SIGSEGV)"])
def test_a_marked_test_that_crashes_is_not_proved(tmp_path, crash):
    """The document was made while the test passed; now the test kills the interpreter. The
    check runs it, sees it die and fails, naming it; a new document shows it FAILED."""
    suite = make_suite(tmp_path, with_broken=False)
    tests, out, _measured = suite
    assert generate(suite).returncode == 0
    assert check(suite).returncode == 0  # all passed, and the document says so
    src = tests / "test_attacks.py"
    src.write_text("import os\nimport signal\n" + src.read_text().replace(
        "assert sum([1, 1]) == 2\n", f"{crash}\n", 1))
    proc = check(suite)
    assert proc.returncode == 1, proc.stderr
    assert "tests/test_attacks.py::test_holds did not pass in this run: crashed" in problems(proc)
    assert "docs/security.md records tests/test_attacks.py::test_holds as passed, this run: crashed" \
        in problems(proc)
    assert generate(suite).returncode == 1
    cells = row(out.read_text(), "junk orphan")
    assert cells[2].startswith("**FAILED**") and "test_holds`: crashed" in out.read_text()
    assert cells[3] == "rejected: rule `pow_target`"  # the tests after the crash still ran
