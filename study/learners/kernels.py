"""Compiled loops for the linear learners' hot steps, with numpy's arithmetic to the bit.

The discrete learners' action values Q(s, a) = w_aᵀf and SARSA(λ)'s trace and weight updates are
memory-bound in numpy: each forms a (B, A, F) temporary, 31 MB a step for the bicycle's 50 runs
× 9 actions × 8,575 features. These loops form none, and give the same numbers:

- :func:`action_values` multiplies each weight by its feature and sums the products of a row in
  numpy's own order, its pairwise summation (blocks of at most 128 elements summed with eight
  accumulators, halves above that, split at a multiple of 8, added to the identity 0), so the
  result equals ``(w * f[:, None, :]).sum(-1)`` bit for bit. That order is numpy's reduction of
  a contiguous row (``DOUBLE_pairwise_sum``); the tests check it against numpy on this machine.
- :func:`traces_and_weights` decays the traces, marks the visit and steps the weights,
  z ← γλ·z, z_a ← max(z_a, f) or z_a + f, w ← w + (αδ)·z, only on the (run, action) rows
  visited since the episode began: every other row's trace is 0,
  where numpy's update leaves the weight as it was (w + 0 = w; w is never -0, as it starts at a
  number and only ever adds). The one difference: a δ that is infinite or NaN spreads NaN
  through every weight in numpy's update, and only through the visited rows here.

Numba compiles without ``fastmath``, so no multiply and add are fused and nothing is reordered;
its compile cache (``cache=True``) keeps the first call of a process short after the first run.
"""

from __future__ import annotations

import numba
import numpy as np

#: numpy's pairwise summation: rows up to this long are summed with eight accumulators.
BLOCK = 128


@numba.njit(cache=True)
def _block_dot(w: np.ndarray, f: np.ndarray, lo: int, n: int) -> float:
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


@numba.njit(cache=True)
def _pairwise_dot(w: np.ndarray, f: np.ndarray, stack: np.ndarray, left: np.ndarray) -> float:
    """Σ w[i]·f[i] in numpy's pairwise order: a row longer than BLOCK is the sum of its two halves,
    the first a multiple of 8 long. Walked with an explicit stack (numba caches no recursion):
    ``stack`` rows are (start, length, state), state 0 before the first half, 1 after it, 2
    after both; ``left`` holds each level's first half."""
    depth, value = 0, 0.0
    stack[0, 0], stack[0, 1], stack[0, 2] = 0, len(w), 0
    while depth >= 0:
        lo, n, state = stack[depth, 0], stack[depth, 1], stack[depth, 2]
        half = n // 2 - (n // 2) % 8
        if n <= BLOCK:
            value = _block_dot(w, f, lo, n)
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
def action_values(w: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Q(s, a) = w_aᵀf for every action; w (B, A, F), f (B, F) -> (B, A)."""
    runs, actions, _ = w.shape
    stack, left = np.empty((64, 3), dtype=np.int64), np.empty(64)  # 64 levels: rows up to 2⁶⁴ long
    q = np.empty((runs, actions))
    for b in range(runs):
        for a in range(actions):
            q[b, a] = 0.0 + _pairwise_dot(w[b, a], f[b], stack, left)
    return q


@numba.njit(cache=True)
def traces_and_weights(w: np.ndarray, z: np.ndarray, visited: np.ndarray, current: np.ndarray, f: np.ndarray,
                       decay: float, replacing: bool, step: np.ndarray) -> None:
    """SARSA(λ)'s update in place, on the rows visited so far in the episode: mark the visit of
    (run, current[run]) in ``visited``; z ← decay·z; the visit, z_a ← max(z_a, f) (replacing) or
    z_a + f (accumulating); then w ← w + step[run]·z."""
    runs, actions, features = w.shape
    for b in range(runs):
        visited[b, current[b]] = True
        for a in range(actions):
            if not visited[b, a]:
                continue
            for i in range(features):
                trace = z[b, a, i] * decay
                if a == current[b]:
                    trace = max(trace, f[b, i]) if replacing else trace + f[b, i]
                z[b, a, i] = trace
                w[b, a, i] = w[b, a, i] + step[b] * trace
