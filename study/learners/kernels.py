"""Compiled loops for the linear learners' hot steps, with numpy's arithmetic to the bit.

The discrete learners' action values Q(s, a) = w_aᵀf and SARSA(λ)'s trace and weight updates are
memory-bound in numpy: each forms a (B, A, F) temporary, 31 MB a step for the bicycle's 50 runs
× 9 actions × 8,575 features. These loops form none, and give the same numbers:

- :func:`action_values` multiplies each weight by its feature and sums the products of a row in
  numpy's own order (:mod:`study.approximators.summation`), so the result equals
  ``(w * f[:, None, :]).sum(-1)`` bit for bit.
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

from study.approximators.summation import pairwise_dot, scratch


@numba.njit(cache=True)
def action_values(w: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Q(s, a) = w_aᵀf for every action; w (B, A, F), f (B, F) -> (B, A)."""
    runs, actions, _ = w.shape
    stack, left = scratch()
    q = np.empty((runs, actions))
    for b in range(runs):
        for a in range(actions):
            q[b, a] = 0.0 + pairwise_dot(w[b, a], f[b], stack, left)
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


@numba.njit(cache=True)
def human_model_step(v: np.ndarray, f: np.ndarray, h: np.ndarray, given: np.ndarray, beta: float) -> np.ndarray:
    """COACH's human model H = vᵀf_cred stepped in place where a correction was given (3.8), and
    its new prediction: v ← v + β·given·(h - vᵀf)·f, then vᵀf; v (B, C, F), f (B, F), h and
    given (B, C) -> (B, C). Every row is stepped, as numpy's broadcast steps them (by 0 where
    nothing was given), so a non-finite prediction spreads as it does there."""
    runs, channels, _ = v.shape
    stack, left = scratch()
    prediction = np.empty((runs, channels))
    for b in range(runs):
        for c in range(channels):
            error = (1.0 if given[b, c] else 0.0) * (h[b, c] - (0.0 + pairwise_dot(v[b, c], f[b], stack, left)))
            step = beta * error
            for i in range(v.shape[2]):
                v[b, c, i] = v[b, c, i] + step * f[b, i]
            prediction[b, c] = 0.0 + pairwise_dot(v[b, c], f[b], stack, left)
    return prediction


@numba.njit(cache=True)
def add_outer(w: np.ndarray, scale: np.ndarray, f: np.ndarray) -> None:
    """w ← w + scale ⊗ f in place, numpy's ``w += scale[:, :, None] * f[:, None, :]``; w (B, D, F),
    scale (B, D), f (B, F)."""
    for b in range(w.shape[0]):
        for d in range(w.shape[1]):
            for i in range(w.shape[2]):
                w[b, d, i] = w[b, d, i] + scale[b, d] * f[b, i]
