"""Counted nouns in the CLI's and the reports' sentences: "1 episode", "2 episodes", "0 GIFs"."""

from __future__ import annotations


def count(n: int, noun: str, plural: str | None = None) -> str:
    """``f"{n} {noun}"`` with the noun in the plural unless n is 1 (`plural` default: noun + "s")."""
    return f"{n} {noun if n == 1 else (plural or noun + 's')}"
