"""numpy's PCG64 standard normals, drawn inline by compiled kernels (ROS-free).

numba's support of ``numpy.random.Generator`` calls the bit generator through a function
pointer for every draw. Here the same two steps are compiled into the calling kernel:

* PCG64 (O'Neill 2014, numpy's default bit generator): the 128-bit LCG
  ``s <- s * M + inc (mod 2^128)`` with numpy's multiplier ``M``, and the XSL-RR output
  ``rotr64(hi(s) ^ lo(s), hi(s) >> 58)`` of the new state;
* numpy's ziggurat normal (``random_standard_normal`` of numpy's ``distributions.c``, as
  numba translates it, with the same 256-entry tables from ``numba.np.random._constants``,
  themselves numpy's ``ziggurat_constants.h``).

The stream is carried as a (4,) uint64 array ``[hi(s), lo(s), hi(inc), lo(inc)]``
(:func:`state_of` takes it from a Generator, :func:`restore` gives it back), so a kernel
drawing from it gives exactly ``Generator.standard_normal`` number for number, and the
final state is the Generator's (tested against numpy in ``test_imu_noise``). Without
numba (``RINS_NO_JIT=1``) the stream is the Generator itself (:func:`stream_of`) and
:func:`standard_normal` calls it: the interpreted reference is numpy's own generator.

The functions are inlined into the calling kernel (numba ``inline="always"``); numba's
on-disk cache of a caller does not notice an edit of this module, so touch the caller's
module (``model.py``) after changing it.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from rins_common.jit import JIT_ENABLED

_MASK64 = (1 << 64) - 1


def state_of(gen: np.random.Generator) -> NDArray:
    """The stream of a PCG64 ``Generator`` as a (4,) uint64 array (see the module doc)."""
    st = gen.bit_generator.state
    if st["bit_generator"] != "PCG64":
        raise ValueError(f"expected a PCG64 generator, got {st['bit_generator']}")
    s, inc = int(st["state"]["state"]), int(st["state"]["inc"])
    return np.array([s >> 64, s & _MASK64, inc >> 64, inc & _MASK64], dtype=np.uint64)


def restore(gen: np.random.Generator, stream: NDArray) -> None:
    """Set the PCG64 ``Generator``'s state to ``stream`` (the inverse of :func:`state_of`)."""
    st = gen.bit_generator.state
    st["state"] = {"state": (int(stream[0]) << 64) | int(stream[1]),
                   "inc": (int(stream[2]) << 64) | int(stream[3])}
    gen.bit_generator.state = st


def _standard_normal_numpy(stream: NDArray | np.random.Generator) -> float:
    """One standard normal by numpy itself (the interpreted reference): from the
    Generator, or from a (4,) uint64 stream, advanced in place."""
    if isinstance(stream, np.random.Generator):
        return float(stream.standard_normal())
    gen = np.random.Generator(np.random.PCG64())
    restore(gen, stream)
    x = float(gen.standard_normal())
    stream[:] = state_of(gen)
    return x


try:
    if not JIT_ENABLED:
        raise ImportError("compiled kernels are off")
    import numba
    from llvmlite import ir
    from numba import types
    from numba.extending import intrinsic
    from numba.np.random._constants import (
        fi_double,
        ki_double,
        wi_double,
        ziggurat_nor_inv_r,
        ziggurat_nor_r,
    )
except ImportError:
    _COMPILED = False
else:
    _COMPILED = True
    # inlined into the calling kernel at numba's level: a call per draw costs a third
    _inline = numba.njit(cache=True, fastmath=False, nogil=True, inline="always")

    @intrinsic
    def _mulhi(typingctx, a, b):
        """High 64 bits of the 128-bit product of two uint64 (one ``mul`` on x86-64)."""
        sig = types.uint64(types.uint64, types.uint64)

        def codegen(context, builder, signature, args):
            i128 = ir.IntType(128)
            p = builder.mul(builder.zext(args[0], i128), builder.zext(args[1], i128))
            return builder.trunc(builder.lshr(p, ir.Constant(i128, 64)), ir.IntType(64))
        return sig, codegen

if _COMPILED:
    _M_HI = np.uint64(2549297995355413924)     # numpy's PCG_DEFAULT_MULTIPLIER_128
    _M_LO = np.uint64(4865540595714422341)
    _U1 = np.uint64(1)
    _BYTE = np.uint64(0xFF)
    _MANT = np.uint64(0x000FFFFFFFFFFFFF)
    _DOUBLE = 1.0 / 9007199254740992.0         # 2^-53

    @_inline
    def next_uint64(stream: NDArray) -> np.uint64:
        """Advance ``stream`` (4,) uint64 one PCG64 step; its 64-bit output."""
        hi, lo = stream[0], stream[1]
        plo = lo * _M_LO
        phi = _mulhi(lo, _M_LO) + lo * _M_HI + hi * _M_LO
        lo = plo + stream[3]
        hi = phi + stream[2] + (_U1 if lo < plo else np.uint64(0))
        stream[0], stream[1] = hi, lo
        x = hi ^ lo
        rot = hi >> np.uint64(58)
        return (x >> rot) | (x << ((np.uint64(64) - rot) & np.uint64(63)))

    @_inline
    def _next_double(stream: NDArray) -> float:
        return np.float64(np.int64(next_uint64(stream) >> np.uint64(11))) * _DOUBLE

    @_inline
    def standard_normal(stream: NDArray) -> float:
        """One standard normal from ``stream`` (4,) uint64, advanced in place: numpy's
        ``Generator.standard_normal`` (ziggurat) draw for draw."""
        while True:
            r = next_uint64(stream)
            idx = r & _BYTE
            r >>= np.uint64(8)
            rabs = (r >> _U1) & _MANT
            x = np.float64(np.int64(rabs)) * wi_double[idx]    # rabs < 2^52: exact
            # numpy's "if (sign) x = -x" without the branch, which the random sign
            # mispredicts half the time (it halves the cost of a draw): x * (+-1.0) is
            # exact, -0.0 included
            x = x * (1.0 - 2.0 * np.float64(np.int64(r & _U1)))
            if rabs < ki_double[idx]:
                return x
            if idx == 0:
                while True:
                    xx = -ziggurat_nor_inv_r * np.log1p(-_next_double(stream))
                    yy = -np.log1p(-_next_double(stream))
                    if yy + yy > xx * xx:
                        if (rabs >> np.uint64(8)) & _U1:
                            return -(ziggurat_nor_r + xx)
                        return ziggurat_nor_r + xx
            elif ((fi_double[idx - _U1] - fi_double[idx]) * _next_double(stream)
                  + fi_double[idx]) < np.exp(-0.5 * x * x):
                return x
else:
    standard_normal = _standard_normal_numpy


def stream_of(gen: np.random.Generator) -> NDArray | np.random.Generator:
    """What a kernel draws from with :func:`standard_normal`: the (4,) uint64 state of
    ``gen`` when compiled (``gen`` itself no longer advances), else ``gen``."""
    return state_of(gen) if _COMPILED else gen


__all__ = ["state_of", "restore", "stream_of", "standard_normal"]
