"""The words every page shares, from the records' figures: a paired difference's interval, and
what it allows one to say (an interval that crosses 0 is "not resolved", never "the same" or
"as good": it holds both), a list of seeds' values, a range."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any


def interval(p: dict[str, Any], digits: int = 2, with_p: bool = False) -> str:
    """``+1.23 [-0.50, +2.96]`` (and ``(p 0.134)``): a paired difference's mean and t interval;
    "0 on every seed" where every difference is 0 (no interval)."""
    if p["mean"] is None:
        return "-"
    if p["ci_t"] is None:
        return "0 on every seed" if p["mean"] == 0 else f"{p['mean']:+.{digits}f} (one pair)"
    low, high = p["ci_t"]
    text = f"{p['mean']:+.{digits}f} [{low:+.{digits}f}, {high:+.{digits}f}]"
    if with_p:
        text += " (<0.001)" if p["p_t"] < 0.001 else f" ({p['p_t']:.3f})"
    return text


def verdict(p: dict[str, Any], larger: str = "higher", smaller: str = "lower") -> str:
    """What an interval allows one to say: ``larger`` or ``smaller`` where it excludes 0, else
    "not resolved" (never "the same" or "as good": the interval holds both)."""
    if p["ci_t"] is None:
        return "not resolved"
    low, high = p["ci_t"]
    return larger if low > 0 else smaller if high < 0 else "not resolved"


def unresolved(ps: Sequence[dict[str, Any]]) -> bool:
    return all(verdict(p) == "not resolved" for p in ps)


def seeds_list(values: Sequence[Any], digits: int = 0) -> str:
    return ", ".join("-" if v is None else f"{v:.{digits}f}" for v in values)


def span(values: Sequence[float], digits: int = 1) -> str:
    shown = [v for v in values if v is not None]
    return f"{min(shown):.{digits}f}-{max(shown):.{digits}f}"


def both(
    parts: Sequence[tuple[str, dict[str, Any]]], words: tuple[str, str] = ("higher", "lower")
) -> str:
    """``label: +1.00 [+0.10, +1.90], higher; ...`` for several paired differences."""
    return "; ".join(f"{label} {interval(p)}, {verdict(p, *words)}" for label, p in parts)
