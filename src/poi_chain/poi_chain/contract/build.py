"""Compile the decision contracts from their Vyper source (never a downloaded binary).

    python -m poi_chain.contract.build --out DIR [--mode strobel|native ...]

writes ``DIR/<mode>.json`` (default DIR: the ``artifacts/`` folder next to this file).

This module depends on the standard library and ``vyper`` only, so that ``setup.py``
can load it by file path during ``build_py`` without importing the package.
"""
from __future__ import annotations

import argparse
import dataclasses
import functools
import hashlib
import json
import os
import pathlib
import sys
from typing import Any, Dict, List, Sequence

MODES = ("strobel", "native", "economy")
EVM_VERSION = "london"            # must match the VM: LondonVM has no PUSH0
OPTIMIZE = "gas"
HERE = pathlib.Path(__file__).resolve().parent
ARTIFACT_DIR = HERE / "artifacts"
ARTIFACT_FORMAT = 2  # 2: storage_slots (the compiler's storage layout)
#: environment variable: directory of the on-disk compile cache ("" disables it);
#: default ``$XDG_CACHE_HOME/poi_chain/contracts`` (``~/.cache/...``)
CACHE_ENV = "POI_CONTRACT_CACHE"


@dataclasses.dataclass(frozen=True)
class Artifact:
    mode: str
    abi: List[Dict[str, Any]]
    bytecode: bytes               # init code (deploy transaction data)
    runtime_bytecode: bytes       # code stored at the contract address
    source_sha256: str            # hex sha256 of the .vy source bytes
    compiler_version: str
    evm_version: str = EVM_VERSION
    #: storage variable -> its slot, from the compiler's layout (reads without executing a getter)
    storage_slots: Dict[str, int] = dataclasses.field(default_factory=dict)

    def to_json(self) -> str:
        doc = {
            "format": ARTIFACT_FORMAT,
            "mode": self.mode,
            "compiler": "vyper",
            "compiler_version": self.compiler_version,
            "evm_version": self.evm_version,
            "optimize": OPTIMIZE,
            "source_sha256": self.source_sha256,
            "abi": self.abi,
            "bytecode": "0x" + self.bytecode.hex(),
            "runtime_bytecode": "0x" + self.runtime_bytecode.hex(),
            "storage_slots": self.storage_slots,
        }
        return json.dumps(doc, indent=1, sort_keys=True) + "\n"

    @classmethod
    def from_json(cls, text: str) -> "Artifact":
        doc = json.loads(text)
        return cls(
            mode=doc["mode"],
            abi=doc["abi"],
            bytecode=bytes.fromhex(doc["bytecode"][2:]),
            runtime_bytecode=bytes.fromhex(doc["runtime_bytecode"][2:]),
            source_sha256=doc["source_sha256"],
            compiler_version=doc["compiler_version"],
            evm_version=doc.get("evm_version", EVM_VERSION),
            storage_slots={str(k): int(v) for k, v in doc["storage_slots"].items()},
        )


def _check_mode(mode: str) -> str:
    if mode not in MODES:
        raise ValueError(f"unknown contract mode {mode!r}; expected one of {MODES}")
    return mode


def source_path(mode: str) -> pathlib.Path:
    return HERE / f"{_check_mode(mode)}.vy"


def source_bytes(mode: str) -> bytes:
    return source_path(mode).read_bytes()


def source_sha256(mode: str) -> str:
    return hashlib.sha256(source_bytes(mode)).hexdigest()


def _hex(s: str) -> bytes:
    return bytes.fromhex(s[2:] if s.startswith("0x") else s)


def compile_contract(mode: str) -> Artifact:
    """Compile ``<mode>.vy`` in-process with vyper for EVM ``london`` (~0.5 s)."""
    import vyper
    from vyper.compiler.settings import OptimizationLevel, Settings

    src = source_bytes(mode)
    settings = Settings(evm_version=EVM_VERSION, optimize=OptimizationLevel.from_string(OPTIMIZE))
    out = vyper.compile_code(
        src.decode("utf-8"),
        contract_path=f"{mode}.vy",          # fixed name: output independent of checkout path
        output_formats=["abi", "bytecode", "bytecode_runtime", "layout"],
        settings=settings,
    )
    return Artifact(
        mode=mode,
        abi=out["abi"],
        bytecode=_hex(out["bytecode"]),
        runtime_bytecode=_hex(out["bytecode_runtime"]),
        source_sha256=hashlib.sha256(src).hexdigest(),
        compiler_version=vyper.__version__,
        storage_slots={name: int(v["slot"]) for name, v in out["layout"]["storage_layout"].items()},
    )


