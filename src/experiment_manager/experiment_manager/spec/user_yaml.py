"""YAML and values from a user (sweep files, profiles, ``--set``, the dashboard's form), read safely.

A few hundred bytes of YAML with anchors and aliases expand to gigabytes (an "alias bomb"),
and a deep nest of brackets exhausts the composer's recursion: :func:`load_user_yaml` refuses
anchors, aliases, nests deeper than :data:`MAX_YAML_DEPTH` and documents longer than
:data:`MAX_YAML_BYTES`, before anything is built. :func:`excerpt` is how an error message
quotes a value: at most :data:`EXCERPT_CHARS` characters of its ``repr``, with its length when
it was cut, computed without ever ``repr``-ing the whole value. No ROS here.
"""
from __future__ import annotations

import reprlib
from typing import IO, Any, Union

import yaml

__all__ = ["UserYamlError", "MAX_YAML_BYTES", "MAX_YAML_DEPTH", "EXCERPT_CHARS", "load_user_yaml", "excerpt"]

MAX_YAML_BYTES = 1024 * 1024  # a sweep file is a few KB
MAX_YAML_DEPTH = 16  # sweep keys nest two levels (section: {key: [list]}); room to spare
EXCERPT_CHARS = 80


class UserYamlError(yaml.YAMLError):
    """YAML refused before it was built: an anchor, an alias, too deep or too long."""


class _NoAliasLoader(yaml.SafeLoader):
    """SafeLoader that refuses anchors and aliases and bounds the nesting depth."""

    def __init__(self, stream: Any) -> None:
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent: Any, index: Any) -> Any:
        event = self.peek_event()
        if isinstance(event, yaml.AliasEvent):
            raise UserYamlError(f"YAML aliases (*{excerpt(event.anchor, 40, quote=False)}) are not accepted "
                                f"(line {event.start_mark.line + 1})")
        if getattr(event, "anchor", None) is not None:
            raise UserYamlError(f"YAML anchors (&{excerpt(event.anchor, 40, quote=False)}) are not accepted "
                                f"(line {event.start_mark.line + 1})")
        self._depth += 1
        try:
            if self._depth > MAX_YAML_DEPTH:
                raise UserYamlError(f"YAML nested deeper than {MAX_YAML_DEPTH} levels "
                                    f"(line {event.start_mark.line + 1})")
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


def load_user_yaml(source: Union[str, bytes, IO[str]]) -> Any:
    """The YAML value of ``source`` (text or a text stream); :class:`yaml.YAMLError` when it is
    not YAML, or is refused (:class:`UserYamlError`)."""
    text = source if isinstance(source, (str, bytes)) else source.read(MAX_YAML_BYTES + 1)
    if len(text) > MAX_YAML_BYTES:
        raise UserYamlError(f"more than {MAX_YAML_BYTES} bytes of YAML")
    loader = _NoAliasLoader(text)
    try:
        return loader.get_single_data()
    except (ValueError, OverflowError) as exc:  # e.g. an integer of more digits than int() takes
        raise UserYamlError(f"a value YAML cannot build: {excerpt(str(exc), quote=False)}") from None
    finally:
        loader.dispose()


_REPR = reprlib.Repr()
_REPR.maxlevel = 3
_REPR.maxstring = EXCERPT_CHARS
_REPR.maxother = EXCERPT_CHARS
for _name in ("maxlist", "maxtuple", "maxdict", "maxset", "maxfrozenset", "maxdeque", "maxarray"):
    setattr(_REPR, _name, 8)
_REPR.maxlong = 40


def excerpt(value: Any, limit: int = EXCERPT_CHARS, quote: bool = True) -> str:
    """``repr(value)`` cut to ``limit`` characters, with the value's size when it was cut.

    ``reprlib`` abridges long strings and containers as it goes, so a huge value costs no more
    than a small one here."""
    text = _REPR.repr(value) if quote else str(value)[:limit + 1]
    cut = len(text) > limit
    if not cut and "..." not in text:
        return text
    size = _size(value)
    return (text[:limit] + "…" if cut else text) + (f" ({size})" if size else "")


def _size(value: Any) -> str:
    if isinstance(value, (str, bytes)):
        return f"{len(value)} characters"
    if isinstance(value, dict):
        return f"{len(value)} entries"
    if isinstance(value, (list, tuple, set, frozenset)):
        return f"{len(value)} items"
    return ""
