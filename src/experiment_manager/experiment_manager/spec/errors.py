"""The one error of a sweep specification and the helpers that word it.

Every message names the key and the offending value (an excerpt of it, never the whole of a
hostile value) and, for a typo, suggests the closest valid key.
"""
from __future__ import annotations

import difflib
from typing import Any, Iterable

from experiment_manager.spec import limits as sweep_limits
from experiment_manager.spec.user_yaml import excerpt


class SweepConfigError(ValueError):
    """A sweep key or value is invalid; the message names the key and the value."""


def suggest(key: str, valid: Iterable[str]) -> str:
    """``"; did you mean 'x'?"`` for the closest of ``valid``, or nothing."""
    close = difflib.get_close_matches(str(key), list(valid), n=1, cutoff=0.5)
    return f"; did you mean '{close[0]}'?" if close else ""


def fail(key: str, value: Any, why: str) -> SweepConfigError:
    return SweepConfigError(f"{key}: invalid value {excerpt(value)}: {why}")


def above(key: str, value: Any, bound: Any) -> SweepConfigError:
    return fail(key, value, f"must be <= {sweep_limits.bound_text(bound)} (the bound of {key}, docs/limits.md)")
