"""The decorator of the batch's step kernels: `numba.njit(cache=True)` without numba's runtime.

numba counts references to every array a compiled function passes to a helper, unpacks from a
tuple or slices: an atomic increment and decrement each, which cost the motion kernel ~90% of
its time (docs/batch.md, "Where a step goes"). `kernel` compiles with ``_nrt=False`` (no
runtime: no reference counts, and no allocation either, so every scratch array comes from the
caller; a kernel that allocates fails to compile, it cannot misbehave). ``_nrt`` is a numba
option with a leading underscore (numba 0.68 here): should a release drop it, `kernel` falls back
to plain `numba.njit(cache=True)` with one warning (the same results, slower) instead of failing at
the first step (numba rejects an unknown option only when it compiles).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, cast

import numba


def _nrt_off() -> dict[str, bool]:
    """``{"_nrt": False}`` where this numba knows the option, else ``{}`` and one warning."""
    try:
        from numba.core.cpu import CPUTargetOptions

        if hasattr(CPUTargetOptions, "_nrt"):
            return {"_nrt": False}
    except ImportError:
        pass
    import warnings

    warnings.warn(f"numba {numba.__version__} has no _nrt option: the batch's kernels compile with numba's "
                  "reference counting (the same results, slower)", RuntimeWarning, stacklevel=2)
    return {}


NRT_OFF = _nrt_off()
"""The options `kernel` adds to `numba.njit(cache=True)`."""


def kernel(f: Callable[..., Any]) -> Any:
    """`f` compiled by numba (cached on disk) without reference counting where numba allows it."""
    return cast(Any, numba.njit)(cache=True, **NRT_OFF)(f)
