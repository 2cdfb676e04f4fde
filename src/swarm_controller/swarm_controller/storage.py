"""Small durable-file helpers shared by the key store, the ledger, tokens and the nonce cache.

* :func:`append_jsonl` appends one JSON object per line with a single ``write(2)`` on an
  ``O_APPEND`` descriptor, then ``fsync`` — a concurrent appender (the enroll CLI while the
  node runs) can never interleave inside a line.
* :func:`read_jsonl` reads such a log back; a torn *last* line (crash mid-write, no trailing
  newline) is ignored, any other unparsable line is an error (the log is corrupt).
* :func:`ensure_private_dir` creates a state directory with mode 0700.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

__all__ = ["StorageError", "append_jsonl", "read_jsonl", "ensure_private_dir", "fsync_dir"]


class StorageError(Exception):
    """A state file is corrupt or unusable."""


def fsync_dir(path: Path) -> None:
    try:
        fd = os.open(str(path), os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def ensure_private_dir(path: str | os.PathLike) -> Path:
    path = Path(path)
    if not path.exists():
        path.mkdir(parents=True, mode=0o700, exist_ok=True)
        fsync_dir(path.parent)
    elif not path.is_dir():
        raise StorageError(f"state dir {path} exists and is not a directory")
    return path


def append_jsonl(path: Path, record: dict, *, fsync: bool = True) -> None:
    line = (json.dumps(record, sort_keys=True, separators=(",", ":")) + "\n").encode("utf-8")
    created = not path.exists()
    fd = os.open(str(path), os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o600)
    try:
        written = os.write(fd, line)
        if written != len(line):  # pragma: no cover - regular files write fully
            raise StorageError(f"short write to {path}")
        if fsync:
            os.fsync(fd)
    finally:
        os.close(fd)
    if created and fsync:
        fsync_dir(path.parent)


def read_jsonl(path: Path, *, repair: bool = False) -> list[dict]:
    """Records of the log at ``path``; with ``repair`` a torn last line is truncated away."""
    if not path.exists():
        return []
    data = path.read_bytes()
    lines = data.split(b"\n")
    torn = lines.pop()  # b"" when the file ends with a newline
    if torn and repair:
        with open(path, "r+b") as fh:
            fh.truncate(len(data) - len(torn))
            fh.flush()
            os.fsync(fh.fileno())
    records = []
    for number, raw in enumerate(lines, start=1):
        if not raw.strip():
            continue
        try:
            record = json.loads(raw)
        except ValueError as exc:
            raise StorageError(f"{path}:{number}: corrupt line ({exc})") from None
        if not isinstance(record, dict):
            raise StorageError(f"{path}:{number}: not a JSON object")
        records.append(record)
    del torn  # an incomplete final line is the tail of an interrupted append: ignore it
    return records