def write_artifact(artifact: Artifact, out_dir: "str | pathlib.Path") -> pathlib.Path:
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"{artifact.mode}.json"
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(artifact.to_json())
    tmp.replace(path)
    return path


def build_all(out_dir: "str | pathlib.Path", modes: Sequence[str] = MODES) -> List[pathlib.Path]:
    return [write_artifact(compile_contract(m), out_dir) for m in modes]


def _read_shipped(mode: str, directory: pathlib.Path) -> "Artifact | None":
    path = directory / f"{mode}.json"
    try:
        art = Artifact.from_json(path.read_text())
    except (OSError, ValueError, KeyError):
        return None
    if art.mode != mode or art.evm_version != EVM_VERSION or art.source_sha256 != source_sha256(mode):
        return None                       # stale: the source changed since it was built
    return art


def _vyper_version() -> "str | None":
    try:
        from importlib.metadata import version
        return version("vyper")
    except Exception:
        return None


def cache_dir() -> "pathlib.Path | None":
    env = os.environ.get(CACHE_ENV)
    if env is not None:
        return pathlib.Path(env) if env else None
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return pathlib.Path(base) / "poi_chain" / "contracts"


def _cache_file(mode: str, directory: pathlib.Path, compiler_version: str) -> pathlib.Path:
    return directory / f"{mode}-{source_sha256(mode)[:16]}-vyper{compiler_version}-{EVM_VERSION}.json"


def _read_cache(mode: str) -> "Artifact | None":
    d, ver = cache_dir(), _vyper_version()
    if d is None or ver is None:
        return None
    path = _cache_file(mode, d, ver)
    try:
        art = Artifact.from_json(path.read_text())
    except (OSError, ValueError, KeyError):
        return None
    ok = (art.mode == mode and art.evm_version == EVM_VERSION and art.compiler_version == ver
          and art.source_sha256 == source_sha256(mode))
    return art if ok else None


def _write_cache(art: Artifact) -> None:
    d = cache_dir()
    if d is None:
        return
    try:
        d.mkdir(parents=True, exist_ok=True)
        path = _cache_file(art.mode, d, art.compiler_version)
        tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
        tmp.write_text(art.to_json())
        tmp.replace(path)                  # atomic: concurrent robot processes may race here
    except OSError:
        pass                               # a read-only home only costs a recompile


@functools.lru_cache(maxsize=None)
def load_artifact(mode: str) -> Artifact:
    """The artifact of ``mode`` ('strobel' | 'native'), cached per process.

    1. ``artifacts/<mode>.json`` next to this module (written by the package build) if its
       ``source_sha256`` matches the ``.vy`` source shipped with it;
    2. else the on-disk compile cache (see :func:`cache_dir`), if it holds this source
       compiled by the installed vyper;
    3. else compile in-process (~1 s CPU) and store it in the on-disk cache.
    """
    _check_mode(mode)
    art = _read_shipped(mode, ARTIFACT_DIR) or _read_cache(mode)
    if art is None:
        art = compile_contract(mode)
        _write_cache(art)
    return art


def main(argv: "Sequence[str] | None" = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m poi_chain.contract.build", description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ARTIFACT_DIR), help="output directory (default: %(default)s)")
    ap.add_argument("--mode", action="append", choices=MODES, help="mode to build (repeatable; default: all)")
    args = ap.parse_args(argv)
    for path in build_all(args.out, args.mode or MODES):
        art = Artifact.from_json(path.read_text())
        print(f"{path}: vyper {art.compiler_version} evm={art.evm_version} "
              f"init={len(art.bytecode)} B runtime={len(art.runtime_bytecode)} B sha256(src)={art.source_sha256[:16]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
