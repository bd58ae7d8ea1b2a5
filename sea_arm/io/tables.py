"""Nested metrics as flat ``{dotted.key: value}`` tables (numbers and booleans only)."""

from __future__ import annotations


def flatten(metrics: dict, prefix: str = "") -> dict[str, float]:
    """Numeric and boolean metrics as ``{dotted.key: value}``; lists are left out."""
    out: dict[str, float] = {}
    for key, value in metrics.items():
        path = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flatten(value, f"{path}."))
        elif isinstance(value, bool):
            out[path] = value
        elif isinstance(value, (int, float)) and key != "wall_time_s":
            out[path] = value
    return out
