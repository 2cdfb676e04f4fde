"""Reference data sets by name: ``data/reference/NAME.csv``, found from a directory upwards.

The thesis export and the published code's runs ship in the repository (``data/reference/``,
with their provenance in its README), so ``report --compare thesis-export`` works from any
folder of a checkout, the way ``--profile NAME`` finds ``config/profiles/``.
"""
from __future__ import annotations

import os
import re
from typing import List, Optional

__all__ = ["REFERENCE_DIR", "ReferenceNotFoundError", "is_reference_name", "known_references",
           "reference_path"]

REFERENCE_DIR = os.path.join("data", "reference")


class ReferenceNotFoundError(LookupError):
    """No ``data/reference/NAME.csv`` in the start directory or above; names the known ones."""

    def __init__(self, name: str, known: List[str]):
        self.name, self.known = name, known
        listed = ", ".join(known) if known else f"none: no {REFERENCE_DIR}/ in this directory or above"
        super().__init__(f"no reference data set named {name!r} (known: {listed})")


_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]*")


def is_reference_name(text: str) -> bool:
    """A bare name (``thesis-export``), not a path or a file name."""
    return bool(_NAME.fullmatch(text))


def _folders(start: Optional[str]):
    """``data/reference/`` from ``start`` (default: cwd) upwards, then from this module upwards:
    a venv inside the checkout (``make setup``'s) finds the repository's data from any cwd."""
    seen = set()
    for here in (os.path.abspath(start or os.getcwd()), os.path.dirname(os.path.abspath(__file__))):
        while here not in seen:
            seen.add(here)
            yield os.path.join(here, REFERENCE_DIR)
            here = os.path.dirname(here)


def known_references(start: Optional[str] = None) -> List[str]:
    """Names of the data sets in every ``data/reference/`` from ``start`` upwards."""
    names = set()
    for folder in _folders(start):
        if os.path.isdir(folder):
            names.update(f[:-4] for f in os.listdir(folder) if f.endswith(".csv"))
    return sorted(names)


def reference_path(name: str, start: Optional[str] = None) -> str:
    """The file of reference data set ``name``, the nearest ``data/reference/`` first."""
    if not is_reference_name(name):
        raise ReferenceNotFoundError(name, known_references(start))
    for folder in _folders(start):
        candidate = os.path.join(folder, f"{name}.csv")
        if os.path.isfile(candidate):
            return candidate
    raise ReferenceNotFoundError(name, known_references(start))

