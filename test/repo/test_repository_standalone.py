"""The repository stands alone: its tracked files name nothing outside it, and its data-reading
tests pass in a copy of the tracked tree that has no sibling folders."""
import os
import pathlib
import shutil
import subprocess
import sys

import pytest

from experiment_manager.cli import report as report_cli
from experiment_manager.report.reference_data import ReferenceNotFoundError, known_references, reference_path
from experiment_manager.report.thesis_format import import_thesis_csv
from experiment_manager.results.store import ResultStore

ROOT = pathlib.Path(__file__).resolve().parents[2]
#: the tests that read the reference data (they failed in a bare clone when it lived outside)
DATA_TESTS = ["test/experiment_manager/test_experiment_compare.py",
              "test/experiment_manager/test_experiment_report.py",
              "test/experiment_manager/test_experiment_thesis_format.py",
              "test/repo/test_repository_standalone.py::test_references_by_name_from_any_directory",
              "test/repo/test_repository_standalone.py::test_report_compare_takes_a_reference_name"]
# Spelled in pieces so that this file does not match itself.
OUTSIDE = ["..", "/shared"], ["/wo", "rk/"]


def _tracked() -> list:
    out = subprocess.run(["git", "-C", str(ROOT), "ls-files", "-z"], check=True,
                         capture_output=True).stdout
    return [p for p in out.decode().split("\0") if p]


def test_no_tracked_file_names_a_folder_outside_the_repository():
    needles = ["".join(parts).encode() for parts in OUTSIDE]
    hits = []
    for rel in _tracked():
        path = ROOT / rel
        if not path.is_file() or path.is_symlink():
            continue
        data = path.read_bytes()
        for n, line in enumerate(data.splitlines(), 1):
            if any(needle in line for needle in needles):
                hits.append(f"{rel}:{n}: {line[:120].decode(errors='replace')}")
    assert hits == []


def test_data_tests_pass_in_a_copy_with_nothing_beside_it(tmp_path):
    alone = tmp_path / "alone"
    copy = alone / "repo"
    for rel in _tracked():
        src = ROOT / rel
        if src.is_file():
            dst = copy / rel
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst, follow_symlinks=False)
    assert sorted(os.listdir(alone)) == ["repo"]
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTEST")}
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                           *DATA_TESTS], cwd=copy, env=env, capture_output=True, text=True,
                          timeout=600)
    tail = (proc.stdout + proc.stderr)[-3000:]
    assert proc.returncode == 0, tail
    assert " passed" in tail and "failed" not in tail and "error" not in tail.lower(), tail


def test_references_by_name_from_any_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # no data/reference/ here or above: found beside the package
    assert {"thesis-export", "published-code-classical"} <= set(known_references())
    export = pathlib.Path(reference_path("thesis-export"))
    assert export.parent == ROOT / "data" / "reference"
    assert export.read_text().startswith("secondsTaken,numberOfWhites,numberOfBlacks")
    with pytest.raises(ReferenceNotFoundError) as err:
        reference_path("thesis-exprot")
    assert "thesis-exprot" in str(err.value) and "thesis-export" in str(err.value)
    for not_a_name in ("../thesis-export", "thesis-export.csv", "/etc/passwd", ""):
        with pytest.raises(ReferenceNotFoundError):
            reference_path(not_a_name)


def test_a_folder_nearer_the_working_directory_wins(tmp_path, monkeypatch):
    mine = tmp_path / "data" / "reference"
    mine.mkdir(parents=True)
    (mine / "thesis-export.csv").write_text("secondsTaken\n")
    (mine / "my-lab.csv").write_text("secondsTaken\n")
    monkeypatch.chdir(tmp_path)
    assert reference_path("thesis-export") == str(mine / "thesis-export.csv")
    assert "my-lab" in known_references()


def test_report_compare_takes_a_reference_name(tmp_path, capsys):
    res = tmp_path / "res"
    with ResultStore(res) as store:
        for row in import_thesis_csv(reference_path("thesis-export"), warn=False).rows:
            store.append(row)
    assert report_cli.main([str(res), "--compare", "thesis-export", "--out", str(tmp_path / "a"),
                            "-q"]) == 0
    assert "Wilson intervals overlap in 72/72 cells" in capsys.readouterr().out
    assert report_cli.main([str(res), "--compare", "thesis-exprot", "--out", str(tmp_path / "b"),
                            "-q"]) == 2
    err = capsys.readouterr().err
    assert "thesis-exprot" in err and "published-code-classical" in err
