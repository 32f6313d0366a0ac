"""Numba versions of `vistrack.envs.contact`'s primitives: the same source, compiled.

Each function of the contact module is copied with globals in which its callees are the compiled
versions, then jitted (`cache=True`: compiled once per machine, ~5 s, then loaded from disk).
Numba evaluates float64 arithmetic in IEEE order without contraction into fused multiply-adds
(no `fastmath`), so a compiled primitive returns bit for bit what the interpreted one returns;
the differential tests check it.
"""

from __future__ import annotations

import types
from collections.abc import Callable
from typing import Any

import numba

from vistrack.envs import contact

# in dependency order: each one's callees come before it
CONTACT_FUNCTIONS = ("closest_on_segment", "circle_query", "poly_point_query", "wall_point_query",
                     "point_query", "poly_segment_query", "wall_segment_query", "shape_segment_query")


def jit_functions(module: types.ModuleType, names: tuple[str, ...]) -> dict[str, Callable[..., Any]]:
    """Compiled copies of `module`'s functions `names`, calling each other compiled."""
    namespace = dict(vars(module))
    out: dict[str, Callable[..., Any]] = {}
    for name in names:
        f = getattr(module, name)
        copy = types.FunctionType(f.__code__, namespace, name, f.__defaults__, f.__closure__)
        out[name] = namespace[name] = numba.njit(cache=True)(copy)
    return out


_C = jit_functions(contact, CONTACT_FUNCTIONS)
point_query = _C["point_query"]
shape_segment_query = _C["shape_segment_query"]
