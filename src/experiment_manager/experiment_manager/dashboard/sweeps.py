"""Starting a sweep from the dashboard's form: the same keys and checks as the YAML and the flags.

:func:`sweep_arguments` turns the form's fields into ``sweep`` command-line arguments after
checking them exactly as the sweep does (``load_sweep`` / ``expand_grid`` / the sweep's preflight),
so a bad value is refused here with the sweep's own message naming the key. :class:`SweepLauncher`
starts ``python -m experiment_manager.cli.sweep`` on those arguments, writing into the dashboard's
directory, one sweep at a time. No web framework here.
"""
from __future__ import annotations

import os
import re
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Tuple

from experiment_manager.dashboard import safe_files
from experiment_manager.spec.arguments import FLAG_HELP, overrides_from_args
from experiment_manager.spec.errors import SweepConfigError
from experiment_manager.spec.grid import expand_grid
from experiment_manager.spec.keys import DEFAULTS, SECTIONS
from experiment_manager.spec.load import load_sweep
from experiment_manager.spec.user_yaml import excerpt
from experiment_manager.sweep.prepare import preflight, with_record
from experiment_manager.sweep.status import ControlWriter, read_status

FORM_KEYS: Tuple[str, ...] = tuple(k for k in DEFAULTS if k not in SECTIONS and k != "out")
MAX_FIELD_CHARS = 2000
MAX_SET_LINES = 100
CONTROL_NAME = "control.json"
DASHBOARD_DIR = "dashboard"


class SweepFormError(ValueError):
    """A form value the sweep would refuse; ``key`` names the field."""

    def __init__(self, key: str, message: str) -> None:
        super().__init__(message)
        self.key = key


class SweepBusyError(RuntimeError):
    """A sweep is already running in this directory."""


def form_fields() -> List[Dict[str, Any]]:
    """The form: one field per top-level sweep key (``out`` is the dashboard's DIR), with its default."""
    out = []
    for key in FORM_KEYS:
        default = DEFAULTS[key]
        if isinstance(default, list):
            default = ",".join(str(v) for v in default)
        elif isinstance(default, bool):
            default = "true" if default else "false"  # as YAML and the flags spell it
        out.append({"key": key, "default": "" if default is None else str(default),
                    "help": FLAG_HELP.get(key, key)})
    return out


def _key_of(message: str) -> str:
    """The key a sweep error names: 'robots: invalid ...', 'run ID: tiles_per_side=0: ...'."""
    message = re.sub(r"^run \S+: ", "", message)
    return re.split(r"[:=\s]", message, 1)[0]


def sweep_arguments(values: Mapping[str, Any], set_lines: str, out_dir: Path) -> Tuple[List[str], List[str]]:
    """``(sweep arguments, run ids)`` for the form's values, or SweepFormError naming the key.

    Empty fields keep the sweep's defaults. ``set_lines`` holds ``SECTION.KEY=VALUE`` lines, as
    ``--set`` takes them.
    """
    if not isinstance(values, Mapping):
        raise SweepFormError("form", "form: expected a mapping of sweep keys")
    args: List[str] = []
    overrides: Dict[str, Any] = {}
    for key, value in values.items():
        if key not in FORM_KEYS:
            raise SweepFormError(str(key)[:40], f"{str(key)[:40]}: not a sweep key the form takes "
                                                f"(valid: {', '.join(FORM_KEYS)})")
        if value is None or (isinstance(value, str) and not value.strip()):
            continue
        if not isinstance(value, (str, int, float)) or isinstance(value, bool) or len(str(value)) > MAX_FIELD_CHARS:
            raise SweepFormError(key, f"{key}: invalid value {excerpt(value)}: expected a text of at most "
                                      f"{MAX_FIELD_CHARS} characters")
        text = str(value).strip()
        if "\n" in text or "\r" in text or "\x00" in text:
            raise SweepFormError(key, f"{key}: invalid value {excerpt(text)}: one line expected")
        overrides[key] = text
        args.append(f"--{key.replace('_', '-')}={text}")  # one word: a value starting with - is no flag
    if not isinstance(set_lines, str) or len(set_lines) > MAX_FIELD_CHARS * 10:
        raise SweepFormError("set", "set: expected SECTION.KEY=VALUE lines")
    lines = [line.strip() for line in set_lines.splitlines() if line.strip()]
    if len(lines) > MAX_SET_LINES:
        raise SweepFormError("set", f"set: at most {MAX_SET_LINES} lines")
    from types import SimpleNamespace

    try:
        nested = overrides_from_args(SimpleNamespace(set_params=lines))
        args += [f"--set={line}" for line in lines]
        spec = load_sweep(None, {**overrides, **nested, "out": str(out_dir)})
        runs = expand_grid(spec)
        single = len(runs) == 1
        runs = [r if r.record is not None else with_record(r, single) for r in runs]
        preflight(runs)
    except SweepConfigError as exc:
        raise SweepFormError(_key_of(str(exc)) or "form", str(exc)) from None
    except ValueError as exc:  # a component's config error (arena, agent, chain) names key and value
        raise SweepFormError(_key_of(str(exc)) or "form", str(exc)[:1000]) from None
    except TypeError as exc:  # a value of a type the component does not take: still the user's input
        raise SweepFormError("form", f"form: a value of the wrong type: {excerpt(str(exc), quote=False)}") from None
    return args + [f"--out={out_dir}"], [r.run_id for r in runs]


