"""Numbers as the user reads them."""
from __future__ import annotations


def signed(value: float, decimals: int = 3) -> str:
    """`value` with its sign and `decimals` places, like format spec `+.{decimals}f`, except that a value that
    rounds to zero reads "+0.000", never "-0.000" (a clock offset of -0.0002 s is no offset at this precision)."""
    text = f"{value:+.{decimals}f}"
    return "+" + text[1:] if text.startswith("-") and float(text) == 0.0 else text
