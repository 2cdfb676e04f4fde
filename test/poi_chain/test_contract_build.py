"""Decision contract compilation: from source, reproducible, shipped-artifact handling, build hook."""
import functools
import hashlib
import json
import pathlib
import re
import shutil
import subprocess
import sys

import pytest

from poi_chain.contract import build, constants as C

PKG_ROOT = pathlib.Path(build.__file__).resolve().parents[2]       # src/poi_chain


@functools.lru_cache(maxsize=None)
def compiled(mode):
    return build.compile_contract(mode)


@pytest.fixture
def fresh_cache(monkeypatch, tmp_path):
    """Empty shipped-artifact dir (returned) and an empty on-disk compile cache (tmp/cache)."""
    build.load_artifact.cache_clear()
    shipped = tmp_path / "shipped"
    shipped.mkdir()
    monkeypatch.setattr(build, "ARTIFACT_DIR", shipped)
    monkeypatch.setenv(build.CACHE_ENV, str(tmp_path / "cache"))
    yield shipped
    build.load_artifact.cache_clear()


@pytest.mark.parametrize("mode", build.MODES)
def test_compile_is_reproducible(mode):
    a, b = build.compile_contract(mode), build.compile_contract(mode)
    assert a == b
    assert a.bytecode and a.runtime_bytecode and a.abi
    assert a.evm_version == "london"
    assert a.source_sha256 == hashlib.sha256(build.source_path(mode).read_bytes()).hexdigest()
    assert a.runtime_bytecode in a.bytecode                        # init code = stub + runtime
    assert build.Artifact.from_json(a.to_json()) == a


def test_cli_writes_identical_artifacts(tmp_path):
    """A separate process (the CLI) produces the same bytes as an in-process compile."""
    subprocess.run([sys.executable, "-m", "poi_chain.contract.build", "--out", str(tmp_path)], check=True,
                   cwd=PKG_ROOT, capture_output=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["economy.json", "native.json", "strobel.json"]
    for mode in build.MODES:
        text = (tmp_path / f"{mode}.json").read_text()
        assert text == compiled(mode).to_json()
        doc = json.loads(text)
        assert doc["evm_version"] == "london" and doc["compiler"] == "vyper"


def test_unknown_mode():
    with pytest.raises(ValueError):
        build.load_artifact("pow")


def test_load_artifact_prefers_matching_shipped_json(fresh_cache):
    art = compiled("native")
    marked = build.Artifact(**{**art.__dict__, "compiler_version": "shipped-marker"})
    (fresh_cache / "native.json").write_text(marked.to_json())
    got = build.load_artifact("native")
    assert got.compiler_version == "shipped-marker"
    assert build.load_artifact("native") is got                     # cached per process


def test_load_artifact_recompiles_stale_json(fresh_cache):
    import vyper
    art = compiled("strobel")
    stale = build.Artifact(**{**art.__dict__, "source_sha256": "0" * 64, "runtime_bytecode": b"\x00"})
    (fresh_cache / "strobel.json").write_text(stale.to_json())
    got = build.load_artifact("strobel")
    assert got.runtime_bytecode == art.runtime_bytecode and got.compiler_version == vyper.__version__
    (fresh_cache / "native.json").write_text("{not json")
    assert build.load_artifact("native") == compiled("native")


def test_disk_cache_avoids_recompiling(fresh_cache, monkeypatch):
    first = build.load_artifact("native")                            # compiles, writes the cache
    cached = list((fresh_cache.parent / "cache").iterdir())
    assert len(cached) == 1 and cached[0].name.startswith("native-")
    build.load_artifact.cache_clear()

    def no_compile(mode):
        raise AssertionError("should have come from the disk cache")
    monkeypatch.setattr(build, "compile_contract", no_compile)
    assert build.load_artifact("native") == first
    monkeypatch.setenv(build.CACHE_ENV, "")                          # disabled -> must compile
    build.load_artifact.cache_clear()
    with pytest.raises(AssertionError):
        build.load_artifact("native")


def test_constants_agree_with_vyper_source():
    for mode in build.MODES:
        src = build.source_path(mode).read_text()
        found = dict(re.findall(r"^([A-Z_0-9]+): constant\(uint\d+\) = (\d+)\s*(?:#.*)?$", src, re.M))
        assert found, mode
        for name, value in found.items():
            ours = {"NO_COLOUR": C.NO_COLOUR}.get(name, getattr(C, name, None))
            assert ours is not None, (mode, name)
            assert ours == int(value), (mode, name)


def test_setup_py_build_py_writes_artifacts(tmp_path):
    """The package build (pip / colcon run setup.py build_py) compiles the artifacts into the build dir."""
    pytest.importorskip("vyper")
    pkg = tmp_path / "poi_chain"
    shutil.copytree(PKG_ROOT, pkg, ignore=shutil.ignore_patterns("build", "*.egg-info", "__pycache__", "artifacts"))
    out = tmp_path / "lib"
    r = subprocess.run([sys.executable, "setup.py", "-q", "build_py", "--build-lib", str(out)],
                       cwd=pkg, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    for mode in build.MODES:
        path = out / "poi_chain" / "contract" / "artifacts" / f"{mode}.json"
        assert build.Artifact.from_json(path.read_text()) == compiled(mode)
        assert (out / "poi_chain" / "contract" / f"{mode}.vy").exists()