class SweepLauncher:
    """At most one sweep subprocess per results directory, started from the form."""

    def __init__(self, out_dir: Path, python: str = sys.executable) -> None:
        self.out_dir = Path(out_dir)
        self.python = python
        self.control = ControlWriter(self.out_dir / DASHBOARD_DIR / CONTROL_NAME)
        self._lock = threading.Lock()
        self._proc: Optional[subprocess.Popen] = None
        self._count = 0
        self.log_path: Optional[Path] = None

    def running(self) -> bool:
        if self._proc is not None and self._proc.poll() is None:
            return True
        try:
            status = read_status(self.out_dir)
        except ValueError:
            status = None
        return bool(status and status.get("alive"))  # a sweep started from a terminal into DIR

    def start(self, values: Mapping[str, Any], set_lines: str = "") -> List[str]:
        args, run_ids = sweep_arguments(values, set_lines, self.out_dir)
        with self._lock:
            if self.running():
                raise SweepBusyError(f"a sweep is already running in {self.out_dir}; wait for it or cancel its runs")
            try:  # DIR/dashboard a real folder: a planted link there would take the control file
                folder = safe_files.real_dir(self.out_dir, DASHBOARD_DIR)
            except safe_files.UnsafePathError as exc:
                raise SweepBusyError(f"{DASHBOARD_DIR}: {exc}") from None
            self.control.reset()
            self._count += 1
            self.log_path = folder / f"sweep-{os.getpid()}-{self._count}.log"
            log = os.fdopen(os.open(self.log_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_NOFOLLOW
                                    | os.O_CLOEXEC, 0o600), "wb")
            try:
                self._proc = subprocess.Popen(
                    [self.python, "-m", "experiment_manager.cli.sweep", *args,
                     "--control", str(self.control.path)],
                    stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
            finally:
                log.close()
        return run_ids

    def process_info(self) -> Dict[str, Any]:
        proc = self._proc
        if proc is None:
            return {"started": False}
        code = proc.poll()
        return {"started": True, "pid": proc.pid, "running": code is None, "returncode": code,
                "log_tail": _tail(self.log_path)}

    def stop(self) -> None:
        """On dashboard shutdown: the sweep it started ends too (its rows so far are kept)."""
        proc = self._proc
        if proc is not None and proc.poll() is None:
            import signal

            os.killpg(proc.pid, signal.SIGINT)
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()


def _tail(path: Optional[Path], lines: int = 8, max_bytes: int = 4000) -> str:
    if path is None:
        return ""
    try:
        with open(path, "rb") as fh:
            fh.seek(0, os.SEEK_END)
            size = fh.tell()
            fh.seek(max(0, size - max_bytes))
            text = fh.read().decode("utf-8", "replace")
    except OSError:
        return ""
    return "\n".join(text.replace("\r", "\n").splitlines()[-lines:])
