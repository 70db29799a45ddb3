"""``cached_jit``: numba's ``njit(cache=True)``, for the few inner loops that numpy cannot
vectorise (the fusion's LM, the coach's DTW with gaps).

Cached, the machine code is kept next to the module in __pycache__ or, where that is
read-only, in numba's user cache (``NUMBA_CACHE_DIR`` overrides both), so only the first
run after an install pays the compile. Where no cache directory is writable numba compiles
in memory every run instead of failing the import (warned once per function).

numba checks a cached function against its own file only: a kernel calling compiled
functions of another module keeps their old code after that module is edited (found in
session 37). So each module's kernels call only their own module's: the capsule tests'
loops live in :mod:`pipeline.geometry` beside the distances they use.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable

from numba import njit
from numba.core.errors import NumbaWarning


def cached_jit(fn: Callable | None = None, **options: object) -> Callable:
    """``njit(cache=True, nogil=True, **options)(fn)``, or uncached where numba has nowhere to
    keep its cache; ``@cached_jit(fastmath=...)`` passes numba's options on. Without the
    GIL, a thread's kernels run beside another's: the live worker's coach refits on a
    thread while the frame loop fits skeletons."""
    if fn is None:
        return lambda f: cached_jit(f, **options)
    options = {"nogil": True, **options}
    try:
        return njit(cache=True, **options)(fn)
    except RuntimeError:  # numba: "cannot cache function …: no locator available"
        warnings.warn(
            f"no writable numba cache (set NUMBA_CACHE_DIR): {fn.__qualname__} is compiled "
            "in memory at every start",
            NumbaWarning,
            stacklevel=2,
        )
        return njit(**options)(fn)
