"""How every stage spells an object or relation name: lower case, single spaces."""

from __future__ import annotations


def plain_name(value: object) -> str:
    """``"  Paint  Can "`` -> ``"paint can"``; None -> ``""``."""
    return " ".join(str(value or "").lower().split())
