"""The decorator of the batch's step kernels: `numba.njit(cache=True)` without numba's runtime.

numba counts references to every array a compiled function passes to a helper, unpacks from a
tuple or slices: an atomic increment and decrement each, which cost the motion kernel ~90% of
its time (docs/batch.md, "Where a step goes"). `kernel` compiles with ``_nrt=False`` (no
runtime: no reference counts, and no allocation either, so every scratch array comes from the
caller; a kernel that allocates fails to compile, it cannot misbehave). ``_nrt`` is a numba
option with a leading underscore (numba 0.68 here): should a release drop it, this is the one
place to change, and plain `numba.njit(cache=True)` gives the same results, slower.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, cast

import numba


def kernel(f: Callable[..., Any]) -> Any:
    """`f` compiled by numba (cached on disk) without reference counting."""
    return cast(Any, numba.njit)(cache=True, _nrt=False)(f)
