"""Small JSON files shared by the sweep and the dashboard: written atomically, read defensively."""
from __future__ import annotations

import contextlib
import json
import os
import tempfile
from pathlib import Path
from typing import Any, Optional

MAX_JSON_BYTES = 8 * 1024 * 1024  # a status or live file larger than this is not ours


class FeedFileError(ValueError):
    """A status, control or live file is unreadable or malformed (the message names the file)."""


def write_json_atomic(path: Path, data: Any) -> None:
    """Readers see the old or the new file, never half of one (temp file + os.replace)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix="." + path.name + ".", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            json.dump(data, fh, separators=(",", ":"), allow_nan=False)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def read_json(path: Path) -> Optional[Any]:
    """The file's JSON value, None if it does not exist; FeedFileError if it is not JSON we wrote."""
    path = Path(path)
    try:
        size = path.stat().st_size
    except FileNotFoundError:
        return None
    if size > MAX_JSON_BYTES:
        raise FeedFileError(f"{path}: {size} bytes, more than the {MAX_JSON_BYTES} a feed file may hold")
    try:
        with open(path, "r", encoding="utf-8") as fh:
            return json.load(fh)
    except FileNotFoundError:
        return None
    except (ValueError, UnicodeDecodeError) as exc:
        raise FeedFileError(f"{path}: not valid JSON: {exc}") from None

