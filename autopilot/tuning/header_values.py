"""Numbers as the tuning headers and reports write them."""

from __future__ import annotations


def sig6(v: float) -> float:
    """``v`` as a plain float rounded to six significant digits (YAML- and JSON-safe)."""
    return float(f"{float(v):.6g}")
