"""Where a run's node logs go: ``DIR/logs/<run_id>/``, optionally echoed to the terminal.

rclpy loggers write through rcutils to the process's C-level stderr, so the composed runner
points file descriptors 1 and 2 at the run's log file for the duration of the run
(:func:`captured_output`); each node process of the process runner gets a :class:`LogSink`
as its stdout and stderr. With ``echo`` the lines also reach the terminal.
rcl's own log files (``ROS_LOG_DIR``) go to its ``rcl/`` subdirectory.
"""
from __future__ import annotations

import contextlib
import ctypes
import os
import sys
import threading
from pathlib import Path
from typing import Iterator, Optional

__all__ = ["run_log_dir", "LogSink", "captured_output", "tail"]

COMPOSED_LOG = "nodes.log"  # every node of a composed run, in one process
RCL_LOG_SUBDIR = "rcl"  # rcl's own per-process log files (ROS_LOG_DIR)


def run_log_dir(out_dir: Path, run_id: str) -> Path:
    return Path(out_dir) / "logs" / run_id


class LogSink:
    """A writable file descriptor whose bytes land in ``path`` (appended), and on ``echo_fd`` too.

    Without an echo the descriptor is the file's own; with one, a pipe whose reader thread
    copies every chunk to both.
    """

    def __init__(self, path: Path, echo_fd: Optional[int] = None) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file_fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
        self._thread: Optional[threading.Thread] = None
        self.echo_fd = echo_fd
        if echo_fd is None:
            self.fd = self._file_fd
            return
        read_fd, self.fd = os.pipe()
        self._thread = threading.Thread(target=self._copy, args=(read_fd,), daemon=True,
                                        name=f"log-tee-{self.path.name}")
        self._thread.start()

    def _copy(self, read_fd: int) -> None:
        try:
            while True:
                chunk = os.read(read_fd, 65536)
                if not chunk:
                    return
                os.write(self._file_fd, chunk)
                try:
                    os.write(self.echo_fd, chunk)
                except OSError:  # the terminal went away: the file still gets everything
                    pass
        finally:
            os.close(read_fd)

    def close(self) -> None:
        """Close the write end; waits until the echo thread has copied everything."""
        if self.fd is None:
            return
        if self._thread is not None:
            os.close(self.fd)
            self._thread.join()
        os.close(self._file_fd)
        self.fd = None

    def __enter__(self) -> "LogSink":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _flush_c_stdio() -> None:
    ctypes.CDLL(None).fflush(None)  # rcutils writes through C stdio


@contextlib.contextmanager
def captured_output(path: Path, echo: bool = False) -> Iterator[LogSink]:
    """Point this process's stdout and stderr (C level too) at ``path`` until the block ends.

    Yields the sink; its ``echo_fd`` (the terminal's stderr, or None) serves child processes.
    """
    sys.stdout.flush()
    sys.stderr.flush()
    _flush_c_stdio()
    saved = (os.dup(1), os.dup(2))
    sink = LogSink(path, echo_fd=saved[1] if echo else None)
    try:
        os.dup2(sink.fd, 1)
        os.dup2(sink.fd, 2)
        yield sink
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        _flush_c_stdio()
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        sink.close()  # after fds 1 and 2 let go of the pipe, so the echo thread sees its end
        for fd in saved:
            os.close(fd)


def tail(path: Path, lines: int = 15) -> str:
    """The last ``lines`` lines of a log file ('' when there is none)."""
    try:
        with open(path, "rb") as fh:
            fh.seek(0, os.SEEK_END)
            fh.seek(max(0, fh.tell() - 64 * 1024))
            text = fh.read().decode(errors="replace")
    except FileNotFoundError:
        return ""
    return "\n".join(text.splitlines()[-lines:])
