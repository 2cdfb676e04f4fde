"""Parameter profiles: named sets of sweep keys in ``config/profiles/NAME.yaml``.

A profile sits under the sweep file and the flags (:func:`experiment_manager.spec.load.load_sweep`
layers them); this module finds its file. A profile is a name, never a path, except on the
command line (``allow_path``): the dashboard's form must not make the server read a file of the
requester's choosing.
"""
from __future__ import annotations

import os
import re
from typing import List, Optional

from experiment_manager.spec.errors import SweepConfigError, suggest
from experiment_manager.spec.user_yaml import excerpt

PROFILE_DIR = os.path.join("config", "profiles")


#: a profile's name: a file name under config/profiles/ without its .yaml, never a path
PROFILE_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_-]{0,63}$")


def profile_path(name: str, start: Optional[str] = None, allow_path: bool = False) -> str:
    """``config/profiles/NAME.yaml`` found from ``start`` (default: cwd) upwards; with
    ``allow_path`` (the command line only, never the dashboard) NAME may also be a YAML file."""
    if allow_path and name.endswith((".yaml", ".yml")) and os.path.isfile(name):
        return name
    if not PROFILE_NAME.match(name):
        raise SweepConfigError(f"profile: invalid value {excerpt(name)}: expected the name of a profile in "
                               f"{PROFILE_DIR} (letters, digits, - and _)"
                               + ("" if allow_path else "; a file path is accepted on the command line only"))
    here = os.path.abspath(start or os.getcwd())
    known: set = set()
    while True:
        folder = os.path.join(here, PROFILE_DIR)
        candidate = os.path.join(folder, f"{name}.yaml")
        if os.path.isfile(candidate):
            return candidate
        known.update(f[:-5] for f in _listdir(folder) if f.endswith(".yaml"))
        parent = os.path.dirname(here)
        if parent == here:
            break
        here = parent
    hint = f"; known profiles: {', '.join(sorted(known))}" + suggest(name, known) if known else ""
    raise SweepConfigError(f"profile: invalid value {name!r}: no {PROFILE_DIR}/{name}.yaml in "
                           f"this directory or above{hint}")


def _listdir(path: str) -> List[str]:
    try:
        return os.listdir(path)
    except OSError:
        return []
