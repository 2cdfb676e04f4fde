"""Boolean command-line flags in the usual forms (no ROS here).

``add_bool_flag(parser, "--record", ...)`` accepts ``--record``, ``--no-record`` and
``--record true|false`` (also yes/no, on/off, 1/0). A bare flag followed by a positional
argument (``report --quiet DIR``) must not swallow it, so parse with
:func:`parse_args_with_bool_flags`, which rewrites a bare flag to ``--flag=true`` when the next
word is not a boolean word before argparse sees it.
"""
from __future__ import annotations

import argparse
from typing import List, Optional, Sequence

__all__ = ["TRUE_WORDS", "FALSE_WORDS", "NULL_WORDS", "parse_bool_word", "add_bool_flag",
           "normalise_bool_argv", "parse_args_with_bool_flags"]

TRUE_WORDS = ("true", "yes", "on", "1")
FALSE_WORDS = ("false", "no", "off", "0")
#: "use the default": only for flags registered with ``allow_null`` (sweep's ``--record``).
NULL_WORDS = ("null", "none", "default")
NULL = "null"  # what an accepted null word parses to (a sweep key value, not "not given")

_MARK = "_poi_bool_flag"


def parse_bool_word(flag: str, text: str, allow_null: bool = False):
    """True/False for a boolean word; ``"null"`` for a null word when allowed; else ArgumentTypeError."""
    low = str(text).strip().lower()
    if low in TRUE_WORDS:
        return True
    if low in FALSE_WORDS:
        return False
    if allow_null and low in NULL_WORDS:
        return NULL
    expected = "true or false" + (" (or null for the default)" if allow_null else "")
    raise argparse.ArgumentTypeError(f"{flag}: invalid value {text!r}: expected {expected}")


def add_bool_flag(parser: argparse.ArgumentParser, *option_strings: str, dest: str,
                  help: str, default=None, allow_null: bool = False) -> None:
    """``--name [true|false]`` plus ``--no-name``, both storing into ``dest``."""
    long_name = next(s for s in option_strings if s.startswith("--"))

    def word(text: str):
        return parse_bool_word(long_name, text, allow_null)

    word.__name__ = "boolean"  # argparse names the type in some messages
    action = parser.add_argument(*option_strings, dest=dest, nargs="?", const=True, default=default,
                                 type=word, metavar="true|false", help=help)
    setattr(action, _MARK, allow_null)
    negative = parser.add_argument("--no-" + long_name[2:], dest=dest, action="store_const", const=False,
                                   help=f"same as {long_name} false")
    setattr(negative, _MARK, None)


def _bool_words(allow_null: bool) -> Sequence[str]:
    return TRUE_WORDS + FALSE_WORDS + (NULL_WORDS if allow_null else ())


def normalise_bool_argv(parser: argparse.ArgumentParser, argv: Sequence[str]) -> List[str]:
    """``--flag`` not followed by its value becomes ``--flag=true`` (see the module doc)."""
    flags = {}
    # Without positionals a non-boolean word after the flag can only be a bad value: leave it
    # for argparse, whose error then names the flag and the word.
    takes_positionals = any(not a.option_strings for a in parser._actions)
    for action in parser._actions:  # argparse keeps no public list of its actions
        allow_null = getattr(action, _MARK, None)
        if allow_null is not None:
            for s in action.option_strings:
                flags[s] = allow_null
    out: List[str] = []
    args = list(argv)
    for i, token in enumerate(args):
        if token == "--":
            out.extend(args[i:])
            break
        if token in flags:
            nxt = args[i + 1] if i + 1 < len(args) else None
            is_value = nxt is not None and (nxt.strip().lower() in _bool_words(flags[token])
                                            or not (takes_positionals or nxt.startswith("-")))
            if not is_value:
                out.append(token + "=true")
                continue
        out.append(token)
    return out


def parse_args_with_bool_flags(parser: argparse.ArgumentParser,
                               argv: Optional[Sequence[str]] = None) -> argparse.Namespace:
    import sys

    return parser.parse_args(normalise_bool_argv(parser, sys.argv[1:] if argv is None else argv))
