"""Optional compilation of the sequential numerical kernels with numba.

The kernels are plain Python over numpy arrays; this decorator compiles them with
numba when it is installed, so the interpreted code stays the reference. Set
``RINS_NO_JIT=1`` to run the interpreted reference (tests compare both).
"""
from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any, TypeVar

F = TypeVar("F", bound=Callable[..., Any])

JIT_ENABLED: bool = os.environ.get("RINS_NO_JIT", "") not in ("1", "true", "yes")

if JIT_ENABLED:
    try:
        import numba as _numba
    except ImportError:  # the reference path needs no compiler
        JIT_ENABLED = False


def njit(func: F) -> F:
    """Compile ``func`` in nopython mode (cached on disk), or return it unchanged."""
    if not JIT_ENABLED:
        return func
    # fastmath stays off: IEEE semantics keep compiled and interpreted results equal.
    return _numba.njit(cache=True, fastmath=False, nogil=True)(func)  # type: ignore[return-value]
