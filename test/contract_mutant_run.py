"""Run test/poi_chain/test_contract_rules_table.py against broken versions of strobel.vy (one process).

    python test/contract_mutant_run.py MUTANTS.yaml

For each mutant of the YAML list (id, old, new) the source is patched in memory, compiled by
vyper (the artifact loader sees a source it has no artifact for), and the rules table runs
with -x; one JSON line per mutant: its id, whether it compiled, and pytest's exit code.
"""
from __future__ import annotations

import json
import pathlib
import sys

import pytest
import yaml

HERE = pathlib.Path(__file__).resolve().parent
for pkg in sorted((HERE.parent / "src").iterdir()):
    if (pkg / "setup.py").exists() and str(pkg) not in sys.path:
        sys.path.insert(0, str(pkg))


def main(argv) -> int:
    from poi_chain.contract import build, client  # once the source tree is first on sys.path

    mutants = yaml.safe_load(pathlib.Path(argv[1]).read_text())
    original = build.source_bytes

    for m in mutants:
        src = original("strobel").decode()
        assert src.count(m["old"]) == 1, f"mutant {m['id']}: its text occurs {src.count(m['old'])} times"
        mutated = src.replace(m["old"], m["new"]).encode()
        build.source_bytes = lambda mode, _m=mutated: _m if mode == "strobel" else original(mode)
        build.load_artifact.cache_clear()
        client._certified_runtime.cache_clear()
        try:
            build.compile_contract("strobel")
            compiled = True
        except Exception as exc:  # a mutant that does not compile proves nothing
            compiled, code = False, f"{type(exc).__name__}: {exc}"[:300]
        if compiled:
            code = int(pytest.main(["-x", "-q", "-p", "no:cacheprovider", "--no-header",
                                    str(HERE / "poi_chain" / "test_contract_rules_table.py")]))
        print(json.dumps({"id": m["id"], "compiled": compiled, "pytest_exit": code}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
