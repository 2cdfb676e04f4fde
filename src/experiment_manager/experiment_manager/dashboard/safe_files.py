"""Files of the results directory opened without following a symbolic link at any level.

Whoever can write into DIR (another user of the machine, a copied results folder) could plant a
link ``DIR/bags/<run>`` -> ``/home/someone`` or ``DIR/dashboard`` -> ``/etc``; a path check
(``resolve()``, ``is_dir()``) is raced or fooled by it. Every path here is opened one component
at a time from the directory's own descriptor with ``O_NOFOLLOW``, so what is served or written
is inside DIR by construction. No web framework here.
"""
from __future__ import annotations

import contextlib
import errno
import os
import stat
import zipfile
from pathlib import Path
from typing import Any, Iterator

_DIR_FLAGS = os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW | os.O_CLOEXEC
_FILE_FLAGS = os.O_RDONLY | os.O_NOFOLLOW | os.O_CLOEXEC | os.O_NONBLOCK  # a FIFO must not block the open


class UnsafePathError(LookupError):
    """The path is missing, a symbolic link (at some level) or not a regular file or directory."""


def _open_at(dir_fd: int, name: str, directory: bool) -> int:
    if not name or name in (".", "..") or "/" in name or "\x00" in name:
        raise UnsafePathError(f"{name[:80]!r}: not a name inside the results directory")
    try:
        return os.open(name, _DIR_FLAGS if directory else _FILE_FLAGS, dir_fd=dir_fd)
    except FileNotFoundError:
        raise UnsafePathError(f"{name[:80]!r}: no such file") from None
    except OSError as exc:
        if exc.errno in (errno.ELOOP, errno.ENOTDIR, errno.EMLINK):
            raise UnsafePathError(f"{name[:80]!r}: a symbolic link or not a directory: refused") from None
        raise UnsafePathError(f"{name[:80]!r}: cannot open: {exc.strerror}") from None


def open_inside(root: "os.PathLike[str] | str", *parts: str, directory: bool = False) -> int:
    """A descriptor of ``root/parts...``: every part a real directory (or, last, a regular file or
    with ``directory`` a real directory), none a link. The caller closes it."""
    fd = os.open(root, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
    try:
        for i, part in enumerate(parts):
            last = i == len(parts) - 1
            nfd = _open_at(fd, part, directory=directory or not last)
            os.close(fd)
            fd = nfd
        mode = os.fstat(fd).st_mode
        if not (stat.S_ISDIR(mode) if directory or not parts else stat.S_ISREG(mode)):
            raise UnsafePathError(f"{'/'.join(parts)[:80]!r}: not a regular {'directory' if directory else 'file'}")
        return fd
    except BaseException:
        os.close(fd)
        raise


def is_real_dir(root: "os.PathLike[str] | str", *parts: str) -> bool:
    try:
        os.close(open_inside(root, *parts, directory=True))
        return True
    except UnsafePathError:
        return False


def real_dir(root: "os.PathLike[str] | str", name: str) -> Path:
    """``root/name`` as a real directory (created if missing); UnsafePathError if it is a link."""
    with contextlib.suppress(FileExistsError):
        os.mkdir(Path(root) / name, 0o700)
    os.close(open_inside(root, name, directory=True))
    return Path(root) / name


def file_chunks(fd: int, block: int = 1 << 20) -> Iterator[bytes]:
    """The file behind ``fd`` in blocks; closes it at the end."""
    with os.fdopen(fd, "rb") as fh:
        while chunk := fh.read(block):
            yield chunk


def zip_dir_fd(dir_fd: int, arcroot: str, sink: Any, max_bytes: int) -> None:
    """Every regular file under the directory ``dir_fd`` into a zip written to ``sink``: links
    (to files or folders) are left out, a tree above ``max_bytes`` raises UnsafePathError."""
    total = 0
    with zipfile.ZipFile(sink, "w", compression=zipfile.ZIP_STORED) as zf:
        for root, dirs, files, root_fd in os.fwalk(".", dir_fd=dir_fd, follow_symlinks=False):
            dirs.sort()
            for name in sorted(files):
                try:
                    fd = os.open(name, _FILE_FLAGS, dir_fd=root_fd)
                except OSError:
                    continue  # a link (ELOOP) or gone meanwhile
                with os.fdopen(fd, "rb") as src:
                    st = os.fstat(src.fileno())
                    if not stat.S_ISREG(st.st_mode):
                        continue
                    total += st.st_size
                    if total > max_bytes:
                        raise UnsafePathError(f"more than {max_bytes} bytes: fetch it from the disk")
                    rel = os.path.normpath(os.path.join(root, name))
                    with zf.open(f"{arcroot}/{rel}", "w", force_zip64=True) as dst:
                        while chunk := src.read(1 << 20):
                            dst.write(chunk)

