"""secp256k1 key files for the controller and for robots.

Format: one line, ``0x`` + 64 hex digits (the 32-byte private key), file mode 0600.

* :func:`load_or_create_key` — the controller key: generated on first start (from the OS
  CSPRNG, or derived from ``seed`` for reproducible simulated runs), persisted, and reused
  after every restart, so certificates issued before a restart stay valid.
* Creation never clobbers: the key is written to a temporary file created with
  ``O_CREAT | O_EXCL`` and mode 0600, fsynced, then linked into place (``link(2)`` is an
  atomic rename that fails if the target exists; where hard links are unsupported it falls
  back to ``rename(2)``), and the directory is fsynced.  A reader never sees a partial key.
* Loading refuses a key file that any group or other user may access (mode & 0o077), like
  ssh does, with the ``chmod 600`` fix in the message.
"""
from __future__ import annotations

import os
import secrets
import stat
from pathlib import Path

from eth_keys import keys
from eth_utils import keccak

from .storage import fsync_dir

__all__ = [
    "KeyFileError",
    "load_key",
    "write_new_key",
    "load_or_create_key",
    "derive_key_from_seed",
    "generate_key",
]

SECP256K1_N = 0xFFFFFFFFFFFFFFFFFFFFFFFFFFFFFFFEBAAEDCE6AF48A03BBFD25E8CD0364141
_SEED_DOMAIN = b"POI-SWARM/key-from-seed/v1"


class KeyFileError(Exception):
    """The key file is missing, unsafe, malformed or does not match the expected key."""


def _valid_secret(secret: bytes) -> bool:
    return len(secret) == 32 and 0 < int.from_bytes(secret, "big") < SECP256K1_N


def generate_key() -> keys.PrivateKey:
    while True:
        secret = secrets.token_bytes(32)
        if _valid_secret(secret):
            return keys.PrivateKey(secret)


def derive_key_from_seed(seed: str | bytes) -> keys.PrivateKey:
    """Deterministic key from a seed (simulation only: anyone knowing the seed has the key)."""
    if isinstance(seed, str):
        seed = seed.encode("utf-8")
    counter = 0
    while True:
        secret = keccak(_SEED_DOMAIN + counter.to_bytes(4, "big") + seed)
        if _valid_secret(secret):
            return keys.PrivateKey(secret)
        counter += 1  # pragma: no cover - probability ~2**-128


def load_key(path: str | os.PathLike) -> keys.PrivateKey:
    """Load a key file, refusing group/world-accessible files and malformed content."""
    path = Path(path)
    try:
        fd = os.open(str(path), os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
    except FileNotFoundError:
        raise KeyFileError(f"key file {path} does not exist") from None
    except OSError as exc:
        raise KeyFileError(f"cannot open key file {path}: {exc.strerror}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise KeyFileError(f"key file {path} is not a regular file")
        mode = stat.S_IMODE(st.st_mode)
        if mode & 0o077:
            raise KeyFileError(
                f"key file {path} has mode {mode:04o}: it is accessible by group/other users; "
                f"refusing to use it (fix with: chmod 600 {path})"
            )
        raw = os.read(fd, 4096)
    finally:
        os.close(fd)
    try:
        text = raw.decode("ascii").strip()
    except UnicodeDecodeError:
        raise KeyFileError(f"key file {path} is not ASCII hex") from None
    if text.startswith(("0x", "0X")):
        text = text[2:]
    try:
        secret = bytes.fromhex(text)
    except ValueError:
        raise KeyFileError(f"key file {path} does not hold hex") from None
    if not _valid_secret(secret):
        raise KeyFileError(f"key file {path} does not hold a valid 32-byte secp256k1 key")
    return keys.PrivateKey(secret)


def write_new_key(path: str | os.PathLike, key: keys.PrivateKey) -> None:
    """Persist ``key`` at ``path`` (mode 0600) atomically; FileExistsError if it exists."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.exists() or path.is_symlink():
        raise FileExistsError(f"key file {path} already exists")
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}-{secrets.token_hex(4)}")
    fd = os.open(str(tmp), os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    try:
        os.fchmod(fd, 0o600)  # independent of the umask
        os.write(fd, ("0x" + key.to_bytes().hex() + "\n").encode("ascii"))
        os.fsync(fd)
    finally:
        os.close(fd)
    try:
        try:
            os.link(str(tmp), str(path))  # atomic and never clobbers
        except FileExistsError:
            raise
        except OSError:  # file system without hard links
            if path.exists():
                raise FileExistsError(f"key file {path} already exists") from None
            os.rename(str(tmp), str(path))
    finally:
        if tmp.exists():
            tmp.unlink()
    fsync_dir(path.parent)


def load_or_create_key(
    path: str | os.PathLike, seed: str | bytes | None = None
) -> tuple[keys.PrivateKey, bool]:
    """Return ``(key, created)``.

    If ``path`` exists it is loaded (and must match ``seed`` when one is given); otherwise a
    key is generated (or derived from ``seed``) and persisted with mode 0600.
    """
    path = Path(path)
    wanted = derive_key_from_seed(seed) if seed else None
    created = False
    if not path.exists():
        key = wanted or generate_key()
        try:
            write_new_key(path, key)
            created = True
        except FileExistsError:
            pass  # another process won the race: use its key
    key = load_key(path)
    if wanted is not None and key != wanted:
        raise KeyFileError(
            f"key file {path} holds a different key than key_seed derives; "
            "remove the file or the seed"
        )
    return key, created
