"""One sweep value from YAML or a flag into its type, or a :class:`SweepConfigError` naming it.

A flag's value arrives as text (``"0.3,0.5"``, ``"true"``), a YAML value as a number, list or
string: each coercion takes both.
"""
from __future__ import annotations

import math
from typing import Any, List, Optional, Sequence

from experiment_manager.spec import limits as sweep_limits
from experiment_manager.spec.errors import SweepConfigError, above, fail, suggest
from experiment_manager.spec.user_yaml import excerpt


def split_bounded(key: str, value: Any) -> List[Any]:
    """:func:`split_list`, refused beyond MAX_LIST_VALUES values."""
    if isinstance(value, (list, tuple)) and len(value) > sweep_limits.MAX_LIST_VALUES:
        raise fail(key, value, f"at most {sweep_limits.MAX_LIST_VALUES} values (docs/limits.md)")
    out = split_list(key, value)
    if len(out) > sweep_limits.MAX_LIST_VALUES:
        raise fail(key, value, f"at most {sweep_limits.MAX_LIST_VALUES} values (docs/limits.md)")
    return out


def split_list(key: str, value: Any) -> List[Any]:
    """A list value from YAML (list or scalar) or a flag ('a,b' or 'a b')."""
    if value is None:
        raise fail(key, value, "must not be empty")
    if isinstance(value, str):
        parts = [p for p in value.replace(",", " ").split() if p]
        if not parts:
            raise fail(key, value, "must not be empty")
        return parts
    if isinstance(value, (list, tuple)):
        out: List[Any] = []
        for item in value:
            if isinstance(item, str) and ("," in item or " " in item.strip()):
                out.extend(split_list(key, item))
            else:
                out.append(item)
        if not out:
            raise fail(key, value, "must not be empty")
        return out
    return [value]


def as_int(key: str, value: Any, minimum: Optional[int] = None, maximum: Optional[int] = None) -> int:
    if isinstance(value, bool):
        raise fail(key, value, "expected an integer")
    if isinstance(value, int):
        result = value
    elif isinstance(value, float) and value.is_integer():
        result = int(value)
    elif isinstance(value, str):
        try:
            result = int(value.strip())
        except ValueError:
            raise fail(key, value, "expected an integer") from None
    else:
        raise fail(key, value, "expected an integer")
    if minimum is not None and result < minimum:
        raise fail(key, value, f"must be >= {minimum}")
    if maximum is not None and result > maximum:
        raise above(key, value, maximum)
    return result


def as_float(key: str, value: Any, maximum: Optional[float] = None) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise fail(key, value, "expected a number")
    try:
        result = float(value.strip() if isinstance(value, str) else value)
    except (TypeError, ValueError, OverflowError):
        raise fail(key, value, "expected a number") from None
    if not math.isfinite(result):
        raise fail(key, value, "must be finite")
    if maximum is not None and result > maximum:
        raise above(key, value, maximum)
    return result


def as_bool_or_none(key: str, value: Any) -> Optional[bool]:
    if value is None or isinstance(value, bool):
        return value
    if isinstance(value, int) and value in (0, 1):
        return bool(value)
    if isinstance(value, str):
        low = value.strip().lower()
        if low in ("1", "true", "yes", "on"):
            return True
        if low in ("0", "false", "no", "off"):
            return False
        if low in ("", "null", "none", "default"):
            return None
    raise fail(key, value, "expected true, false or null")


def as_choice(key: str, value: Any, choices: Sequence[str]) -> str:
    text = str(value).strip().lower() if isinstance(value, (str, int, float)) else ""
    if text not in choices:
        raise SweepConfigError(
            f"{key}: invalid value {excerpt(value)}: expected one of {', '.join(choices)}"
            + suggest(text[:sweep_limits.MAX_TEXT_CHARS], choices))
    return text


def no_duplicates(key: str, values: Sequence[Any]) -> None:
    seen = set()
    for v in values:
        if v in seen:
            raise fail(key, v, "listed twice")
        seen.add(v)
