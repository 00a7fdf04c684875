"""Array forms of the compiled scalar formulas, without numba's ``@vectorize``.

``@vectorize(signatures, cache=True)`` caches the compiled kernel but builds its ufunc wrapper with LLVM
at every import: about 0.4 s per signature on this machine, and five of them made ``gym.make`` take
4 s (measured 2026-12-17, ``benchmarks/env.py`` "start-up"). Each formula now has one home, a scalar
``@njit(inline='always')`` function that the kernels call, and an array form: a cached compiled loop
over the broadcast, flattened inputs, called through :func:`broadcast_call`. Scalars in, a scalar out;
arrays in, an array of the broadcast shape out, as a ufunc would give.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numba import njit

__all__ = ["all_finite", "broadcast_call", "row_sum"]


def broadcast_call(loop: Callable[..., None], dtype: type, *args: Any) -> Any:
    """``loop(*flat_inputs, out)`` over the inputs broadcast together (as float64).

    :param loop: a compiled loop filling ``out[i]`` from element ``i`` of each flat input.
    :param dtype: the output dtype (``np.float64`` or ``np.bool_``).
    :return: an array of the broadcast shape, or a numpy scalar when every input is a scalar.
    """
    n = args[0].shape[0] if type(args[0]) is np.ndarray and args[0].ndim == 1 else -1
    if n >= 0 and all(type(a) is np.ndarray and a.ndim == 1 and a.shape[0] == n and a.dtype == np.float64
                      for a in args):  # the env's per-step case: columns of its state, no copies
        out = np.empty(n, dtype=dtype)
        loop(*args, out)
        return out
    arrays = np.broadcast_arrays(*(np.asarray(a, dtype=np.float64) for a in args))
    shape = arrays[0].shape
    flat = [np.ascontiguousarray(a).reshape(-1) for a in arrays]
    out = np.empty(flat[0].size, dtype=dtype)
    loop(*flat, out)
    return out.reshape(shape) if shape else out[0]


@njit(cache=True)
def all_finite(a, b, c):  # pragma: no cover - compiled
    """Whether every element of the three contiguous arrays is finite (no NaN, no inf): one compiled
    pass instead of three numpy reductions (a step's check of its reward, observation and state)."""
    for v in a.ravel():
        if not np.isfinite(v):
            return False
    for v in b.ravel():
        if not np.isfinite(v):
            return False
    for v in c.ravel():  # noqa: SIM110 - numba compiles the loop, not all() over a generator
        if not np.isfinite(v):
            return False
    return True


@njit(cache=True, inline="always")
def row_sum(a):  # pragma: no cover - compiled
    """Σ of a contiguous 1-D float64 array of at most 128 elements in numpy's order (its pairwise
    summation: eight partial sums, combined as ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7)), then
    the rest in turn; below eight, left to right), so a kernel's row sum equals ``a.sum()`` and
    ``x.sum(axis=1)`` of a C-contiguous ``x`` bit for bit."""
    n = a.shape[0]
    if n < 8:
        s = 0.0
        for i in range(n):
            s += a[i]
        return s
    r0, r1, r2, r3, r4, r5, r6, r7 = a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7]
    i = 8
    while i < n - n % 8:
        r0 += a[i]
        r1 += a[i + 1]
        r2 += a[i + 2]
        r3 += a[i + 3]
        r4 += a[i + 4]
        r5 += a[i + 5]
        r6 += a[i + 6]
        r7 += a[i + 7]
        i += 8
    s = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        s += a[i]
        i += 1
    return s
