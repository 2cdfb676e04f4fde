"""The key secret of a sweep output directory: ``DIR/secret.key`` (mode 0600).

Created once, on the first run into ``DIR``, from the OS CSPRNG, and read back by every later
run (a resumed sweep, ``--jobs`` workers), so the same directory gives the same keys and the
same runs.  It is what every robot and controller key of the directory's runs is derived from
(:mod:`poi_chain.keys`); the run seed in ``results.csv`` gives nothing away.  Share the
results, never this file.  A run planned without a directory (tests, a preflight check)
uses :func:`process_secret`: random, per process.
"""
from __future__ import annotations

import os
import secrets
import stat
from pathlib import Path

from poi_chain.keys import SECRET_BYTES

__all__ = ["SECRET_FILE", "SecretFileError", "load_or_create_secret", "process_secret"]

SECRET_FILE = "secret.key"
_process_secret: bytes | None = None


class SecretFileError(Exception):
    """The secret file is unsafe (readable by others), malformed or not a regular file."""


def process_secret() -> bytes:
    """One random secret per process, for runs that have no output directory."""
    global _process_secret
    if _process_secret is None:
        _process_secret = secrets.token_bytes(SECRET_BYTES)
    return _process_secret


def _read(path: Path) -> bytes:
    try:
        fd = os.open(str(path), os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
    except OSError as exc:
        raise SecretFileError(f"cannot open {path}: {exc.strerror}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise SecretFileError(f"{path} is not a regular file")
        if stat.S_IMODE(st.st_mode) & 0o077:
            raise SecretFileError(f"{path} is accessible by group/other users; refusing it "
                                  f"(fix with: chmod 600 {path})")
        text = os.read(fd, 256).decode("ascii", "replace").strip()
    finally:
        os.close(fd)
    try:
        secret = bytes.fromhex(text)
    except ValueError:
        secret = b""
    if len(secret) != SECRET_BYTES:
        raise SecretFileError(f"{path} does not hold {SECRET_BYTES} bytes of hex")
    return secret


def load_or_create_secret(out_dir: str | os.PathLike) -> bytes:
    """The secret of ``out_dir``, created (0600, never clobbering) if it has none yet."""
    path = Path(out_dir) / SECRET_FILE
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        fd = os.open(str(path), os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except FileExistsError:
        return _read(path)
    try:
        os.fchmod(fd, 0o600)  # whatever the umask
        os.write(fd, (secrets.token_bytes(SECRET_BYTES).hex() + "\n").encode("ascii"))
        os.fsync(fd)
    finally:
        os.close(fd)
    return _read(path)
