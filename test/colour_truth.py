"""What white and black are, independently of the code that draws them: the GroundColour
constants of the interface (msg/msg/GroundColour.msg) and the relative luminance of a colour."""
from __future__ import annotations

from pathlib import Path

GROUND_COLOUR_MSG = Path(__file__).resolve().parents[1] / "msg" / "msg" / "GroundColour.msg"


def ground_colour_constants() -> dict:
    """{"WHITE": 0, "BLACK": 1} as the .msg file defines them."""
    consts = {}
    for line in GROUND_COLOUR_MSG.read_text().splitlines():
        words = line.split("#", 1)[0].split()
        if len(words) == 2 and "=" in words[1]:
            name, value = words[1].split("=")
            consts[name] = int(value)
    assert set(consts) == {"WHITE", "BLACK"}, consts
    return consts


def luminance(r: float, g: float, b: float) -> float:
    """Relative luminance (ITU-R BT.709 weights) of an RGB colour in 0..1."""
    return 0.2126 * r + 0.7152 * g + 0.0722 * b
