"""Option types of the configs that the `vistrack` commands parse (tyro): KEY=VALUE dicts."""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import Annotated, Any

from tyro.constructors import PrimitiveConstructorSpec

from vistrack.envs.errors import InputError


def parse_assignments(items: Sequence[str], what: str = "KEY=VALUE") -> dict[str, Any]:
    """``["key=value", ...]`` -> dict, values parsed as JSON when they parse (else strings)."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise InputError(f"{what} must look like key=value, got {item!r}")
        try:
            out[key] = json.loads(value)
        except json.JSONDecodeError:
            out[key] = value
    return out


KeyValues = Annotated[dict[str, Any], PrimitiveConstructorSpec(
    nargs="*", metavar="KEY=VALUE",
    instance_from_str=lambda args: parse_assignments(args),
    is_instance=lambda value: isinstance(value, dict),
    str_from_instance=lambda value: [f"{k}={json.dumps(v)}" for k, v in value.items()])]
"""A dict given as ``--flag key=value key2=value2`` (values parsed as JSON when they parse)."""
