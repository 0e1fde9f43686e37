"""numpy's pairwise summation as compiled loops, so that compiled kernels sum as numpy does.

numpy reduces a contiguous row (``DOUBLE_pairwise_sum``) in blocks of at most 128 elements, each
summed with eight accumulators combined pairwise, and a longer row as the sum of its two halves,
the first a multiple of 8 long; the result is added to the identity 0. A loop that sums in
another order gives other last bits, and a study's records would drift from numpy's. The tests
check these loops against numpy on this machine.

Numba compiles without ``fastmath``, so no multiply and add are fused and nothing is reordered.
"""

from __future__ import annotations

import numba
import numpy as np

#: numpy's pairwise summation: rows up to this long are summed with eight accumulators.
BLOCK = 128


@numba.njit(cache=True)
def block_dot(w: np.ndarray, f: np.ndarray, lo: int, n: int) -> float:
    """Σ w[i]·f[i] over i in [lo, lo + n), n ≤ BLOCK, as numpy sums a block: one by one below 8
    elements, else eight accumulators, combined pairwise, then the rest one by one."""
    if n < 8:
        total = 0.0
        for i in range(lo, lo + n):
            total += w[i] * f[i]
        return total
    r0, r1, r2, r3 = w[lo] * f[lo], w[lo + 1] * f[lo + 1], w[lo + 2] * f[lo + 2], w[lo + 3] * f[lo + 3]
    r4, r5, r6, r7 = w[lo + 4] * f[lo + 4], w[lo + 5] * f[lo + 5], w[lo + 6] * f[lo + 6], w[lo + 7] * f[lo + 7]
    stop = lo + n - n % 8
    i = lo + 8
    while i < stop:
        r0 += w[i] * f[i]
        r1 += w[i + 1] * f[i + 1]
        r2 += w[i + 2] * f[i + 2]
        r3 += w[i + 3] * f[i + 3]
        r4 += w[i + 4] * f[i + 4]
        r5 += w[i + 5] * f[i + 5]
        r6 += w[i + 6] * f[i + 6]
        r7 += w[i + 7] * f[i + 7]
        i += 8
    total = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < lo + n:
        total += w[i] * f[i]
        i += 1
    return total


@numba.njit(cache=True, inline="always")
def pairwise_dot(w: np.ndarray, f: np.ndarray, stack: np.ndarray, left: np.ndarray) -> float:
    """Σ w[i]·f[i] in numpy's pairwise order: a row longer than BLOCK is the sum of its two halves,
    the first a multiple of 8 long. Rows of one or two blocks are summed here, short enough to
    be inlined where called; longer ones walk ``stack`` (:func:`scratch`) in :func:`_walk`."""
    n = len(w)
    if n <= BLOCK:
        return block_dot(w, f, 0, n)
    half = n // 2 - (n // 2) % 8
    if n - half <= BLOCK:
        return block_dot(w, f, 0, half) + block_dot(w, f, half, n - half)
    return _walk(w, f, stack, left)


@numba.njit(cache=True)
def _walk(w: np.ndarray, f: np.ndarray, stack: np.ndarray, left: np.ndarray) -> float:
    """The pairwise sum of a long row, walked with an explicit stack (numba caches no recursion):
    ``stack`` rows are (start, length, state), state 0 before the first half, 1 after it, 2
    after both; ``left`` holds each level's first half."""
    depth, value = 0, 0.0
    stack[0, 0], stack[0, 1], stack[0, 2] = 0, len(w), 0
    while depth >= 0:
        lo, n, state = stack[depth, 0], stack[depth, 1], stack[depth, 2]
        half = n // 2 - (n // 2) % 8
        if n <= BLOCK:
            value = block_dot(w, f, lo, n)
            depth -= 1
        elif state == 0:
            stack[depth, 2] = 1
            depth += 1
            stack[depth, 0], stack[depth, 1], stack[depth, 2] = lo, half, 0
        elif state == 1:
            left[depth] = value
            stack[depth, 2] = 2
            depth += 1
            stack[depth, 0], stack[depth, 1], stack[depth, 2] = lo + half, n - half, 0
        else:
            value = left[depth] + value
            depth -= 1
    return value


@numba.njit(cache=True)
def scratch() -> tuple[np.ndarray, np.ndarray]:
    """The stack :func:`pairwise_dot` walks: 64 levels, rows up to 2⁶⁴ long."""
    return np.empty((64, 3), dtype=np.int64), np.empty(64)
