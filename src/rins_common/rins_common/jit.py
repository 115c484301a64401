"""Optional compilation of the sequential numerical kernels with numba.

The kernels are plain Python over numpy arrays; this decorator compiles them with
numba when it is installed, so the interpreted code stays the reference. Set
``RINS_NO_JIT=1`` to run the interpreted reference (tests compare both).

Why the choice is made here, at import, and not by each ``main()`` from its
:class:`~rins_common.options.RuntimeOptions` like every other setting: ``@njit`` runs
when a kernel module is imported, which is before any ``main()`` (a node module imports
its kernels at the top). Deciding later would need a wrapper that looks at a setting on
every call, which costs each call of a hot kernel and cannot work inside compiled code
at all (a compiled kernel binds the kernels it calls when it is compiled itself). So the
decision is taken once per process, with zero cost per call, from
:func:`rins_common.options.jit_enabled`, the same parser that ``from_environ`` uses (the
environment is read there, not here); the ``RuntimeOptions.jit`` a ``main()`` sees is
therefore the value the kernels were built with. ``test_ins_strapdown`` runs the kernels
in subprocesses with ``RINS_NO_JIT=0`` and ``=1`` and compares them.
"""
from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

from .options import jit_enabled

F = TypeVar("F", bound=Callable[..., Any])

JIT_ENABLED: bool = jit_enabled()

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
